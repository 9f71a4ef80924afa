"""A tet mesh read from a file is one solid body: overlaps and separate pieces are named."""

from __future__ import annotations

import numpy as np
import pytest

from softgrasp.errors import InvalidInputError, InvalidMeshError
from softgrasp.geometry.mesh import TetMesh, body_labels, check_solid
from softgrasp.io.meshes import read_tet_mesh, write_tet_mesh


def two_copies(box, offset):
    return TetMesh(np.vstack([box.rest_positions, box.rest_positions + offset]),
                   np.vstack([box.tets, box.tets + box.vertex_count]))


def test_overlapping_bodies_are_an_error_naming_the_file(tmp_path, small_box):
    overlapping = two_copies(small_box, [0.01, 0.005, 0.003])
    # the volume is counted twice: 2 x 24 cm^3 although the union is smaller
    assert overlapping.volume == pytest.approx(2 * 0.04 * 0.03 * 0.02)
    path = tmp_path / "overlap.vtu"
    write_tet_mesh(path, overlapping)
    with pytest.raises(InvalidMeshError, match=r"overlap\.vtu: overlapping tets.*counted twice"):
        read_tet_mesh(path, allow_disconnected=True)


def test_tets_folded_over_a_shared_face_are_an_error():
    corners = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0.2, 0.2, 0.5]]) * 0.05
    folded = TetMesh.from_unoriented(corners, [[0, 1, 2, 3], [0, 1, 2, 4]])  # both above z=0
    with pytest.raises(InvalidMeshError, match="overlap across a shared face"):
        check_solid(folded)
    corners[4] = [0.01, 0.01, -0.05]                                           # now below
    check_solid(TetMesh.from_unoriented(corners, [[0, 1, 2, 3], [0, 1, 2, 4]]))


def test_disconnected_bodies_need_the_option(tmp_path, small_box):
    apart = two_copies(small_box, [0.1, 0.0, 0.0])
    path = tmp_path / "two.msh"
    write_tet_mesh(path, apart)
    with pytest.raises(InvalidMeshError,
                       match=r"two\.msh: 2 disconnected bodies.*--allow-disconnected"):
        read_tet_mesh(path)
    mesh = read_tet_mesh(path, allow_disconnected=True)
    labels = body_labels(mesh)
    assert np.bincount(labels).tolist() == [small_box.tet_count] * 2


def test_inverted_tets_are_reoriented_not_refused(tmp_path, small_box):
    flipped = small_box.tets[:, [0, 1, 3, 2]]          # every tet inside out
    path = tmp_path / "inverted.tet"
    vertices = small_box.rest_positions.tolist()
    path.write_text("".join(f"v {x!r} {y!r} {z!r}\n" for x, y, z in vertices)
                    + "".join(f"t {a} {b} {c} {d}\n" for a, b, c, d in flipped.tolist()))
    mesh = read_tet_mesh(path)
    assert mesh.volume == pytest.approx(small_box.volume) and (mesh.rest_volumes > 0).all()


def test_valid_meshes_pass(small_box, small_cylinder):
    from softgrasp.objects import load_object

    for mesh in (small_box, small_cylinder, load_object("torus", "coarse")):
        check_solid(mesh)
        assert body_labels(mesh).max() == 0


@pytest.mark.parametrize("suffix", [".vtu", ".vtk", ".msh", ".mesh"])
def test_meshio_failures_are_input_errors_not_exits(tmp_path, suffix, capsys):
    path = tmp_path / f"garbage{suffix}"
    path.write_bytes(b"hello\nworld\n" * 5)
    with pytest.raises(InvalidInputError, match=rf"garbage\{suffix}: cannot read"):
        read_tet_mesh(path)
    captured = capsys.readouterr()
    assert not captured.err and not captured.out       # meshio's own notices are kept quiet


def test_an_empty_tetgen_pair_does_not_hang(tmp_path):
    (tmp_path / "empty.node").write_text("# nothing\n\n")
    (tmp_path / "empty.ele").write_text("")
    with pytest.raises(InvalidInputError, match=r"empty\.node: empty TetGen file"):
        read_tet_mesh(tmp_path / "empty.node")

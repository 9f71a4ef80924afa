"""Tet-mesh formats, DefGraspSim .tet files, surfaces, point clouds, sizes, quality, bad input.

Tetrahedralization and reconstruction are tested in tests/objects/test_objects_meshing.py.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from softgrasp.errors import InvalidInputError, InvalidMeshError, MeshQualityWarning
from softgrasp.geometry import TetMesh
from softgrasp.geometry.quality import mesh_quality, warn_if_poor
from softgrasp.geometry.surface import check_surface, hole_rims
from softgrasp.io import meshes
from softgrasp.io.meshes import (
    read_point_cloud,
    read_surface_mesh,
    read_tet_mesh,
    size_problem,
    write_tet_mesh,
)

TET_SUFFIXES = (".msh", ".vtk", ".vtu", ".mesh", ".node", ".ele", ".tet")


@pytest.mark.parametrize("suffix", TET_SUFFIXES)
@pytest.mark.parametrize("which", ["small_box", "small_cylinder"])
def test_tet_mesh_round_trip(tmp_path, request, suffix, which):
    mesh = request.getfixturevalue(which)
    path = tmp_path / f"object{suffix}"
    write_tet_mesh(path, mesh)
    back = read_tet_mesh(path)
    np.testing.assert_allclose(back.rest_positions, mesh.rest_positions, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(back.tets, mesh.tets)
    assert sorted(p.name for p in tmp_path.iterdir()) == (
        ["object.ele", "object.node"] if suffix in (".node", ".ele") else [path.name])


def test_tet_reader_on_a_hand_written_file(tmp_path):
    path = tmp_path / "two.tet"
    path.write_text(
        "# Tetrahedral mesh generated using\n"
        "# mesh_to_tet.py\n"
        "\n"
        "v 0 0 0\n"
        "v 0.01 0 0\n"
        "v 0 0.01 0\n"
        "v 0 0 0.01\n"
        "v 0.01 0.01 0.01\n"
        "t 0 1 2 3\n"
        "t 1 2 4 3\n")     # negatively oriented: flipped on reading
    mesh = read_tet_mesh(path)
    assert (mesh.vertex_count, mesh.tet_count) == (5, 2)
    np.testing.assert_array_equal(mesh.rest_positions[4], [0.01, 0.01, 0.01])
    np.testing.assert_array_equal(mesh.tets[0], [0, 1, 2, 3])
    assert sorted(mesh.tets[1].tolist()) == [1, 2, 3, 4]
    assert (mesh.rest_volumes > 0).all()
    assert mesh.volume == pytest.approx(1e-6 / 6 + 1e-6 / 3, rel=1e-12)


def test_tet_writer_matches_defgraspsim_layout(tmp_path, small_box):
    path = tmp_path / "box.tet"
    write_tet_mesh(path, small_box)
    lines = path.read_text().splitlines()
    assert lines[0].startswith("#")
    body = [line for line in lines if not line.startswith("#")]
    assert sum(line.startswith("v ") for line in body) == small_box.vertex_count
    assert body[small_box.vertex_count].split() == ["t", *map(str, small_box.tets[0])]


@pytest.mark.parametrize(("text", "match"), [
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nt 1 2 3 4\n", "1-based"),
    ("v 0 0 0\nv 1 0 0\nx 3\n", "expected 'v x y z'"),
    ("v 0 0 0\nv 1 0\n", "expected 'v x y z'"),
    ("# only a comment\n", "needs both"),
])
def test_tet_reader_rejects_bad_files(tmp_path, text, match):
    path = tmp_path / "bad.tet"
    path.write_text(text)
    with pytest.raises(InvalidInputError, match=match):
        read_tet_mesh(path)


def test_tet_reader_rejects_degenerate_tets(tmp_path):
    path = tmp_path / "flat.tet"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nt 0 1 2 3\n")
    with pytest.raises(InvalidMeshError, match="degenerate"):
        read_tet_mesh(path)


def test_read_errors_name_the_problem(tmp_path, small_box):
    with pytest.raises(InvalidInputError, match="no such file"):
        read_tet_mesh(tmp_path / "missing.msh")
    with pytest.raises(InvalidInputError, match="unknown tet-mesh suffix"):
        read_tet_mesh(tmp_path / "object.xyz")
    with pytest.raises(InvalidInputError, match="tetrahedralize"):
        read_tet_mesh(tmp_path / "object.stl")
    with pytest.raises(InvalidInputError, match="scale"):
        read_tet_mesh(tmp_path / "object.msh", scale=0.0)
    with pytest.raises(InvalidInputError, match="unknown tet-mesh suffix"):
        write_tet_mesh(tmp_path / "object.stl", small_box)


def test_surface_only_msh_is_rejected(tmp_path):
    import meshio

    path = tmp_path / "surface.msh"
    points = np.array([[0.0, 0, 0], [0.01, 0, 0], [0, 0.01, 0]])
    meshio.write(path, meshio.Mesh(points, [("triangle", np.array([[0, 1, 2]]))]),
                 file_format="gmsh22", binary=False)
    with pytest.raises(InvalidInputError, match="no linear tetrahedra"):
        read_tet_mesh(path)


def test_unit_mistakes_warn_with_the_fix(tmp_path, small_box):
    path = tmp_path / "box_mm.tet"
    write_tet_mesh(path, small_box.scaled(1000.0))
    with pytest.warns(MeshQualityWarning, match="--scale 0.001"):
        read_tet_mesh(path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mesh = read_tet_mesh(path, scale=0.001)
    np.testing.assert_allclose(mesh.rest_positions, small_box.rest_positions, atol=1e-15)
    tiny = tmp_path / "box_km.tet"
    write_tet_mesh(tiny, small_box.scaled(1e-3))
    with pytest.warns(MeshQualityWarning, match="under 10 mm"):
        read_tet_mesh(tiny)


@pytest.mark.parametrize(("size", "fix"), [
    (0.62, "--scale"),                   # the pymeshlab bunny: 0.62 units read as metres
    (6.2, "--scale 0.01"), (150.0, "--scale 0.001"), (0.005, "--scale"),
])
def test_implausible_sizes_both_ways(size, fix):
    cube = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]]) * size
    problem = size_problem(cube, source="cube")
    assert fix in problem and "--assume-metres" in problem
    for plausible in (0.011, 0.3, 0.49):
        assert size_problem(cube / size * plausible) == ""


def test_writes_are_atomic(tmp_path, small_box, monkeypatch):
    path = tmp_path / "box.tet"
    write_tet_mesh(path, small_box)
    before = path.read_bytes()

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savetxt", broken)
    with pytest.raises(OSError, match="disk full"):
        write_tet_mesh(path, small_box.scaled(2.0))
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["box.tet"]


def test_quality_of_a_regular_tet():
    s = 1.0 / math.sqrt(2.0)
    regular = TetMesh.from_unoriented(
        np.array([[1.0, 0, -s], [-1, 0, -s], [0, 1, s], [0, -1, s]]) * 0.01, [[0, 1, 2, 3]])
    quality = mesh_quality(regular)
    assert quality.min_dihedral_deg == pytest.approx(math.degrees(math.acos(1 / 3)), abs=1e-9)
    assert quality.max_dihedral_deg == pytest.approx(quality.min_dihedral_deg, abs=1e-9)
    assert quality.min_radius_ratio == pytest.approx(1.0, abs=1e-12)
    assert quality.acceptable and "1 tets" in quality.summary()


def test_quality_flags_a_sliver():
    sliver = TetMesh.from_unoriented(
        np.array([[0.0, 0, 0], [0.01, 0, 0], [0, 0.01, 0], [0.0101, 0.0101, 1e-5]]),
        [[0, 1, 2, 3]])
    quality = mesh_quality(sliver)
    assert quality.sliver_count == 1 and quality.poor_count == 1 and not quality.acceptable
    with pytest.warns(MeshQualityWarning, match="sliver"):
        warn_if_poor(sliver)


@pytest.mark.parametrize("suffix", [".stl", ".obj", ".ply", ".off"])
def test_surface_round_trip(tmp_path, sphere_surface, suffix):
    import trimesh

    vertices, faces = sphere_surface
    path = tmp_path / f"sphere{suffix}"
    trimesh.Trimesh(vertices, faces).export(path)
    read_vertices, read_faces = read_surface_mesh(path)
    assert read_faces.shape == faces.shape
    volume = trimesh.Trimesh(read_vertices, read_faces, process=False).volume
    assert volume == pytest.approx(trimesh.Trimesh(vertices, faces).volume, rel=1e-6)


def test_surface_checks(sphere_surface):
    vertices, faces = sphere_surface
    with pytest.raises(InvalidMeshError, match="not watertight"):
        check_surface(vertices, faces[1:])
    doubled = np.concatenate([faces, faces[:1]])
    with pytest.raises(InvalidMeshError, match="non-manifold"):
        check_surface(vertices, doubled)
    flat = vertices * [1.0, 1.0, 0.0]
    with pytest.raises(InvalidMeshError, match="zero volume"):
        check_surface(flat, faces)
    import trimesh

    _, inward_fixed = check_surface(vertices, faces[:, ::-1])
    assert trimesh.Trimesh(vertices, inward_fixed, process=False).volume > 0
    mixed = faces.copy()
    flip = np.random.default_rng(0).random(len(faces)) < 0.3
    mixed[flip] = mixed[flip, ::-1]
    _, repaired = check_surface(vertices, mixed)
    repaired_mesh = trimesh.Trimesh(vertices, repaired, process=False)
    assert repaired_mesh.is_winding_consistent
    assert repaired_mesh.volume == pytest.approx(trimesh.Trimesh(vertices, faces).volume)


def test_point_cloud_in_a_ply_is_not_a_surface(tmp_path, sphere_surface):
    import trimesh

    path = tmp_path / "cloud.ply"
    trimesh.PointCloud(sphere_surface[0]).export(path)
    with pytest.raises(InvalidInputError, match="point cloud"):
        read_surface_mesh(path)
    points, _ = read_point_cloud(path)
    np.testing.assert_allclose(points, sphere_surface[0], atol=1e-6)


def test_point_cloud_text_formats(tmp_path, sphere_surface):
    points = sphere_surface[0]
    normals = points / np.linalg.norm(points, axis=1, keepdims=True)
    xyz = tmp_path / "cloud.xyz"
    np.savetxt(xyz, np.hstack([points, normals]))
    read_points, read_normals = read_point_cloud(xyz)
    np.testing.assert_allclose(read_points, points)
    np.testing.assert_allclose(read_normals, normals)
    pcd = tmp_path / "cloud.pcd"
    header = ("# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
              f"WIDTH {len(points)}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {len(points)}\n"
              "DATA ascii\n")
    pcd.write_text(header + "\n".join(" ".join(f"{c:.9g}" for c in p) for p in points) + "\n")
    read_points, read_normals = read_point_cloud(pcd)
    np.testing.assert_allclose(read_points, points, atol=1e-9)
    assert read_normals is None
    binary = tmp_path / "binary.pcd"
    binary.write_text(header.replace("DATA ascii", "DATA binary"))
    with pytest.raises(InvalidInputError, match="ascii"):
        read_point_cloud(binary)


def test_module_imports_no_heavy_library_at_import_time():
    import subprocess
    import sys

    code = ("import sys, softgrasp.io; bad = {'meshio', 'trimesh', 'gmsh', 'h5py'} & "
            "set(sys.modules); assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True,
                   env={"PYTHONPATH": str(Path(meshes.__file__).parents[2])})


def test_msh_written_by_gmsh_itself(tmp_path):
    """gmsh's own .msh 4.1 (entities, surface triangles, boundary nodes) reads as tets only."""
    import gmsh

    path = tmp_path / "gmsh_cylinder.msh"
    gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.occ.addCylinder(0, 0, 0, 0, 0, 0.05, 0.02)
        gmsh.model.occ.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeMax", 0.01)
        gmsh.model.mesh.generate(3)
        gmsh.write(str(path))
    finally:
        gmsh.finalize()
    mesh = read_tet_mesh(path)
    assert mesh.volume == pytest.approx(math.pi * 0.02**2 * 0.05, rel=0.05)


def test_ply_point_cloud_with_normals(tmp_path, sphere_surface):
    points = sphere_surface[0][:200]
    normals = points / np.linalg.norm(points, axis=1, keepdims=True)
    path = tmp_path / "cloud.ply"
    header = (f"ply\nformat ascii 1.0\nelement vertex {len(points)}\nproperty float x\n"
              "property float y\nproperty float z\nproperty float nx\nproperty float ny\n"
              "property float nz\nend_header\n")
    rows = "\n".join(" ".join(f"{c:.9g}" for c in row) for row in np.hstack([points, normals]))
    path.write_text(header + rows + "\n")
    read_points, read_normals = read_point_cloud(path)
    np.testing.assert_allclose(read_points, points, atol=1e-7)
    assert read_normals is not None
    np.testing.assert_allclose(read_normals, normals, atol=1e-6)


def test_open_surfaces_name_the_holes(sphere_surface):
    vertices, faces = sphere_surface
    with pytest.raises(InvalidMeshError, match="--close-holes"):
        check_surface(vertices, faces[3:])          # a small hole: fill it
    rims = hole_rims(vertices, faces[3:])
    assert len(rims) == 1 and 0 < rims[0] < 0.08   # shorter than the sphere is across
    cap = vertices[faces].mean(axis=1)[:, 2] > -0.01   # the upper half-sphere: a range view
    with pytest.raises(InvalidMeshError, match="single-view range scan"):
        check_surface(vertices, faces[cap])


def test_textured_obj_seams_are_welded(tmp_path, sphere_surface):
    """An OBJ with texture coordinates repeats vertices along the seams; they are merged."""
    vertices, faces = sphere_surface
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in vertices]
    lines += [f"vt {u:.3f} 0.5" for u in np.linspace(0, 1, 3 * len(faces))]
    lines += [f"f {a + 1}/{3 * i + 1} {b + 1}/{3 * i + 2} {c + 1}/{3 * i + 3}"
              for i, (a, b, c) in enumerate(faces)]
    path = tmp_path / "textured.obj"
    path.write_text("\n".join(lines) + "\n")
    read_vertices, read_faces = read_surface_mesh(path)
    assert len(read_vertices) == len(vertices) and len(read_faces) == len(faces)

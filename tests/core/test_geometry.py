"""TetMesh validation, primitives, transforms and the Deserno directions."""

import math

import numpy as np
import pytest

from softgrasp.errors import InvalidGraspError, InvalidMeshError
from softgrasp.geometry import DESERNO_16_INRADIUS, TetMesh, gravity_directions
from softgrasp.geometry import transforms as tf
from softgrasp.geometry.gripper import GripperGeometry
from softgrasp.geometry.primitives import box_surface_mesh, box_tet_mesh

UNIT_TET = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])

S2, S3 = math.sqrt(2) / 2, math.sqrt(3) / 2
SPEC_TABLE = np.array([
    (0.5, 0, S3), (0, 0.5, S3), (-0.5, 0, S3), (0, -0.5, S3),
    (1, 0, 0), (S2, S2, 0), (0, 1, 0), (-S2, S2, 0),
    (-1, 0, 0), (-S2, -S2, 0), (0, -1, 0), (S2, -S2, 0),
    (0.5, 0, -S3), (0, 0.5, -S3), (-0.5, 0, -S3), (0, -0.5, -S3),
])


def test_deserno_16_matches_spec_table_and_is_symmetric():
    d = gravity_directions(16)
    np.testing.assert_allclose(d, SPEC_TABLE, atol=1e-15)
    assert {tuple(np.round(v, 12)) for v in d} == {tuple(np.round(-v, 12)) for v in d}
    assert DESERNO_16_INRADIUS == pytest.approx(0.801362587967236, abs=1e-15)


def test_unit_cube_has_volume_one_and_a_closed_surface():
    mesh = box_tet_mesh([1, 1, 1], [3, 2, 4])
    assert mesh.volume == pytest.approx(1.0, rel=1e-12)
    assert (mesh.rest_volumes > 0).all()
    faces = mesh.surface_faces
    edges = np.sort(faces[:, [[0, 1], [1, 2], [2, 0]]].reshape(-1, 2), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert (counts == 2).all()  # watertight
    # outward: the divergence theorem gives the volume from the oriented surface
    x = mesh.rest_positions[faces]
    signed = np.einsum("ij,ij->i", x[:, 0], np.cross(x[:, 1], x[:, 2])).sum() / 6
    assert signed == pytest.approx(1.0, rel=1e-12)
    assert mesh.lumped_vertex_volumes.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(mesh.center_of_mass(), 0, atol=1e-15)


def test_box_surface_mesh_is_watertight_and_fine_enough():
    vertices, faces = box_surface_mesh([0, 0, 0], [0.01, 0.02, 0.05], edge_length=0.002)
    edges = np.sort(faces[:, [[0, 1], [1, 2], [2, 0]]].reshape(-1, 2), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert (counts == 2).all()
    lengths = np.linalg.norm(vertices[edges[:, 0]] - vertices[edges[:, 1]], axis=1)
    assert lengths.max() <= 0.002 * math.sqrt(2) + 1e-12


@pytest.mark.parametrize(
    ("positions", "tets", "message"),
    [
        (UNIT_TET, [[0, 2, 1, 3]], "inverted"),
        (UNIT_TET, [[0, 1, 2, 2]], "repeat"),
        (UNIT_TET, [[0, 1, 2, 4]], r"\[0, 4\)"),
        (np.vstack([UNIT_TET[:3], [0.5, 0.5, 0]]), [[0, 1, 2, 3]], "degenerate"),
        (np.vstack([UNIT_TET, [5, 5, 5]]), [[0, 1, 2, 3]], "belong to no tet"),
        (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, np.nan]]), [[0, 1, 2, 3]], "NaN"),
        (UNIT_TET[:, :2], [[0, 1, 2, 3]], "shape"),
    ],
)
def test_bad_meshes_raise_with_a_reason(positions, tets, message):
    with pytest.raises(InvalidMeshError, match=message):
        TetMesh(np.asarray(positions, float), np.asarray(tets))


def test_non_manifold_face_is_rejected():
    apexes = [[0.3, 0.3, 1.0], [0.3, 0.3, 2.0], [0.2, 0.2, -1.0]]
    positions = np.vstack([UNIT_TET[:3], apexes])
    # three tets on the same base triangle
    with pytest.raises(InvalidMeshError, match="non-manifold"):
        TetMesh.from_unoriented(positions, [[0, 1, 2, 3], [0, 1, 2, 4], [0, 1, 2, 5]])


def test_from_unoriented_flips_and_drops_unused():
    positions = np.vstack([UNIT_TET, [9, 9, 9]])
    mesh = TetMesh.from_unoriented(positions, [[0, 2, 1, 3]])
    assert mesh.vertex_count == 4 and mesh.rest_volumes[0] == pytest.approx(1 / 6)


def test_mesh_transforms_return_copies():
    mesh = box_tet_mesh([1, 2, 3], [1, 1, 1])
    moved = mesh.translated([1, 0, 0])
    assert moved is not mesh and moved.rest_positions[:, 0].min() == pytest.approx(0.5)
    assert mesh.scaled(2.0).volume == pytest.approx(8 * mesh.volume)
    X = np.eye(4)
    X[:3, :3] = tf.rotation_about_axis([0, 0, 1], 0.3)
    assert mesh.transformed(X).volume == pytest.approx(mesh.volume)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pose_round_trip(seed):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    pose = np.concatenate([rng.normal(size=3), q if q[0] >= 0 else -q])
    X = tf.pose_to_matrix(pose)
    tf.check_rigid(X)
    np.testing.assert_allclose(tf.matrix_to_pose(X), pose, atol=1e-12)
    np.testing.assert_allclose(tf.invert(X) @ X, np.eye(4), atol=1e-12)


def test_quaternion_is_scalar_first():
    # 90 degrees about z: (w, x, y, z) = (cos 45, 0, 0, sin 45)
    R = tf.quaternion_wxyz_to_matrix([S2, 0, 0, S2])
    np.testing.assert_allclose(R @ [1, 0, 0], [0, 1, 0], atol=1e-15)


@pytest.mark.parametrize("pose", [np.zeros(7), np.array([0, 0, 0, 1, 1, 0, 0.0]), np.ones(6)])
def test_bad_poses_raise(pose):
    with pytest.raises(InvalidGraspError):
        tf.pose_to_matrix(pose)


def test_gripper_geometry():
    g = GripperGeometry()
    lo, hi = g.finger_box(0, 0.08)
    assert hi[0] == pytest.approx(-0.04) and lo[2] == pytest.approx(0.0584)
    lo, hi = g.finger_box(1, 0.02)
    assert lo[0] == pytest.approx(0.01)
    with pytest.raises(InvalidGraspError, match="opening"):
        g.finger_box(0, 0.1)
    with pytest.raises(InvalidGraspError, match="standoff"):
        GripperGeometry(standoff=0.2)

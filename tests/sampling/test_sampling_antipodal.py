"""The antipodal sampler: opening, friction cone, collisions (checked independently), seeds."""

from __future__ import annotations

import argparse
import math

import numpy as np
import pytest

from softgrasp.errors import InvalidGraspError, InvalidInputError, SoftGraspWarning
from softgrasp.geometry.gripper import GripperGeometry
from softgrasp.geometry.primitives import box_tet_mesh
from softgrasp.geometry.transforms import apply, invert, pose_to_matrix
from softgrasp.objects import load_object
from softgrasp.sampling import MIN_GRASP_WIDTH, GraspCandidates, sample_antipodal_grasps
from softgrasp.sampling.antipodal import PAIR_AXIS_TOLERANCE_DEG, PAIR_SEPARATION_FRACTION

GRIPPER = GripperGeometry()
MU = 0.8


def _box_points(lower, upper, counts=(5, 5, 9)):
    axes = [np.linspace(lo, hi, n) for lo, hi, n in zip(lower, upper, counts, strict=True)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def _surface(mesh):
    import trimesh

    return trimesh.Trimesh(mesh.rest_positions, mesh.surface_faces, process=False)


@pytest.fixture(scope="module", params=["box", "pear", "torus", "banana"])
def sampled(request):
    mesh = load_object(request.param)
    return request.param, mesh, sample_antipodal_grasps(mesh, count=40, rng=7)


def test_count_shapes_and_frames(sampled):
    _, _, grasps = sampled
    assert isinstance(grasps, GraspCandidates) and len(grasps) == 40
    for pose, X in zip(grasps.poses, grasps.X_object_grasp, strict=True):
        np.testing.assert_allclose(pose_to_matrix(pose), X, atol=1e-12)
    assert not grasps.poses.flags.writeable


def test_contacts_within_the_opening_and_at_the_pads(sampled):
    _, _, grasps = sampled
    assert (grasps.widths > 0).all() and (grasps.widths <= GRIPPER.max_opening).all()
    for X, contacts, width in zip(grasps.X_object_grasp, grasps.contact_points, grasps.widths,
                                  strict=True):
        local = apply(invert(X), contacts)
        np.testing.assert_allclose(local, [[-width / 2, 0, GRIPPER.standoff],
                                           [width / 2, 0, GRIPPER.standoff]], atol=1e-9)
        lower, upper = GRIPPER.closing_region_box()
        assert ((local >= lower - 1e-12) & (local <= upper + 1e-12)).all()


def test_antipodal_within_the_friction_cone(sampled):
    _, mesh, grasps = sampled
    cos_cone = math.cos(math.atan(MU))
    axes = grasps.contact_points[:, 1] - grasps.contact_points[:, 0]
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    normals = grasps.contact_normals
    np.testing.assert_allclose(np.linalg.norm(normals, axis=2), 1.0, atol=1e-12)
    assert (np.einsum("nd,nd->n", -normals[:, 0], axes) >= cos_cone - 1e-12).all()
    assert (np.einsum("nd,nd->n", normals[:, 1], axes) >= cos_cone - 1e-12).all()
    # the contacts are on the surface
    surface = _surface(mesh)
    _, distance, _ = surface.nearest.on_surface(grasps.contact_points.reshape(-1, 3))
    assert distance.max() < 1e-9


def test_collision_free_with_object_and_platform(sampled):
    """Independent check: dense points of the palm and finger boxes (full opening) are outside
    the object and above the platform, and no object vertex lies inside a box."""
    name, mesh, grasps = sampled
    surface = _surface(mesh)
    platform = mesh.rest_positions[:, 2].min()
    boxes = [GRIPPER.palm_box(), GRIPPER.finger_box(0, GRIPPER.max_opening),
             GRIPPER.finger_box(1, GRIPPER.max_opening)]
    points = np.concatenate([_box_points(lo, hi) for lo, hi in boxes])
    for X in grasps.X_object_grasp:
        world = apply(X, points)
        assert world[:, 2].min() >= platform - 1e-12, name
        assert not surface.contains(world).any(), name
        local_vertices = apply(invert(X), mesh.rest_positions)
        for lo, hi in boxes:
            assert not ((local_vertices > lo) & (local_vertices < hi)).all(axis=1).any(), name


def test_seeded_and_reproducible():
    mesh = load_object("sphere_flat_base")
    first = sample_antipodal_grasps(mesh, count=12, rng=3)
    again = sample_antipodal_grasps(mesh, count=12, rng=3)
    np.testing.assert_array_equal(first.poses, again.poses)
    assert first.seed_entropy == 3
    other = sample_antipodal_grasps(mesh, count=12, rng=4)
    assert not np.allclose(first.poses, other.poses)
    more = sample_antipodal_grasps(mesh, count=30, rng=3)   # adding candidates keeps the first
    np.testing.assert_array_equal(more.poses[:12], first.poses)
    from_generator = sample_antipodal_grasps(mesh, count=5, rng=np.random.default_rng(3))
    assert len(from_generator) == 5
    fresh = sample_antipodal_grasps(mesh, count=5, rng=None)
    replay = sample_antipodal_grasps(mesh, count=5, rng=fresh.seed_entropy)
    np.testing.assert_array_equal(fresh.poses, replay.poses)


def test_rolls_first_gives_rolls_of_one_pair():
    mesh = load_object("short_cylinder")
    grasps = sample_antipodal_grasps(mesh, count=20, roll_count=6, rng=0, order="rolls_first")
    assert len(np.unique(grasps.attempt_ids)) < len(grasps)
    same = grasps.attempt_ids == grasps.attempt_ids[0]
    np.testing.assert_allclose(grasps.contact_points[same], grasps.contact_points[same][:1]
                               .repeat(same.sum(), axis=0))


def test_object_too_wide_for_the_gripper():
    huge = box_tet_mesh((0.2, 0.2, 0.2), (2, 2, 2))
    with pytest.raises(InvalidGraspError, match="80 mm opening"):
        sample_antipodal_grasps(huge, count=5, max_attempts=200, rng=0)


def test_too_few_grasps_warns():
    mesh = load_object("torus")
    with pytest.warns(SoftGraspWarning, match="found only"):
        grasps = sample_antipodal_grasps(mesh, count=50, max_attempts=100, rng=0)
    assert 0 < len(grasps) < 50


@pytest.mark.parametrize(("options", "match"), [
    ({"count": 0}, "count"), ({"friction": 0.0}, "friction"), ({"roll_count": 0}, "roll"),
    ({"rng": -1}, "seed"), ({"rng": "seed"}, "Generator"), ({"max_attempts": 0}, "attempts"),
    ({"min_width": 0.09}, "min_width"), ({"order": "random"}, "order"),
    ({"separation": -1.0}, "separation"),
])
def test_bad_options(options, match):
    with pytest.raises(InvalidInputError, match=match):
        sample_antipodal_grasps(box_tet_mesh((0.04, 0.04, 0.04), (1, 1, 1)), **options)


def test_cli_sample_writes_a_grasp_file(tmp_path, capsys):
    from softgrasp.cli import _sample
    from softgrasp.io.grasps import read_grasps

    parser = argparse.ArgumentParser()
    _sample.add_args(parser)
    out = tmp_path / "grasps.h5"
    assert _sample.run(parser.parse_args(["box", "-n", "10", "-o", str(out), "--seed", "1"])) == 0
    poses = read_grasps(out)
    expected = sample_antipodal_grasps(load_object("box"), count=10, rng=1).poses
    np.testing.assert_array_equal(poses, expected)
    assert "seed: 1" in capsys.readouterr().out
    assert _sample.run(parser.parse_args(["teapot.msh", "-o", str(tmp_path / "x.h5")])) == 2
    assert "no such file" in capsys.readouterr().err
    assert _sample.run(parser.parse_args(["box", "-o", str(tmp_path / "x.txt")])) == 2
    assert not (tmp_path / "x.txt").exists() and not (tmp_path / "x.h5").exists()


def _same_place(grasps, i, j, separation):
    centres = grasps.contact_points.mean(axis=1)
    axes = grasps.contact_points[:, 1] - grasps.contact_points[:, 0]
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    return (np.linalg.norm(centres[i] - centres[j]) < separation
            and abs(axes[i] @ axes[j]) >= math.cos(math.radians(PAIR_AXIS_TOLERANCE_DEG)))


@pytest.mark.parametrize("name", ["short_cylinder", "box", "tall_cylinder"])
def test_pairs_first_spreads_the_candidates(name):
    """The default order: one pose per place, no two of the first candidates at one place,
    against DefGraspSim's order, which repeats places."""
    mesh = load_object(name)
    separation = PAIR_SEPARATION_FRACTION * np.ptp(mesh.rest_positions, axis=0).max()
    spread = sample_antipodal_grasps(mesh, count=10, rng=2)
    assert len(np.unique(spread.attempt_ids)) == 10
    assert not any(_same_place(spread, i, j, separation)
                   for i in range(10) for j in range(i))
    defgraspsim = sample_antipodal_grasps(mesh, count=10, rng=2, order="rolls_first",
                                          min_width=0.002)
    assert len(np.unique(defgraspsim.attempt_ids)) < 10


def test_pairs_first_fills_with_rolls_when_places_run_out():
    mesh = load_object("box")
    # one "place" spans the whole box: the first pair, then its rolls, then near pairs
    grasps = sample_antipodal_grasps(mesh, count=12, rng=1, separation=1.0, roll_count=4)
    assert len(grasps) == 12
    first = grasps.attempt_ids[0]
    assert grasps.attempt_ids[1] != first   # near-duplicate pairs come before more rolls
    assert (grasps.attempt_ids == first).sum() >= 1


def test_narrow_and_wide_pairs_are_rejected():
    plate = box_tet_mesh((0.006, 0.06, 0.06), (1, 6, 6))   # 6 mm thick plate on its edge
    grasps = sample_antipodal_grasps(plate, count=8, rng=0, max_attempts=2000)
    assert (grasps.widths >= MIN_GRASP_WIDTH).all()
    assert grasps.rejections["width"] > 0
    thin = sample_antipodal_grasps(plate, count=8, rng=0, min_width=0.002, max_attempts=2000)
    assert (thin.widths < MIN_GRASP_WIDTH).any()     # the pinch across the plate, when allowed


def _closest_box_gap(mesh, X, boxes):
    """Smallest distance [m] from an object vertex to the palm and finger boxes (grasp frame)."""
    local = apply(invert(X), mesh.rest_positions)
    gaps = [np.linalg.norm(np.maximum(np.maximum(lo - local, local - hi), 0.0), axis=1).min()
            for lo, hi in boxes]
    return min(gaps)


def test_clearance_keeps_the_open_gripper_away_from_the_object():
    mesh = load_object("pear")
    boxes = [GRIPPER.palm_box(), GRIPPER.finger_box(0, GRIPPER.max_opening),
             GRIPPER.finger_box(1, GRIPPER.max_opening)]
    clearance = 4e-3
    grazing = sample_antipodal_grasps(mesh, count=30, rng=3)
    kept = sample_antipodal_grasps(mesh, count=30, rng=3, clearance=clearance)
    # Without it some candidates come closer than the clearance (so the check below can fail).
    assert min(_closest_box_gap(mesh, X, boxes) for X in grazing.X_object_grasp) < clearance
    assert len(kept.poses) == 30
    assert min(_closest_box_gap(mesh, X, boxes) for X in kept.X_object_grasp) >= clearance
    with pytest.raises(InvalidInputError, match="clearance"):
        sample_antipodal_grasps(mesh, count=3, clearance=-1e-3)

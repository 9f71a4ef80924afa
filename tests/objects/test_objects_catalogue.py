"""The built-in objects: names, frames, volumes, graspability, quality, determinism, cache."""

from __future__ import annotations

import argparse
import math

import numpy as np
import pytest

from softgrasp import objects
from softgrasp.errors import InvalidInputError
from softgrasp.geometry.gripper import GripperGeometry
from softgrasp.geometry.quality import mesh_quality
from softgrasp.objects import list_objects, load_object, object_spec

NAMES = ("tall_cylinder", "short_cylinder", "box", "sphere_flat_base", "ellipsoid", "capsule",
         "frustum", "torus", "banana", "pear")


def test_the_ten_stable_names():
    assert list_objects() == NAMES
    for name in NAMES:
        spec = object_spec(name)
        assert spec.name == name and spec.description and spec.analytic_volume > 0
        assert set(spec.edge_lengths) == set(objects.RESOLUTIONS)


@pytest.mark.parametrize("name", NAMES)
def test_coarse_object_frame_size_and_quality(name):
    spec = object_spec(name)
    mesh = load_object(name)
    assert 320 <= mesh.vertex_count <= 480
    np.testing.assert_allclose(mesh.center_of_mass(), 0.0, atol=1e-12)
    extent = np.ptp(mesh.rest_positions, axis=0)
    np.testing.assert_allclose(extent, spec.extent, atol=0.002)
    assert 0 < spec.grasp_width < GripperGeometry().max_opening
    assert mesh.volume == pytest.approx(spec.analytic_volume, rel=0.05)
    assert mesh.volume <= spec.analytic_volume * (1 + 1e-9)   # inscribed in the solid
    quality = mesh_quality(mesh)
    assert quality.min_dihedral_deg >= objects.QUALITY_MIN_DIHEDRAL_DEG
    assert quality.min_radius_ratio >= objects.QUALITY_MIN_RADIUS_RATIO


@pytest.mark.parametrize("name", NAMES)
def test_medium_volume_within_two_percent_of_analytic(name):
    mesh = load_object(name, "medium")
    assert 1200 <= mesh.vertex_count <= 1800
    assert mesh.volume == pytest.approx(object_spec(name).analytic_volume, rel=0.02)


def test_resting_pose_is_stable():
    """The centre of mass lies above the support: a vertical through it hits the bottom."""
    for name in NAMES:
        mesh = load_object(name)
        z = mesh.rest_positions[:, 2]
        bottom = mesh.rest_positions[z <= z.min() + 1e-3, :2]
        if name == "torus":   # rests on a ring around the centre of mass
            radii = np.linalg.norm(bottom, axis=1)
            assert radii.min() > 0.02
            continue
        assert len(bottom) >= 3, name
        # com (origin) inside the bounding box of the support contact points
        assert (bottom.min(axis=0) < 0).all() and (bottom.max(axis=0) > 0).all(), name


def test_generation_is_deterministic():
    first = objects.generate_object("pear")
    second = objects.generate_object("pear")
    np.testing.assert_array_equal(first.rest_positions, second.rest_positions)
    np.testing.assert_array_equal(first.tets, second.tets)


def test_cache_round_trip(private_object_cache):
    objects._MEMO.pop(("box", "coarse"), None)  # another test may have loaded it already
    for stale in (private_object_cache / "objects").glob("box-coarse-*.npz"):
        stale.unlink()
    mesh = load_object("box")
    files = sorted(p.name for p in (private_object_cache / "objects").glob("box-coarse-*.npz"))
    assert len(files) == 1
    objects._MEMO.pop(("box", "coarse"))
    cached = load_object("box")
    assert cached is not mesh
    np.testing.assert_array_equal(cached.rest_positions, mesh.rest_positions)
    np.testing.assert_array_equal(cached.tets, mesh.tets)
    assert load_object("box") is cached


def test_corrupt_cache_is_regenerated(private_object_cache):
    load_object("frustum", cache=False)
    path = objects._cache_path("frustum", "coarse")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"not an npz file")
    objects._MEMO.pop(("frustum", "coarse"), None)
    with pytest.warns(UserWarning, match="unreadable cached mesh"):
        mesh = load_object("frustum")
    assert mesh.vertex_count > 300


def test_unknown_names_and_resolutions():
    with pytest.raises(InvalidInputError, match="tall_cylinder, short_cylinder"):
        load_object("teapot")
    with pytest.raises(InvalidInputError, match="coarse, medium, fine, timing"):
        load_object("box", "ultra")


def test_cli_lists_objects(capsys):
    from softgrasp.cli import _objects

    parser = argparse.ArgumentParser()
    _objects.add_args(parser)
    assert _objects.run(parser.parse_args([])) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in NAMES)
    assert _objects.run(parser.parse_args(["--mesh", "--json"])) == 0
    import json

    rows = json.loads(capsys.readouterr().out)
    # every built-in name a command accepts is listed: the ten, then the extras
    assert [row["name"] for row in rows] == [*NAMES, "cylinder"]
    assert [row["catalogue"] for row in rows] == [True] * len(NAMES) + [False]
    assert all(320 <= row["vertices"] <= 480 for row in rows)
    from softgrasp.cli import main

    assert main(["objects", "--density", "-1"]) == 2  # main turns the error into exit code 2
    assert "density" in capsys.readouterr().err


def test_builtin_names_resolve_with_and_without_the_prefix():
    from softgrasp.objects import builtin_names, load_builtin, resolve_builtin

    assert resolve_builtin("box") == resolve_builtin("builtin:box") == "box"
    assert resolve_builtin("builtin:cylinder") == "cylinder"
    assert resolve_builtin("teapot.msh") is None          # maybe a file: not for this function
    with pytest.raises(InvalidInputError, match="cylinder"):
        resolve_builtin("builtin:teapot")
    assert builtin_names()[-1] == "cylinder" and "cylinder" not in NAMES
    cylinder = load_builtin("cylinder")
    assert cylinder.volume == pytest.approx(math.pi * 0.03**2 * 0.10, rel=0.03)


@pytest.mark.sim
def test_every_command_takes_builtin_names(tmp_path, capsys):
    """`box` and `builtin:box` for mesh, sample and squeeze (plan: tests/experiments)."""
    from softgrasp.cli import main
    from softgrasp.io.grasps import read_grasps

    assert main(["mesh", "box", "-o", str(tmp_path / "box.msh"), "--no-progress"]) == 0
    assert main(["mesh", "builtin:cylinder", "-o", str(tmp_path / "cyl.tet"),
                 "--no-progress"]) == 0
    grasps = tmp_path / "box.h5"
    assert main(["sample", "builtin:box", "-n", "2", "--seed", "0", "-o", str(grasps)]) == 0
    assert read_grasps(grasps).shape == (2, 7)
    assert main(["squeeze", "builtin:box", "--grasps", str(grasps), "--force", "1",
                 "--steps", "1", "--out", str(tmp_path / "run.h5"), "--no-progress"]) == 0
    assert main(["sample", "builtin:teapot", "-o", str(tmp_path / "t.h5")]) == 2
    assert "built-in objects are" in capsys.readouterr().err

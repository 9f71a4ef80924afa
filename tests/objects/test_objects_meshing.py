"""Surfaces and scans to tet meshes: target size, determinism, deviation, slivers, pose, scratch."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from softgrasp.errors import InvalidInputError, InvalidMeshError, MeshQualityWarning
from softgrasp.geometry.mesh import TetMesh
from softgrasp.geometry.primitives import box_tet_mesh
from softgrasp.geometry.quality import mesh_quality
from softgrasp.objects import meshing
from softgrasp.objects.meshing import (
    MAX_SURFACE_ERROR,
    MeshingMethod,
    mesh_surface,
    reconstruct_point_cloud,
    surface_deviation,
    sweep_stale_scratch,
    tetrahedralize_surface,
    thin_point_cloud,
)
from softgrasp.objects.pose import placed_mesh, resting_pose, stable_facets

pymeshlab = pytest.importorskip("pymeshlab", reason="the scan pipeline needs the [scan] extra")

SPHERE_VOLUME = 4 / 3 * math.pi * 0.04**3


def test_the_target_vertex_count_is_met(sphere_surface):
    vertices, faces = sphere_surface
    report = mesh_surface(vertices, faces, target_vertices=900, method="gmsh")
    assert abs(report.mesh.vertex_count / 900 - 1) <= meshing.SEARCH_TOLERANCE + 1e-9
    assert report.mesh.volume == pytest.approx(SPHERE_VOLUME, rel=0.03)
    assert report.quality.acceptable and report.reproducible
    assert report.deviation.relative <= MAX_SURFACE_ERROR
    assert report.method is MeshingMethod.GMSH and report.attempts[-1][1] > 0
    assert "target 900" in report.summary()


def test_same_input_same_mesh_in_separate_processes(tmp_path, sphere_surface):
    """gmsh is the default because it is deterministic (fTetWild shuffles with
    std::random_device); the same surface meshed in two fresh processes gives one mesh."""
    vertices, faces = sphere_surface
    np.savez(tmp_path / "surface.npz", vertices=vertices, faces=faces)
    code = ("import hashlib, sys, numpy as np\n"
            "from softgrasp.objects.meshing import mesh_surface\n"
            "data = np.load(sys.argv[1])\n"
            "mesh = mesh_surface(data['vertices'], data['faces'], target_vertices=400).mesh\n"
            "print(hashlib.sha256(mesh.rest_positions.tobytes() + mesh.tets.tobytes())"
            ".hexdigest(), mesh.vertex_count)\n")
    env = {**os.environ, "PYTHONPATH": str(Path(meshing.__file__).parents[2])}
    digests = {subprocess.run([sys.executable, "-c", code, str(tmp_path / "surface.npz")],
                              capture_output=True, text=True, check=True, env=env).stdout
               for _ in range(2)}
    assert len(digests) == 1, digests


def test_surface_deviation_known_answer(sphere_surface):
    vertices, faces = sphere_surface
    mesh = tetrahedralize_surface(vertices, faces, target_vertices=400)
    shrunk = TetMesh(mesh.rest_positions * 0.9, mesh.tets)
    exact = surface_deviation(vertices, faces, mesh)
    off = surface_deviation(vertices, faces, shrunk)
    # a 10 % smaller copy of a 40 mm sphere lies 4 mm inside it (to the meshes' chord errors)
    assert off.hausdorff == pytest.approx(0.004, abs=0.0008)
    assert exact.hausdorff < 0.001 and off.size == pytest.approx(0.08, rel=1e-3)


def test_a_deviation_over_the_tolerance_is_an_error(sphere_surface, monkeypatch):
    """Without pymeshlab gmsh remeshes the surface itself at the edge length: 30 mm chords on a
    40 mm sphere cut at least h^2 / (8 r) = 2.8 mm (3.5 % of its size) inside it."""
    monkeypatch.setattr(meshing, "_pymeshlab", lambda: None)
    vertices, faces = sphere_surface
    with pytest.raises(InvalidMeshError, match="--max-surface-error 0.0"):
        mesh_surface(vertices, faces, edge_length=0.03, method="gmsh")
    report = mesh_surface(vertices, faces, edge_length=0.03, method="gmsh",
                          max_surface_error=0.1)
    assert 0.035 < report.deviation.relative < 0.1


def test_a_missed_target_warns_with_what_and_why(sphere_surface):
    vertices, faces = sphere_surface
    # a 0.2 mm envelope (a quarter of 1 % of 80 mm) keeps the surface fine: far over 60 vertices
    with pytest.warns(MeshQualityWarning, match="asked for 60 vertices, obtained"):
        report = mesh_surface(vertices, faces, target_vertices=60, max_surface_error=0.01)
    assert report.mesh.vertex_count > 1.25 * 60


def test_dense_input_is_decimated_first():
    import trimesh

    dense = trimesh.creation.icosphere(subdivisions=6, radius=0.04)     # 81920 triangles
    report = mesh_surface(dense.vertices, dense.faces, target_vertices=500)
    assert any(note.startswith("decimated 81920 ->") for note in report.notes)
    assert report.mesh.volume == pytest.approx(SPHERE_VOLUME, rel=0.03)


def test_boundary_slivers_are_peeled():
    cube = box_tet_mesh((0.03, 0.03, 0.03), (3, 3, 3))
    top = np.flatnonzero(np.isclose(cube.rest_positions[cube.surface_faces][:, :, 2], 0.015)
                         .all(axis=1))[0]
    a, b, c = cube.surface_faces[top]
    apex = cube.rest_positions[[a, b, c]].mean(axis=0) + [0.0, 0.0, 2e-5]   # a flat cap
    positions = np.vstack([cube.rest_positions, apex])
    tets = np.vstack([cube.tets, [a, b, c, len(positions) - 1]])
    capped = TetMesh.from_unoriented(positions, tets)
    assert not mesh_quality(capped).acceptable
    repaired, note = meshing._repair_slivers(capped)
    assert mesh_quality(repaired).acceptable and note == "peeled 1 flat boundary tets (slivers)"
    assert repaired.vertex_count == cube.vertex_count


def test_bad_options(sphere_surface):
    vertices, faces = sphere_surface
    for options, match in [({"target_vertices": 500, "edge_length": 0.01}, "not both"),
                           ({"method": "tetgen"}, "method"),
                           ({"target_vertices": 0}, "target_vertices"),
                           ({"edge_length": -1.0}, "edge_length"),
                           ({"max_surface_error": 0.0}, "max_surface_error")]:
        with pytest.raises(InvalidInputError, match=match):
            mesh_surface(vertices, faces, **options)
    with pytest.raises(InvalidMeshError, match="not watertight"):
        mesh_surface(vertices, faces[2:], target_vertices=500)


def test_close_holes_repairs_a_small_hole(sphere_surface):
    vertices, faces = sphere_surface
    report = mesh_surface(vertices, faces[2:], target_vertices=400, close_holes=20)
    assert report.notes[0].startswith("closed holes of up to 20 edges")
    assert report.mesh.volume == pytest.approx(SPHERE_VOLUME, rel=0.03)


def test_ftetwild_scratch_is_removed_and_stale_ones_swept(sphere_surface, tmp_path, monkeypatch):
    if not meshing.ftetwild_available():
        pytest.skip("pytetwild is not installed (extra softgrasp[scan])")
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    stale = tmp_path / f"{meshing.SCRATCH_PREFIX}killed"
    fresh = tmp_path / f"{meshing.SCRATCH_PREFIX}running"
    for folder in (stale, fresh):
        folder.mkdir()
        (folder / "__tracked_surface.stl").write_text("x")
    two_days_ago = time.time() - 2 * 86400
    os.utime(stale, (two_days_ago, two_days_ago))
    work = tmp_path / "cwd"
    work.mkdir()
    monkeypatch.chdir(work)
    vertices, faces = sphere_surface
    report = mesh_surface(vertices, faces, edge_length=0.012, method="ftetwild")
    assert not report.reproducible and report.quality.acceptable
    assert report.mesh.volume == pytest.approx(SPHERE_VOLUME, rel=0.03)
    assert not list(work.iterdir())   # fTetWild's debug file stays out of the cwd
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cwd", fresh.name]

    def crash(*args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(meshing._load_ftetwild(), "tetrahedralize_mesh", crash)
    with pytest.raises(InvalidMeshError, match="fTetWild failed: boom"):
        mesh_surface(vertices, faces, edge_length=0.012, method="ftetwild")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cwd", fresh.name]
    assert sweep_stale_scratch(tmp_path, max_age_s=0.0) == 1


def test_stable_facets_of_a_box_known_answer():
    """Every face of a box is stable; its drop probability is its solid angle over 4 pi, for a
    rectangle a x b at distance d from the centre 4 atan(a b / (2 d sqrt(4 d^2 + a^2 + b^2)))."""
    import trimesh

    size = np.array([0.02, 0.04, 0.06])
    box = trimesh.creation.box(size)
    facets = stable_facets(box.vertices, np.zeros(3))
    assert len(facets) == 6
    assert sum(p for _, p, _ in facets) == pytest.approx(1.0, abs=1e-12)
    for normal, probability, height in facets:
        axis = int(np.argmax(np.abs(normal)))
        a, b = np.delete(size, axis)
        d = size[axis] / 2
        solid = 4 * math.atan(a * b / (2 * d * math.sqrt(4 * d * d + a * a + b * b)))
        assert probability == pytest.approx(solid / (4 * math.pi), rel=1e-9)
        assert height == pytest.approx(d, rel=1e-12)
    assert np.argmax(np.abs(facets[0][0])) == 0    # lies on its largest face, 40 x 60


def test_resting_pose_turns_the_object_onto_the_platform():
    import trimesh

    box = trimesh.creation.box((0.06, 0.02, 0.04))         # thin along y
    pose = resting_pose(box.vertices, box.faces)
    placed = pose.apply(box.vertices)
    np.testing.assert_allclose(np.ptp(placed, axis=0)[2], 0.02, atol=1e-12)   # y became up
    np.testing.assert_allclose(placed.mean(axis=0), 0.0, atol=1e-12)
    assert "stable resting pose" in pose.describe()
    up_x = resting_pose(box.vertices, box.faces, up="-x")
    np.testing.assert_allclose(up_x.rotation @ [-1.0, 0, 0], [0, 0, 1.0], atol=1e-12)
    assert np.linalg.det(up_x.rotation) == pytest.approx(1.0)
    with pytest.raises(InvalidInputError, match="up must be one of"):
        resting_pose(box.vertices, box.faces, up="w")
    mesh, pose = placed_mesh(box_tet_mesh((0.06, 0.02, 0.04), (3, 1, 2)), "y")
    np.testing.assert_allclose(np.ptp(mesh.rest_positions, axis=0), [0.06, 0.04, 0.02],
                               atol=1e-12)
    np.testing.assert_allclose(mesh.center_of_mass(), 0.0, atol=1e-12)


def test_point_clouds_are_thinned_deterministically():
    rng = np.random.default_rng(0)
    directions = rng.normal(size=(20000, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    points = 0.04 * directions
    thinned, normals = thin_point_cloud(points, directions, max_points=3000)
    again, _ = thin_point_cloud(points, directions, max_points=3000)
    assert 1000 < len(thinned) <= 3000 and np.array_equal(thinned, again)
    np.testing.assert_allclose(np.linalg.norm(thinned, axis=1), 0.04)
    assert normals.shape == thinned.shape
    vertices, faces = reconstruct_point_cloud(points, normals=directions, depth=6,
                                              max_points=3000)
    report = mesh_surface(vertices, faces, target_vertices=400)
    assert report.mesh.volume == pytest.approx(SPHERE_VOLUME, rel=0.05)


def test_too_few_points():
    with pytest.raises(InvalidInputError, match="at least 100 points"):
        reconstruct_point_cloud(np.random.default_rng(0).normal(size=(20, 3)) * 0.01)


def test_poisson_reconstruction_of_a_sphere():
    rng = np.random.default_rng(0)
    directions = rng.normal(size=(1500, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    vertices, faces = reconstruct_point_cloud(0.04 * directions, normals=directions,
                                              method="poisson", depth=6)
    import trimesh

    volume = trimesh.Trimesh(vertices, faces, process=False).volume
    assert volume == pytest.approx(SPHERE_VOLUME, rel=0.05)


def test_without_pymeshlab_gmsh_remeshes_and_falls_back(sphere_surface, monkeypatch):
    import gmsh

    monkeypatch.setattr(meshing, "_pymeshlab", lambda: None)

    def refuse():
        raise Exception("Invalid exterior boundary mesh for parametrization")

    monkeypatch.setattr(gmsh.model.mesh, "createGeometry", refuse)
    vertices, faces = sphere_surface
    report = mesh_surface(vertices, faces, edge_length=0.01, method="gmsh")
    assert len(report.mesh.surface_vertex_ids) == len(vertices)   # the input triangles kept
    assert report.mesh.volume == pytest.approx(SPHERE_VOLUME, rel=0.02)
    assert any("pymeshlab is missing" in note for note in report.notes)

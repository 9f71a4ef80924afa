"""``softgrasp mesh``: conversion, tetrahedralization, reports, unit errors, no half writes."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from softgrasp.cli import _mesh
from softgrasp.io.meshes import read_tet_mesh, write_tet_mesh


def run_mesh(*argv: str) -> int:
    parser = argparse.ArgumentParser()
    _mesh.add_args(parser)
    return _mesh.run(parser.parse_args(list(argv)))


def test_convert_a_tet_mesh(tmp_path, small_cylinder, capsys):
    source = tmp_path / "cylinder.msh"
    write_tet_mesh(source, small_cylinder)
    target = tmp_path / "cylinder.tet"
    assert run_mesh(str(source), "-o", str(target), "--density", "500") == 0
    out = capsys.readouterr().out
    assert "[1/2] reading tet mesh" in out and "[2/2] writing" in out
    assert "pose: as in the file" in out
    assert f"vertices: {small_cylinder.vertex_count}" in out
    assert f"mass: {small_cylinder.mass(500.0) * 1e3:.2f} g" in out and "dihedral" in out
    np.testing.assert_allclose(read_tet_mesh(target).rest_positions, small_cylinder.rest_positions)


def test_tetrahedralize_a_surface(tmp_path, sphere_surface, capsys):
    import trimesh

    source = tmp_path / "sphere.stl"
    trimesh.Trimesh(*sphere_surface).export(source)
    target = tmp_path / "sphere.vtu"
    assert run_mesh(str(source), "-o", str(target), "--target-vertices", "600",
                    "--method", "gmsh") == 0
    out = capsys.readouterr().out
    assert "[2/4] tetrahedralizing (~600 vertices, method gmsh)" in out
    assert "[3/4] placing it on the platform" in out and "pose: stable resting pose" in out
    assert "surface deviation from the input" in out
    assert 0.75 * 600 <= read_tet_mesh(target).vertex_count <= 1.25 * 600


def test_millimetres_are_an_error_with_the_fix(tmp_path, sphere_surface, capsys):
    import trimesh

    source = tmp_path / "sphere_mm.stl"
    trimesh.Trimesh(sphere_surface[0] * 1000, sphere_surface[1]).export(source)
    target = tmp_path / "sphere.msh"
    assert run_mesh(str(source), "-o", str(target)) == 2
    err = capsys.readouterr().err
    assert "--scale 0.001" in err and "error" in err and "--assume-metres" in err
    assert not target.exists()
    assert run_mesh(str(source), "-o", str(target), "--assume-metres", "--edge-length",
                    "12", "--no-progress") == 0    # taken as metres: an 80 m sphere
    assert np.ptp(read_tet_mesh(target).rest_positions, axis=0).max() == pytest.approx(80,
                                                                                        rel=0.01)
    assert run_mesh(str(source), "-o", str(target), "--scale", "0.001", "--method", "gmsh",
                    "--edge-length", "0.012") == 0
    assert read_tet_mesh(target).volume == pytest.approx(2.68e-4, rel=0.05)


def test_open_surface_is_an_error(tmp_path, sphere_surface, capsys):
    import trimesh

    source = tmp_path / "open.obj"
    trimesh.Trimesh(sphere_surface[0], sphere_surface[1][5:], process=False).export(source)
    assert run_mesh(str(source), "-o", str(tmp_path / "open.msh")) == 2
    assert "not watertight" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["open.obj"]


def test_builtin_object_and_bad_arguments(tmp_path, capsys):
    assert run_mesh("capsule", "-o", str(tmp_path / "capsule.tet")) == 0
    assert "built-in object capsule" in capsys.readouterr().out
    assert run_mesh("capsule", "-o", str(tmp_path / "capsule.obj")) == 2
    assert "unknown output suffix" in capsys.readouterr().err
    assert run_mesh("teapot", "-o", str(tmp_path / "teapot.msh")) == 2
    assert "built-in object" in capsys.readouterr().err


def test_point_cloud_pipeline(tmp_path, capsys):
    pytest.importorskip("pymeshlab")
    rng = np.random.default_rng(1)
    directions = rng.normal(size=(1500, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    source = tmp_path / "scan.xyz"
    np.savetxt(source, np.hstack([0.04 * directions, directions]))
    target = tmp_path / "scan.msh"
    assert run_mesh(str(source), "-o", str(target), "--target-vertices", "500",
                    "--method", "gmsh") == 0
    out = capsys.readouterr().out
    assert "[2/5] reconstructing the surface (poisson)" in out
    assert read_tet_mesh(target).volume == pytest.approx(2.68e-4, rel=0.06)


def test_remesh_a_tet_mesh_to_a_target(tmp_path, small_cylinder, capsys):
    source = tmp_path / "cylinder.vtk"
    write_tet_mesh(source, small_cylinder)
    target = tmp_path / "finer.msh"
    assert run_mesh(str(source), "-o", str(target), "--target-vertices", "700",
                    "--method", "gmsh") == 0
    assert "[2/3] remeshing its surface (~700 vertices)" in capsys.readouterr().out
    assert 500 < read_tet_mesh(target).vertex_count < 900


def test_size_scale_mass_and_pose_are_printed(tmp_path, sphere_surface, capsys):
    import trimesh

    vertices, faces = sphere_surface
    source = tmp_path / "sphere_cm.obj"
    trimesh.Trimesh(vertices * 100, faces).export(source)      # 8 cm written in centimetres
    target = tmp_path / "sphere.msh"
    assert run_mesh(str(source), "-o", str(target), "--scale", "0.01", "--up", "y",
                    "--target-vertices", "300", "--density", "500", "--no-progress") == 0
    out = capsys.readouterr().out
    mesh = read_tet_mesh(target)
    assert "(scale 0.01)" in out and "pose: input y axis up" in out
    assert f"mass: {mesh.mass(500.0) * 1e3:.2f} g at 500 kg/m^3" in out
    np.testing.assert_allclose(mesh.center_of_mass(), 0.0, atol=1e-12)


def test_an_under_one_centimetre_object_asks_for_the_scale(tmp_path, sphere_surface, capsys):
    import trimesh

    source = tmp_path / "tiny.stl"
    trimesh.Trimesh(sphere_surface[0] * 0.1, sphere_surface[1]).export(source)   # 8 mm
    assert run_mesh(str(source), "-o", str(tmp_path / "tiny.msh")) == 2
    err = capsys.readouterr().err
    assert "under 10 mm" in err and "--scale" in err and "--assume-metres" in err


def test_meshing_twice_writes_the_same_file(tmp_path, sphere_surface):
    import trimesh

    source = tmp_path / "sphere.stl"
    trimesh.Trimesh(*sphere_surface).export(source)
    first, second = tmp_path / "a.msh", tmp_path / "b.msh"
    for target in (first, second):
        assert run_mesh(str(source), "-o", str(target), "--target-vertices", "300",
                        "--no-progress") == 0
    assert first.read_bytes() == second.read_bytes()


def test_warnings_are_log_lines(tmp_path, sphere_surface, capsys, caplog):
    import trimesh

    source = tmp_path / "sphere.stl"
    trimesh.Trimesh(*sphere_surface).export(source)
    with caplog.at_level("WARNING"):
        assert run_mesh(str(source), "-o", str(tmp_path / "s.msh"), "--target-vertices", "60",
                        "--max-surface-error", "0.01", "--no-progress") == 0
    records = [r for r in caplog.records if r.name == "softgrasp.mesh"]
    assert records and "asked for 60 vertices" in records[0].getMessage()


def test_metrics_force_is_the_squeeze_total_and_grip_is_per_finger(capsys):
    """`metrics --target-force` means the total of both fingers, like `squeeze --force`; the
    per-finger mean is --grip-force. The shipped example trajectory (an older file without the
    recorded squeeze force) has grip forces 0.5, 1.0, ... 10 N: its squeeze force is twice that."""
    import json

    from softgrasp.cli import main
    from softgrasp.cli._demo import example_trajectory_path

    path = example_trajectory_path()
    assert main(["metrics", path, "--target-force", "6", "--json"]) == 0
    by_total = json.loads(capsys.readouterr().out)["frames"]
    assert main(["metrics", path, "--grip-force", "3", "--json"]) == 0
    by_grip = json.loads(capsys.readouterr().out)["frames"]
    assert by_total == by_grip and len(by_total) == 1
    assert by_total[0]["grip_force_n"] == pytest.approx(3.0)
    assert by_total[0]["squeeze_force_n"] == pytest.approx(6.0)
    assert main(["metrics", path]) == 0
    header = capsys.readouterr().out.splitlines()[0].split()
    assert header[2:4] == ["F[N]", "grip[N]"]
    assert main(["metrics", path, "--target-force", "25"]) == 2     # 2 x 10 N is the most
    assert "squeeze force of 25" in capsys.readouterr().err

"""The optional implicit-Euler step and the ``softgrasp squeeze`` sub-command."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from softgrasp.cli import _squeeze, main
from softgrasp.contacts import Trajectory
from softgrasp.sim import DisplacementDrive, SolverSettings

from .conftest import make_sim

pytestmark = pytest.mark.sim


def test_implicit_euler_free_fall(small_box):
    h = 1e-3
    sim = make_sim(small_box, settings=SolverSettings(time_step=h), platform=False)
    sim.step(DisplacementDrive(0.0), time_increment=h)
    # Backward Euler from rest: v1 = h g, x1 = x0 + h v1 (a rigid translation, no stress).
    np.testing.assert_allclose(sim.state.positions - small_box.rest_positions,
                               np.tile(h * h * sim.scene.gravity, (small_box.vertex_count, 1)),
                               atol=1e-10)
    np.testing.assert_allclose(sim.state.velocities[0], h * sim.scene.gravity, atol=1e-7)
    assert sim.state.time == pytest.approx(h)


def _parse(argv):
    parser = argparse.ArgumentParser()
    _squeeze.add_args(parser)
    return parser.parse_args(argv)


def test_cli_squeeze_builtin_cylinder(tmp_path, capsys):
    out = tmp_path / "run.h5"
    side = ["0", "0.1", "0", "0.7071068", "0.7071068", "0", "0"]   # approach -y, close along x
    code = _squeeze.run(_parse(["builtin:cylinder", "--pose", *side, "--force", "4",
                                "--steps", "2", "--out", str(out), "--no-progress"]))
    assert code == 0
    lines = capsys.readouterr().out.splitlines()
    assert sum(line.startswith("step ") for line in lines) == 2
    assert lines[-1].startswith("at the target force: peak von Mises stress")
    trajectory = Trajectory.load(out)
    assert len(trajectory) == 2
    assert 2 * trajectory.grip_force[-1] == pytest.approx(4.0, rel=0.02)


@pytest.mark.parametrize("argv", [
    ["builtin:cylinder", "--pose", "nan", "0", "0.1", "0", "1", "0", "0"],
    ["builtin:cylinder", "--pose", "1", "0", "0.1", "0", "1", "0", "0"],
    ["/no/such/mesh.msh", "--pose", "0", "0", "0.1", "0", "1", "0", "0"],
    ["builtin:cylinder", "--pose", "0", "0", "0.1", "0", "1", "0", "0", "--steps", "0"],
])
def test_cli_squeeze_bad_input_exits_2(argv, capsys):
    # Through main, which turns softgrasp's own errors into one line and exit code 2.
    assert main(["squeeze", *argv, "--no-progress"]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and error[0].startswith("softgrasp squeeze: error:")

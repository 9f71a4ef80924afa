"""The shipped example trajectory is exactly what its generator script makes."""

import runpy
from pathlib import Path

import numpy as np

from softgrasp.cli._demo import example_trajectory_path
from softgrasp.contacts import Trajectory

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "make_example_trajectory.py"


def test_shipped_example_matches_its_generator(tmp_path):
    build = runpy.run_path(str(SCRIPT))["build_example_trajectory"]
    fresh = build()
    shipped = Trajectory.load(example_trajectory_path())
    assert len(fresh) == len(shipped) == 20
    for a, b in zip(fresh.frames, shipped.frames, strict=True):
        np.testing.assert_array_equal(a.points, b.points)
        np.testing.assert_array_equal(a.normal_forces, b.normal_forces)
        np.testing.assert_array_equal(a.finger_ids, b.finger_ids)
    # the model's own invariants: each pad carries the grip force
    for frame in shipped.frames:
        assert np.isclose(frame.finger_force(0), frame.grip_force)
        assert np.isclose(frame.finger_force(1), frame.grip_force)

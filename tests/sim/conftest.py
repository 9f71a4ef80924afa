"""Small scenes for the simulator tests (built in code, seconds to run)."""

from __future__ import annotations

import numpy as np
import pytest

from softgrasp.fem.material import Material
from softgrasp.geometry.primitives import box_tet_mesh
from softgrasp.sim import (
    Grasp,
    Gripper,
    ProtocolSqueeze,
    Scene,
    Simulator,
    SolverSettings,
    configure_threads,
)

TOP_DOWN = (0.0, 0.0, 0.1, 0.0, 1.0, 0.0, 0.0)
"""Approach along -z onto a body centred at the origin; fingers close along x."""


@pytest.fixture(scope="session", autouse=True)
def cli_threads():
    """The thread counts the CLI uses (one ipctk and one MKL thread): reproducible numbers."""
    configure_threads()


@pytest.fixture(scope="session")
def small_box():
    """2 cm cube, 4 cells per side (125 vertices), centred at the origin."""
    return box_tet_mesh([0.02, 0.02, 0.02], [4, 4, 4])


def make_sim(mesh, *, settings=None, pose=TOP_DOWN, **scene_options) -> Simulator:
    scene = Scene(mesh, Material(), Grasp.from_pose(pose), Gripper(pad_edge_length=3e-3),
                  **scene_options)
    return Simulator(scene, settings or SolverSettings())


@pytest.fixture(scope="module")
def squeezed_box(small_box):
    """A friction + gravity squeeze of the small box to 4 N in 3 force steps."""
    sim = make_sim(small_box)
    trajectory = ProtocolSqueeze(target_force=4.0, steps=3).run(sim)
    return sim, trajectory


@pytest.fixture
def rng():
    return np.random.default_rng(7)

"""The quasi-static FEM + IPC grasp simulator (``solver-notes.md``).

Importing this package imports ipctk (through ``softgrasp.sim._ipc``, its only importer) and
checks the pinned version.

Typical use::

    from softgrasp.sim import Grasp, simulate_squeeze
    trajectory = simulate_squeeze(mesh, material, Grasp.from_pose(pose), target_force=20.0)

or, to continue from the squeezed state::

    sim = Simulator(Scene(mesh, material, grasp))
    trajectory = ProtocolSqueeze(target_force=20.0).run(sim)
    sim.anchor_friction(); sim.step(...)
"""

from softgrasp.sim.newton import NewtonReport
from softgrasp.sim.protocols import ProtocolSqueeze, defgraspsim_target_force, simulate_squeeze
from softgrasp.sim.scene import Grasp, Gripper, Scene
from softgrasp.sim.settings import SolverSettings
from softgrasp.sim.simulator import (
    DisplacementDrive,
    ForceDrive,
    SimState,
    Simulator,
    StepResult,
)

__all__ = [
    "DisplacementDrive",
    "ForceDrive",
    "Grasp",
    "Gripper",
    "NewtonReport",
    "ProtocolSqueeze",
    "Scene",
    "SimState",
    "Simulator",
    "SolverSettings",
    "StepResult",
    "defgraspsim_target_force",
    "simulate_squeeze",
]

"""The quasi-static FEM + IPC grasp simulator (design: ``docs/engine.md``).

Importing this package imports ipctk (through ``softgrasp.sim._ipc``, its only importer) and
checks the pinned version; it changes no process-wide setting (thread counts are set by
:func:`configure_threads`).

The engine works on values: a :class:`SimModel` built once from a :class:`Scene` and
:class:`ModelSettings`, a :class:`SimState` that evolves, a :class:`Control` that drives a step,
and :class:`SolveOptions` per solve::

    from softgrasp.sim import Grasp, ProtocolSqueeze, Scene, SimModel, configure_threads
    configure_threads()                                   # one ipctk and one MKL thread
    model = SimModel(Scene(mesh, material, Grasp.from_pose(pose)))
    squeezed = ProtocolSqueeze(target_force=20.0).squeeze(model)
    # squeezed.trajectory: one ContactFrame per load step; squeezed.state: the squeezed state
    result = step(model, squeezed.state, squeezed.control, SolveOptions())

or, in one call, ``simulate_squeeze(mesh, material, Grasp.from_pose(pose), target_force=20.0)``.
:class:`Simulator` is a stateful wrapper over the same values (``sim.step(drive)``,
``ProtocolSqueeze().run(sim)``).
"""

from softgrasp.sim.model import (
    Control,
    DisplacementDrive,
    ForceDrive,
    ForceHistory,
    FrictionLag,
    SimModel,
    SimState,
)
from softgrasp.sim.newton import NewtonReport
from softgrasp.sim.protocols import (
    ProtocolSqueeze,
    Settled,
    Squeezed,
    defgraspsim_target_force,
    settle,
    simulate_squeeze,
)
from softgrasp.sim.scene import Grasp, Gripper, Scene
from softgrasp.sim.settings import ModelSettings, SolveOptions, SolverSettings
from softgrasp.sim.simulator import Simulator
from softgrasp.sim.step import StepResult, step
from softgrasp.sim.threads import configure_threads

__all__ = [
    "Control",
    "DisplacementDrive",
    "ForceDrive",
    "ForceHistory",
    "FrictionLag",
    "Grasp",
    "Gripper",
    "ModelSettings",
    "NewtonReport",
    "ProtocolSqueeze",
    "Scene",
    "Settled",
    "SimModel",
    "SimState",
    "Simulator",
    "SolveOptions",
    "SolverSettings",
    "Squeezed",
    "StepResult",
    "configure_threads",
    "defgraspsim_target_force",
    "settle",
    "simulate_squeeze",
    "step",
]

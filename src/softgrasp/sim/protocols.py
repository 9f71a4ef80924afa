"""Grasp protocols: what the gripper does and when a phase is done (the physics is in
:mod:`softgrasp.sim.step`). Protocols work on values (``docs/engine.md#protocols``): they take a
model, a state and options, call :func:`~softgrasp.sim.step.step` and return new values.

The squeeze follows DefGraspSim's ``open -> close -> squeeze`` states quasi-statically
(``docs/ground-truth.md#squeeze``):

1. *open*: the gripper at the grasp pose, fully open (``max_opening``, 80 mm); abort with
   :class:`~softgrasp.errors.InvalidGraspError` if any hand box already overlaps the object;
   settle the object on the platform under gravity (one load step, fingers away; or start from
   a state settled once per object, :func:`settle`);
2. *close*: each finger jumps independently to first contact (distance queries along its
   closing motion, stopping where the barrier pressure is a tenth of the reference pressure;
   a finger that closes fully without touching raises InvalidGraspError), so finger
   displacements are reported from touching (the barrier's onset,
   ``docs/engine.md#barrier-rule``);
3. *squeeze*: force control, ramping the total squeeze force (both fingers together) to the target
   in ``steps`` load steps. The default target is DefGraspSim's F* = FOS m g / mu with
   FOS = 1 + log10(E) / 10.

One :class:`~softgrasp.contacts.ContactFrame` is recorded per load step.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from softgrasp.constants import GRAVITY
from softgrasp.contacts import Trajectory
from softgrasp.errors import InvalidConfigError
from softgrasp.fem.inertia import STANDARD_GRAVITY
from softgrasp.fem.material import Material
from softgrasp.geometry.mesh import TetMesh
from softgrasp.sim.model import (
    Control,
    DisplacementDrive,
    ForceDrive,
    FrictionLag,
    SimModel,
    SimState,
)
from softgrasp.sim.scene import Grasp, Gripper, Scene
from softgrasp.sim.settings import ModelSettings, SolveOptions, SolverSettings
from softgrasp.sim.simulator import Simulator
from softgrasp.sim.step import StepResult, step

__all__ = ["DEFGRASPSIM_GRAVITY", "SETTLE_STAGE", "ProtocolSqueeze", "Settled", "Squeezed",
           "defgraspsim_target_force", "settle", "settle_key", "settle_step", "simulate_squeeze"]

logger = logging.getLogger(__name__)

SETTLE_STAGE = "settle on the platform"
"""How errors name the settle (it used to be "step -1")."""

SETTLE_NEWTON_ITERATIONS = 400
"""Newton iterations the settle may take at least: an object that is not resting stably tips or
rolls to its rest pose, which converges only linearly (docs/engine.md#settle); it runs once per
object."""

DEFGRASPSIM_GRAVITY = GRAVITY
"""|g| DefGraspSim uses for the target force [m/s^2]."""


def defgraspsim_target_force(mesh: TetMesh, material: Material, friction: float) -> float:
    """DefGraspSim's total squeeze force F* = (1 + log10(E) / 10) m g / mu [N].

    m = density * volume, g = 9.81 m/s^2; F* is the sum over both fingers.
    """
    if not friction > 0:
        raise InvalidConfigError(
            f"the default target force F* = FOS m g / mu needs friction > 0, got {friction}; "
            f"pass target_force explicitly for frictionless runs")
    weight = DEFGRASPSIM_GRAVITY * material.density * mesh.volume
    factor = 1.0 + math.log10(material.youngs_modulus) / 10.0
    return factor * weight / friction


@dataclass(frozen=True)
class ProtocolSqueeze:
    """Close the gripper onto the object, then ramp the squeeze force under force control.

    Attributes:
        target_force: Total squeeze force to reach [N] (both fingers together); None uses
            :func:`defgraspsim_target_force`.
        steps: Load steps of the linear ramp 0 -> target (one frame each), >= 1.
        levels: Explicit total-force levels [N] (one load step and frame each), overriding
            ``target_force`` and ``steps``, e.g. ``range(1, 21)``.
        settle: Settle the object on the platform under gravity before closing.
        name: Protocol name recorded in the metadata.

    Raises:
        InvalidConfigError: on non-finite or non-positive forces, or steps < 1.
    """

    target_force: float | None = None
    steps: int = 20
    levels: Sequence[float] | None = None
    settle: bool = True
    name: str = "squeeze"

    def __post_init__(self) -> None:
        if not (isinstance(self.steps, int | np.integer) and self.steps >= 1):
            raise InvalidConfigError(f"ProtocolSqueeze.steps must be an int >= 1, got "
                                     f"{self.steps!r}")
        if self.target_force is not None and not (math.isfinite(self.target_force)
                                                  and self.target_force > 0):
            raise InvalidConfigError(
                f"ProtocolSqueeze.target_force must be finite and > 0 N, got {self.target_force}")
        if self.levels is not None:
            levels = tuple(float(v) for v in self.levels)
            if not levels or not all(math.isfinite(v) and v > 0 for v in levels):
                raise InvalidConfigError(
                    f"ProtocolSqueeze.levels must be finite forces > 0 N, got {list(levels)}")
            object.__setattr__(self, "levels", levels)

    def force_levels(self, model: SimModel | Simulator) -> list[float]:
        """Total squeeze force of each load step [N] (for a model or a simulator)."""
        if self.levels is not None:
            return list(self.levels)
        target = self.target_force
        if target is None:
            target = defgraspsim_target_force(model.scene.mesh, model.scene.material,
                                              model.settings.friction)
        return [target * (i + 1) / self.steps for i in range(self.steps)]

    def squeeze(self, model: SimModel, state: SimState | None = None, *,
                control: Control | None = None, options: SolveOptions | None = None,
                callback: Callable[[int, StepResult, dict], None] | None = None) -> Squeezed:
        """Run the squeeze on values and return its trajectory and the squeezed state.

        Args:
            model: The model.
            state: Start state, gripper open (default: the object at rest). A state that was
                settled already can be passed with ``settle=False``.
            control: Body load, platform and friction anchor of every step (default:
                gravity, the scene's platform, no anchor); the protocol sets the drive.
            options: Per-solve options (quasi-static); the protocol sets each step's time
                increment and the force predictor.
            callback: Called after each load step with (index, step result, frame summary);
                the CLI uses it for progress output.

        Raises:
            InvalidGraspError: the gripper starts inside the object, or a finger never touches.
            SolverDivergedError: a load step did not converge.
            InvalidConfigError: dynamic options (``time_step`` set).
        """
        options = SolveOptions() if options is None else options
        if options.time_step is not None:
            raise InvalidConfigError(f"the squeeze is quasi-static: SolveOptions.time_step must "
                                     f"be None, got {options.time_step}")
        state = model.initial_state() if state is None else state
        control = model.control() if control is None else control
        levels = self.force_levels(model)
        model.check_initial_configuration(state)
        timings = {"elastic": 0.0, "contact": 0.0, "solve": 0.0, "other": 0.0}

        def add(result: StepResult) -> None:
            for name, value in result.timings.items():
                timings[name] += value

        if self.settle and (control.platform or np.any(control.body_acceleration)):
            result = settle_step(model, state, control=control, options=options)
            add(result)
            state = result.state
        state = model.approach(state)
        frames = []
        scalars: dict[str, list[float]] = {name: [] for name in (
            "applied_force_n", "grip_force_n", "closing_force_n", "finger_force_left_n",
            "finger_force_right_n", "closing_displacement_m", "ground_force_n",
            "newton_iterations", "residual_n", "step_norm_m", "rigid_reaction_n",
            "wall_time_s")}
        positions, von_mises, energies = [], [], []
        friction = None
        for index, force in enumerate(levels):
            control = dataclasses.replace(control, drive=ForceDrive(force))
            result = step(model, state, control,
                          dataclasses.replace(options, time_increment=1.0,
                                              extrapolate=index > 0), index=index,
                          stage=f"squeeze step {index + 1} of {len(levels)} ({force:.4g} N)")
            add(result)
            state, friction = result.state, result.friction
            report = model.contact_report(state, friction=friction, platform=control.platform)
            frame = model.contact_frame(state, report)
            frames.append(frame)
            summary: dict[str, Any] = {
                "applied_force_n": force,
                "grip_force_n": frame.grip_force,
                "closing_force_n": model.closing_force(report),
                "finger_force_left_n": frame.finger_force(0),
                "finger_force_right_n": frame.finger_force(1),
                "closing_displacement_m": state.closing,
                "ground_force_n": float(report.ground_normal.sum(axis=0)[2]),
                "newton_iterations": result.iterations,
                "residual_n": result.newton.residual,
                "step_norm_m": result.newton.step_norm,
                "rigid_reaction_n": result.newton.rigid_reaction,
                "wall_time_s": result.wall_time,
            }
            for name, value in summary.items():
                scalars[name].append(value)
            positions.append(state.positions)
            von_mises.append(model.elastic.von_mises(state.positions))
            energies.append(model.elastic.tet_energies(state.positions))
            summary["contact_counts"] = frame.contact_counts()
            logger.info("step %d: F = %.3f N, contacts %s, %d Newton iterations", index, force,
                        frame.contact_counts(), result.iterations)
            if callback is not None:
                callback(index, result, summary)
        fields = {"positions": np.array(positions), "von_mises": np.array(von_mises),
                  "strain_energy": np.array(energies)}
        trajectory = Trajectory(frames=tuple(frames), torque_scale=model.mesh.max_radius,
                                scalars={k: np.asarray(v) for k, v in scalars.items()},
                                fields=fields,
                                metadata=_metadata(model, self, levels, options, state))
        return Squeezed(trajectory, state, control, friction, levels[-1], timings)

    def run(self, sim: Simulator, *,
            callback: Callable[[int, StepResult, dict], None] | None = None) -> Trajectory:
        """:meth:`squeeze` on a :class:`~softgrasp.sim.simulator.Simulator`: returns the
        trajectory and leaves ``sim.state`` squeezed (its control is kept; its timings grow).

        Args:
            sim: A fresh simulator (gripper open, object at rest).
            callback: As in :meth:`squeeze`.
        """
        squeezed = self.squeeze(sim.model, sim.state, control=sim.control, options=sim.options,
                                callback=callback)
        sim.set_state(squeezed.state, sim.control, friction=squeezed.friction)
        for name, value in squeezed.timings.items():
            sim.timings[name] += value
        return squeezed.trajectory


@dataclass(frozen=True, eq=False)
class Squeezed:
    """What :meth:`ProtocolSqueeze.squeeze` returns.

    Attributes:
        trajectory: One frame per load step.
        state: The squeezed state (a hold or shake continues from it).
        control: The last step's control (force drive at ``force``).
        friction: The last step's friction linearisation (for its contact report).
        force: The last (target) total squeeze force [N].
        timings: Wall-clock seconds per phase over every step ("elastic", "contact", "solve",
            "other").
    """

    trajectory: Trajectory
    state: SimState
    control: Control
    friction: FrictionLag | None
    force: float
    timings: dict[str, float]


def _metadata(model: SimModel, protocol: ProtocolSqueeze, levels: list[float],
              options: SolveOptions, state: SimState) -> dict[str, Any]:
    import scipy

    from softgrasp._version import __version__
    from softgrasp.sim import _ipc

    scene = model.scene
    material = scene.material
    return {
        "protocol": protocol.name,
        "force_levels_n": [float(v) for v in levels],
        "material": {"youngs_modulus_pa": material.youngs_modulus,
                     "poisson_ratio": material.poisson_ratio,
                     "density_kg_m3": material.density},
        "settings": SolverSettings.combine(model.settings, options).to_dict(),
        "ipc_threads": _ipc.get_threads(),
        "barrier_stiffness_pa": model.barrier_stiffness,
        "grasp_pose": [float(v) for v in scene.grasp.pose],
        "grasp_id": scene.grasp.grasp_id,
        "finger_offsets_m": [float(v) for v in state.finger_offsets],
        "platform_height_m": model.platform_height if scene.platform else None,
        "dhat_m": model.dhat,
        "reference_pressure_pa": model.contact_parameters.reference_pressure,
        "approach_gap_m": model.contact_parameters.approach_gap,
        "pad_edge_length_m": scene.pad_edge_length,
        "vertex_count": model.mesh.vertex_count,
        "tet_count": model.mesh.tet_count,
        "object_mass_kg": model.object_mass,
        "versions": {"softgrasp": __version__, "numpy": np.__version__,
                     "scipy": scipy.__version__, "ipctk": _ipc.ipctk_version()},
    }


def settle_step(model: SimModel, state: SimState | None = None, *,
                control: Control | None = None, options: SolveOptions | None = None
                ) -> StepResult:
    """Settle the object under its body load on the platform, fingers held open
    (``docs/engine.md#settle``): one displacement step at s = 0 without a time increment, with
    at least :data:`SETTLE_NEWTON_ITERATIONS` iterations; errors name the stage "settle on the
    platform".

    Args:
        model: The model (its fingers should not touch the object, as in the open gripper).
        state: The start (default: the object at rest).
        control: Body load and platform (default: gravity and the scene's platform).
        options: Per-solve options (quasi-static).
    """
    state = model.initial_state() if state is None else state
    control = model.control() if control is None else control
    options = SolveOptions() if options is None else options
    options = dataclasses.replace(
        options, time_increment=0.0, extrapolate=False,
        max_newton_iterations=max(options.max_newton_iterations, SETTLE_NEWTON_ITERATIONS))
    result = step(model, state, dataclasses.replace(control, drive=DisplacementDrive(0.0)),
                  options, index=-1, stage=SETTLE_STAGE)
    logger.info("settled in %d Newton iterations (unbalanced force %.2e N)", result.iterations,
                result.newton.residual)
    return result


def settle_key(mesh: TetMesh, material: Material, settings: ModelSettings, *,
               gravity: ArrayLike = STANDARD_GRAVITY, platform_gap: float | None = None) -> str:
    """Fingerprint of everything a settled state depends on (SHA-256 hex): the mesh, the
    material, the build-time settings, gravity and the platform gap; not the grasp."""
    digest = hashlib.sha256()
    for array in (mesh.rest_positions, mesh.tets, np.asarray(gravity, dtype=float)):
        values = np.ascontiguousarray(array)
        digest.update(str((values.dtype.str, values.shape)).encode())
        digest.update(values.tobytes())
    digest.update(json.dumps([dataclasses.asdict(material), settings.to_dict(),
                              None if platform_gap is None else float(platform_gap)],
                             sort_keys=True).encode())
    return digest.hexdigest()


@dataclass(frozen=True, eq=False)
class Settled:
    """An object at rest on the platform, computed once and shared by every grasp on it.

    Attributes:
        positions: Vertex positions at rest on the platform [m], (vertex_count, 3).
        key: :func:`settle_key` of what it was computed for.
        iterations: Newton iterations the settle took.
        residual: Unbalanced force at the rest state [N].
        wall_time: Wall-clock seconds of the settle.
    """

    positions: NDArray[np.float64]
    key: str
    iterations: int
    residual: float
    wall_time: float

    def __post_init__(self) -> None:
        values = np.array(self.positions, dtype=float)
        values.flags.writeable = False
        object.__setattr__(self, "positions", values)

    def state(self, model: SimModel) -> SimState:
        """The start state of a squeeze on ``model`` (gripper open, the object settled).

        Raises:
            InvalidConfigError: the model is of another object, material, settings, gravity or
                platform than the settle.
        """
        scene = model.scene
        key = settle_key(model.mesh, scene.material, model.settings, gravity=scene.gravity,
                         platform_gap=scene.platform_gap)
        if key != self.key or not scene.platform:
            raise InvalidConfigError(
                "this settled state belongs to another object, material, settings, gravity or "
                "platform than the model; settle(mesh, material, ...) with the model's values")
        n = model.mesh.vertex_count
        return SimState(0.0, self.positions, np.zeros((n, 3)), 0.0, np.zeros(2))


def settle(mesh: TetMesh, material: Material, *, settings: ModelSettings | None = None,
           options: SolveOptions | None = None, gravity: ArrayLike = STANDARD_GRAVITY,
           platform_gap: float | None = None) -> Settled:
    """The object's rest state on the platform, for every grasp on it (``docs/engine.md#settle``).

    The gripper plays no part: the model is built with the fingers a metre above the object.
    Pass the result to a squeeze with ``ProtocolSqueeze(settle=False).squeeze(model,
    settled.state(model))``, or to :func:`simulate_squeeze` (``settled=``).

    Args:
        mesh: The object at rest, object frame, z up [m].
        material: Its material.
        settings: Build-time settings (the contact layer and friction); default ModelSettings().
        options: Per-solve options (the settle takes at least
            :data:`SETTLE_NEWTON_ITERATIONS` iterations).
        gravity: Gravity in the object frame [m/s^2], (3,).
        platform_gap: The scene's platform gap [m] (None: the model's approach gap).

    Raises:
        SolverDivergedError: the settle did not converge (the message says "settle on the
            platform").
    """
    settings = ModelSettings() if settings is None else settings
    start = time.perf_counter()
    far = np.eye(4)
    far[2, 3] = float(mesh.rest_positions[:, 2].max()) + 1.0   # fingers far above the object
    scene = Scene(mesh, material, Grasp(far), Gripper(), gravity=np.asarray(gravity, float),
                  platform=True, platform_gap=platform_gap)
    model = SimModel(scene, settings)
    result = settle_step(model, options=options)
    return Settled(result.state.positions, settle_key(mesh, material, settings,
                                                       gravity=scene.gravity,
                                                       platform_gap=platform_gap),
                   result.iterations, result.newton.residual, time.perf_counter() - start)


def simulate_squeeze(mesh: TetMesh, material: Material, grasp: Grasp, *,
                     target_force: float | None = None, steps: int = 20,
                     levels: Sequence[float] | None = None,
                     settings: SolverSettings | None = None, gripper: Gripper | None = None,
                     callback: Callable[[int, StepResult, dict], None] | None = None,
                     settled: Settled | None = None) -> Trajectory:
    """Squeeze ``mesh`` at ``grasp`` and return the per-load-step contact trajectory.

    For a later hold or shake phase keep the values:
    ``model = SimModel(Scene(mesh, material, grasp)); squeezed = ProtocolSqueeze().squeeze(model)``;
    ``squeezed.state`` is then the squeezed state (see :func:`softgrasp.sim.shake.shake_test`).

    Args:
        mesh: Object at rest, object frame (z up, origin at the COM by DefGraspSim convention).
        material: Object material.
        grasp: Grasp pose on the object.
        target_force: Total squeeze force [N] (both fingers); None: DefGraspSim's F*.
        steps: Load steps of the ramp.
        levels: Explicit force levels [N], overriding target_force/steps.
        settings: Solver settings (build-time and per-solve parts).
        gripper: Gripper (default: DefGraspSim-like fingers).
        callback: Per-step callback, see :meth:`ProtocolSqueeze.squeeze`.
        settled: The object's rest state from :func:`settle` (computed once per object); None
            settles it here.
    """
    settings = SolverSettings() if settings is None else settings
    scene = Scene(mesh, material, grasp, Gripper() if gripper is None else gripper)
    model = SimModel(scene, settings.model_settings)
    protocol = ProtocolSqueeze(target_force=target_force, steps=steps, levels=levels,
                               settle=settled is None)
    start = time.perf_counter()
    squeezed = protocol.squeeze(model, None if settled is None else settled.state(model),
                                options=settings.solve_options, callback=callback)
    logger.info("squeeze: %d steps in %.2f s", len(squeezed.trajectory),
                time.perf_counter() - start)
    return squeezed.trajectory

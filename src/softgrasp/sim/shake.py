"""Ground truth: pickup and DefGraspSim's shake test ("linear instability"), quasi-statically.

Protocol (``docs/ground-truth.md#pickup``, ``docs/ground-truth.md#shake-levels``; how it runs on
the engine's values: ``docs/engine.md#protocols``):

1. **Pickup.** After the squeeze reaches its target force the platform is switched off and the
   object is held against gravity by the same squeeze force (force control), friction anchored
   at the post-squeeze state. Success: an equilibrium exists with both fingers in contact. Then
   the fingers are locked where they are (displacement control), as DefGraspSim does.
2. **Shake.** Back to the post-squeeze state (the pickup only decides whether there is a grasp,
   its sag is not carried over, as in DefGraspSim's gravity-free shake mode), gravity off,
   fingers locked. For each of the 16 Deserno directions d (fixed in the
   object frame, the same table as the gravity metric) the gripper's acceleration a along d is
   raised; in the gripper frame that is the body load -rho a d on the object. A level *holds*
   when an equilibrium exists with both fingers touching the object. The failure acceleration is
   found by bracketing and bisection (:func:`softgrasp.sim.search.failure_level`) to
   ``resolution`` (0.5 m/s^2), capped at ``max_acceleration`` (50 m/s^2): a direction that holds
   at the cap records the cap, one that fails at once records 0. Every level starts from the
   converged state of the last level that held, with friction anchored at the post-squeeze
   state. The directions are searched in :data:`CHAINS` fixed chains (each search starts from
   the previous direction's answer); the chains are independent, so they can run in forked
   processes (:mod:`softgrasp.sim._fork`) with the same answers.
3. **Linear instability** = the mean failure acceleration over the 16 directions (higher is
   better, as in the paper); the 16 values and the minimum are kept.

Failure means no equilibrium (Newton does not converge: the object accelerates away, which the
step clamp turns into a stalled solve) or a finger with no contact left. A centre-of-mass
displacement threshold is deliberately not used: a soft object deforms by millimetres under the
load long before it slips.

The dynamic variant (:func:`dynamic_shake`) integrates the same loads with implicit Euler
and inertia along DefGraspSim's ramp (jerk 100 m/s^3 up to 50 m/s^2), failing when a finger loses
all contacts; it exists to measure how far the quasi-static answer is from the dynamic one.

Every test here works on values: :func:`pickup`, :func:`shake_test`, :func:`twist_test` and
:func:`dynamic_shake` take a model, the squeezed state and options and return new values. The
``run_*`` functions are thin wrappers for a :class:`~softgrasp.sim.simulator.Simulator`.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from softgrasp.constants import SHAKE_MAX_ACCELERATION, SHAKE_RESOLUTION
from softgrasp.contacts import Trajectory
from softgrasp.errors import InvalidConfigError, SolverDivergedError
from softgrasp.fem.material import Material
from softgrasp.geometry.directions import gravity_directions
from softgrasp.geometry.mesh import TetMesh
from softgrasp.ground_truth import (
    PickupReason,
    PickupResult,
    ShakeKind,
    ShakeResult,
    ShakeStatus,
)
from softgrasp.sim._fork import ForkedCalls, can_fork
from softgrasp.sim.model import (
    Control,
    DisplacementDrive,
    ForceDrive,
    FrictionLag,
    SimModel,
    SimState,
)
from softgrasp.sim.protocols import ProtocolSqueeze, Settled
from softgrasp.sim.scene import Grasp, Gripper, Scene
from softgrasp.sim.search import failure_level
from softgrasp.sim.settings import SolveOptions, SolverSettings
from softgrasp.sim.simulator import Simulator
from softgrasp.sim.step import StepResult, step

__all__ = ["PickupOutcome", "PickupResult", "ShakeOutcome", "ShakeResult", "dynamic_shake",
           "pickup", "run_dynamic_shake", "run_pickup", "run_shake", "run_twist",
           "shake_options", "shake_test", "simulate_grasp_test", "twist_test"]

logger = logging.getLogger(__name__)

DEFAULT_MAX_ACCELERATION = SHAKE_MAX_ACCELERATION
"""DefGraspSim's acceleration cap [m/s^2]."""
DEFAULT_RESOLUTION = SHAKE_RESOLUTION
"""Bisection resolution of the failure acceleration [m/s^2]."""
DEFAULT_MAX_ANGULAR_ACCELERATION = 1250.0
"""DefGraspSim's twist cap [rad/s^2]."""
DEFAULT_ANGULAR_RESOLUTION = 10.0
"""Bisection resolution of the twist failure level [rad/s^2]."""
SHAKE_NEWTON_ITERATIONS = 40
"""Newton iterations allowed per shake level: near capacity a level needs 5-35
(``docs/ground-truth.md#shake-levels``); a level that needs more is treated as having no
equilibrium."""
SHAKE_MAX_MOTION = 2e-2
"""A shake level whose solve moves a vertex by more than this [m] along any axis has no nearby
equilibrium: the object is sliding out ("motion grows without bound"). Each level starts from
the last level that held, and a holding level moves vertices by elastic deformation, micro-slip
(a fraction of a millimetre, ``docs/engine.md#friction``) and pivoting. Pivoting can come close
to the cut-off on tall objects: on two tall-cylinder grasps, levels that held moved by up to
19.4 and 18.7 mm (4.1 and 6.4 mm on the short cylinder), so there a hold that needs more than
20 mm counts as a failure (``docs/ground-truth.md#limitations``). The Coulomb tests check that
the cut-off moves no answer in the pad plane."""
SHAKE_LAG_PASSES = 2
"""Friction lag passes per pickup and shake level (holding needs more than the squeeze's one:
``docs/engine.md#friction``)."""
CHAINS = 2
"""The directions are searched in this many independent chains (consecutive blocks of the
direction table). Within a chain each search starts from the previous direction's answer; the
first direction of a chain starts cold. Fixed, so that the answers do not depend on how many
processes run the chains."""

BodyLoad = Callable[[float, SimState], NDArray[np.float64]]
"""Body acceleration (3,) or (vertex_count, 3) [m/s^2] at a load level, from the state the
level starts from (a lagged load)."""


@dataclass(frozen=True, eq=False)
class PickupOutcome:
    """What :func:`pickup` returns.

    Attributes:
        result: The pickup's result.
        state: The held state (the squeezed state when the solve diverged).
        control: The control that holds it (squeeze force, platform off, friction anchored at
            the squeezed state).
        friction: The solve's friction linearisation (None when it diverged).
    """

    result: PickupResult
    state: SimState
    control: Control
    friction: FrictionLag | None


@dataclass(frozen=True, eq=False)
class ShakeOutcome:
    """What :func:`shake_test` and :func:`twist_test` return.

    Attributes:
        result: The test's result.
        state: The held base state (fingers locked, gravity off), or the squeezed state when
            there was no grasp to test.
        control: The control of ``state`` (platform off, friction anchored at the squeezed
            state; gravity off and the fingers locked at the base state).
        friction: The base solve's friction linearisation (None without a grasp).
    """

    result: ShakeResult
    state: SimState
    control: Control
    friction: FrictionLag | None


def _check_squeeze_force(squeeze_force: float) -> None:
    if not (math.isfinite(squeeze_force) and squeeze_force > 0):
        raise InvalidConfigError(f"squeeze_force must be > 0 N, got {squeeze_force}")


def _quasi_static(options: SolveOptions | None, test: str) -> SolveOptions:
    options = SolveOptions() if options is None else options
    if options.time_step is not None:
        raise InvalidConfigError(f"the {test} is quasi-static: SolveOptions.time_step must be "
                                 f"None, got {options.time_step}")
    return options


def shake_options(options: SolveOptions) -> SolveOptions:
    """The per-level options of the shake and twist tests, from the caller's options.

    At most :data:`SHAKE_NEWTON_ITERATIONS` Newton iterations, at least
    :data:`SHAKE_LAG_PASSES` lag passes, a :data:`SHAKE_MAX_MOTION` cut-off unless the caller
    set one, and no time increment (the levels are not a time sequence).
    """
    return dataclasses.replace(
        options, max_newton_iterations=min(options.max_newton_iterations,
                                           SHAKE_NEWTON_ITERATIONS),
        friction_lag_passes=max(SHAKE_LAG_PASSES, options.friction_lag_passes),
        max_motion=SHAKE_MAX_MOTION if options.max_motion is None else options.max_motion,
        time_increment=0.0, extrapolate=False)


def _both_touch(model: SimModel, state: SimState) -> tuple[bool, tuple[int, int]]:
    counts = model.finger_contact_counts(state)
    return counts[0] > 0 and counts[1] > 0, counts


def _solve_level(model: SimModel, state: SimState, control: Control, options: SolveOptions, *,
                 index: int) -> tuple[StepResult | None, int]:
    """One quasi-static solve; the step result if it holds (both fingers touching), else None,
    and the Newton iterations spent."""
    try:
        result = step(model, state, control, options, index=index)
    except SolverDivergedError as error:
        return None, error.iterations
    if not _both_touch(model, result.state)[0]:
        return None, result.iterations
    return result, result.iterations


def pickup(model: SimModel, squeezed: SimState, *, squeeze_force: float,
           control: Control | None = None, options: SolveOptions | None = None
           ) -> PickupOutcome:
    """Switch the platform off and hold the object with ``squeeze_force`` [N] (force control).

    Args:
        model: The model.
        squeezed: The squeezed state (after :meth:`ProtocolSqueeze.squeeze`).
        squeeze_force: Total squeeze force [N] held during the pickup.
        control: The squeeze's control (its body load is kept; default gravity).
        options: Per-solve options (quasi-static); the pickup uses at least
            :data:`SHAKE_LAG_PASSES` lag passes and no motion cut-off beyond the caller's: an
            off-centre grasp may pivot by centimetres at its far end before friction balances
            the gravity torque, and that is still a hold.
    """
    _check_squeeze_force(squeeze_force)
    options = _quasi_static(options, "pickup")
    control = model.control() if control is None else control
    held = dataclasses.replace(control, drive=ForceDrive(squeeze_force), platform=False,
                               friction_anchor=squeezed)
    options = dataclasses.replace(
        options, friction_lag_passes=max(SHAKE_LAG_PASSES, options.friction_lag_passes),
        time_increment=0.0, extrapolate=False)
    com_before = model.mesh.center_of_mass(squeezed.positions)
    try:
        result = step(model, squeezed, held, options, index=0)
    except SolverDivergedError as error:
        return PickupOutcome(PickupResult(False, PickupReason.DIVERGED, math.nan, (0, 0),
                                          error.iterations, str(error)), squeezed, held, None)
    touching, counts = _both_touch(model, result.state)
    sag = float(np.linalg.norm(model.mesh.center_of_mass(result.state.positions) - com_before))
    reason = PickupReason.OK if touching else PickupReason.LOST_CONTACT
    return PickupOutcome(PickupResult(touching, reason, sag, counts, result.iterations),
                         result.state, held, result.friction)


def _direction_search(model: SimModel, base: SimState, base_control: Control, load: BodyLoad,
                      options: SolveOptions, *, cap: float, resolution: float,
                      guess: float | None) -> tuple[float, ShakeStatus, int]:
    """The largest load level that holds along one direction, fingers locked at ``base``.

    Each level starts from the state of the last level that held (``base`` at first).
    """
    locked = dataclasses.replace(base_control, drive=DisplacementDrive(base.closing))
    current = base
    spent = 0

    def holds(level: float) -> bool:
        nonlocal current, spent
        control = dataclasses.replace(locked, body_acceleration=load(level, current))
        result, iterations = _solve_level(model, current, control, options,
                                          index=int(round(level / resolution)))
        spent += iterations
        if result is not None:
            current = result.state
        return result is not None

    search = failure_level(holds, cap=cap, resolution=resolution, guess=guess)
    status = ShakeStatus.HELD if search.reached_cap else ShakeStatus.FAILED
    return search.level, status, spent


def _unit_directions(directions: ArrayLike | None) -> NDArray[np.float64]:
    dirs = gravity_directions(16) if directions is None else np.asarray(directions, float)
    if dirs.ndim != 2 or dirs.shape[1] != 3 or not np.allclose(np.linalg.norm(dirs, axis=1), 1):
        raise InvalidConfigError(f"directions must be unit vectors (k, 3), got {dirs.shape}")
    return dirs


def _directional_test(model: SimModel, squeezed: SimState, dirs: NDArray[np.float64],
                      load_along: Callable[[NDArray[np.float64]], BodyLoad], *,
                      control: Control | None, options: SolveOptions | None,
                      squeeze_force: float, pickup_first: bool, cap: float, resolution: float,
                      kind: ShakeKind, start: float,
                      progress: Callable[[int, float], None] | None, workers: int
                      ) -> ShakeOutcome:
    """Pickup, then lock the fingers, switch gravity off and find the failure level along each
    direction.

    The directional tests start from the squeezed state with gravity off, as DefGraspSim's
    gravity-free ``lin_acc``/``ang_acc`` modes do: the pickup under gravity decides whether there
    is a grasp to test, but its sag (an off-centre grasp can pivot by centimetres) is not carried
    into the shake. Friction stays anchored at the post-squeeze state. Because the pickup and the
    directions are independent, the base state (fingers locked, gravity off) is solved first and
    the forked chains start before the pickup runs; a failed pickup cancels them.
    """
    if not (cap > 0 and 0 < resolution <= cap):
        raise InvalidConfigError(f"need 0 < resolution <= cap, got {resolution}, {cap}")
    if pickup_first:
        _check_squeeze_force(squeeze_force)  # before the base solve and the fork
    options = _quasi_static(options, f"{kind} test")
    control = model.control() if control is None else control
    count = len(dirs)
    failure = np.zeros(count)
    iterations = np.zeros(count, dtype=np.int64)
    statuses = [ShakeStatus.FAILED] * count
    child_cpu = 0.0

    def result(held: PickupResult, statuses: tuple[ShakeStatus, ...]) -> ShakeResult:
        return ShakeResult(dirs, failure, statuses, iterations, cap, resolution, held,
                           time.process_time() - start + child_cpu, kind)

    level_options = shake_options(options)
    # Lock the fingers, switch gravity and the platform off: the base state of every direction.
    base_control = dataclasses.replace(
        control, drive=DisplacementDrive(squeezed.closing), body_acceleration=np.zeros(3),
        platform=False, friction_anchor=squeezed)
    base_result, _ = _solve_level(model, squeezed, base_control, level_options, index=0)
    base_ok = base_result is not None
    base = squeezed if base_result is None else base_result.state

    def chain(indices: range, report: bool = True) -> list[tuple[int, float, ShakeStatus, int]]:
        found, guess = [], None
        for j in indices:
            value, status, spent = _direction_search(
                model, base, base_control, load_along(dirs[j]), level_options, cap=cap,
                resolution=resolution, guess=guess)
            guess = value if status == ShakeStatus.FAILED else None
            logger.info("%s direction %d: %.2f (%s, %d Newton iterations)", kind, j, value,
                        status, spent)
            if report and progress is not None:
                progress(j, value)
            found.append((j, value, status, spent))
        return found

    bounds = np.linspace(0, count, min(CHAINS, count) + 1).round().astype(int)
    chains = [range(a, b) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
    forked = None
    try:
        if base_ok and can_fork(workers, len(chains)):
            forked = ForkedCalls(lambda indices: chain(indices, False), chains[1:],
                                 name="softgrasp-shake-chain")
        # The pickup, with the caller's options and body load, from the squeezed state.
        if pickup_first:
            held = pickup(model, squeezed, squeeze_force=squeeze_force, control=control,
                          options=options).result
        else:
            held = PickupResult(True, PickupReason.SKIPPED, 0.0,
                                model.finger_contact_counts(squeezed), 0)
        if not held.success or not base_ok:
            # Without gravity and with locked fingers a held object has nothing pulling it
            # out; if the base state still has no equilibrium, there is no grasp to test.
            logger.info("no grasp to test (pickup %s, base state %s): every direction "
                        "records 0", held.reason, "ok" if base_ok else "diverged")
            after = dataclasses.replace(control, platform=False, friction_anchor=squeezed)
            return ShakeOutcome(result(held, (ShakeStatus.NO_GRASP,) * count), squeezed,
                                after, None)
        if forked is None:
            found = [item for indices in chains for item in chain(indices)]
        else:
            found = chain(chains[0])
            late, child_cpu = forked.collect()
            forked = None
            for item in (item for part in late for item in part):
                if progress is not None:
                    progress(item[0], item[1])  # the children's directions, once they are back
                found.append(item)
        for j, value, status, spent in found:
            failure[j], iterations[j], statuses[j] = value, spent, status
    finally:
        if forked is not None:
            forked.cancel()
    friction = None if base_result is None else base_result.friction
    return ShakeOutcome(result(held, tuple(statuses)), base, base_control, friction)


def shake_test(model: SimModel, squeezed: SimState, *, squeeze_force: float,
               control: Control | None = None, options: SolveOptions | None = None,
               max_acceleration: float = DEFAULT_MAX_ACCELERATION,
               resolution: float = DEFAULT_RESOLUTION, directions: ArrayLike | None = None,
               pickup: bool = True, progress: Callable[[int, float], None] | None = None,
               workers: int = 1) -> ShakeOutcome:
    """Pickup, then the quasi-static shake along every direction, on values.

    Args:
        model: The model.
        squeezed: The squeezed state (after :meth:`ProtocolSqueeze.squeeze`).
        squeeze_force: Total squeeze force of the squeeze [N], held during pickup.
        control: The squeeze's control (default gravity and the scene's platform).
        options: The caller's per-solve options (quasi-static); the levels use
            :func:`shake_options` of them.
        max_acceleration: Cap [m/s^2].
        resolution: Bisection resolution [m/s^2].
        directions: Unit directions (k, 3) in the object frame; default the 16 Deserno ones.
        pickup: Run the pickup (platform off under gravity) first; False shakes straight
            from the squeezed state, as DefGraspSim's gravity-free ``lin_acc`` mode.
        progress: Called with (direction index, failure acceleration) after each direction.
        workers: Processes for the direction chains (:data:`CHAINS` of them; forked, Linux
            only). The answers are the same for any number of workers.

    Returns:
        The result (a failed pickup records 0 for every direction, not an exception) and the
        base state it ends in.
    """
    start = time.process_time()
    dirs = _unit_directions(directions)
    return _directional_test(model, squeezed, dirs, lambda d: (lambda a, state: -a * d),
                             control=control, options=options, squeeze_force=squeeze_force,
                             pickup_first=pickup, cap=max_acceleration, resolution=resolution,
                             kind=ShakeKind.LINEAR, start=start, progress=progress,
                             workers=workers)


def twist_test(model: SimModel, squeezed: SimState, *, squeeze_force: float,
               control: Control | None = None, options: SolveOptions | None = None,
               max_angular_acceleration: float = DEFAULT_MAX_ANGULAR_ACCELERATION,
               resolution: float = DEFAULT_ANGULAR_RESOLUTION,
               directions: ArrayLike | None = None, pickup: bool = True,
               progress: Callable[[int, float], None] | None = None,
               workers: int = 1) -> ShakeOutcome:
    """Pickup, then the quasi-static twist test ("angular instability") along every direction.

    The gripper's angular acceleration alpha about the axis along d through the grasp centre p
    (DefGraspSim re-centres the hand so that the point between the fingertips is on the twist
    axis) loads each vertex with the Euler force -m alpha d x (x - p), applied as a lagged load
    (fixed at the positions each level starts from; the Euler force is not conservative).

    Limitation: only the Euler term is modelled. DefGraspSim ramps alpha at 2500 rad/s^3, so at
    its 1250 rad/s^2 cap the angular velocity is 312 rad/s and the centrifugal load
    omega^2 r dominates; a quasi-static test has no angular velocity, so its failure levels
    measure the torque capacity of the grasp, not DefGraspSim's dynamic twist.

    The arguments are those of :func:`shake_test`, with the cap and resolution in rad/s^2.
    """
    start = time.process_time()
    dirs = _unit_directions(directions)
    centre = model.scene.grasp.X_object_grasp @ np.array(
        [0.0, 0.0, model.scene.gripper.geometry.standoff, 1.0])

    def load_along(d: NDArray[np.float64]) -> BodyLoad:
        return lambda alpha, state: -alpha * np.cross(d, state.positions - centre[:3])

    return _directional_test(model, squeezed, dirs, load_along, control=control,
                             options=options, squeeze_force=squeeze_force, pickup_first=pickup,
                             cap=max_angular_acceleration, resolution=resolution,
                             kind=ShakeKind.ANGULAR, start=start, progress=progress,
                             workers=workers)


def dynamic_shake(model: SimModel, base: SimState, control: Control, *, direction: ArrayLike,
                  options: SolveOptions | None = None, time_step: float = 2e-3,
                  jerk: float = 100.0, max_acceleration: float = DEFAULT_MAX_ACCELERATION
                  ) -> float:
    """DefGraspSim's ramp with inertia (implicit Euler) along one direction.

    The gripper acceleration ramps as a(t) = min(max_acceleration, jerk t); in the gripper frame
    the object feels -a(t) d. The fingers stay locked at ``base``; the run stops when a finger
    has no contact left (DefGraspSim's failure rule) and returns the commanded acceleration then,
    or ``max_acceleration`` if the ramp reaches the cap. Friction is referenced to the previous
    time step (it acts on velocities), so the control's friction anchor is not used.

    Args:
        model: The model.
        base: Start state (e.g. :func:`shake_test`'s base state); it starts at rest.
        control: Its control (the platform flag is kept; e.g. the shake's base control).
        direction: Unit direction (3,), object frame.
        options: Per-solve options (``time_step`` is set from the argument).
        time_step: Implicit-Euler step [s].
        jerk: Ramp rate [m/s^3].
        max_acceleration: Cap [m/s^2].
    """
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    options = dataclasses.replace(SolveOptions() if options is None else options,
                                  time_step=time_step, time_increment=None, extrapolate=False)
    state = SimState(base.time, base.positions, np.zeros_like(base.positions), base.closing,
                     base.finger_offsets)
    # The previous step is the friction reference: dynamic friction works on velocities.
    locked = dataclasses.replace(control, drive=DisplacementDrive(base.closing),
                                 friction_anchor=None)
    steps = int(math.ceil(max_acceleration / (jerk * time_step)))
    for k in range(1, steps + 1):
        a = min(max_acceleration, jerk * k * time_step)
        try:
            result = step(model, state,
                          dataclasses.replace(locked, body_acceleration=-a * d), options,
                          index=k)
        except SolverDivergedError:
            return a
        state = result.state
        if not _both_touch(model, state)[0]:
            return a
    return max_acceleration


# ---------------------------------------------------------------------- Simulator wrappers
def run_pickup(sim: Simulator, *, squeeze_force: float) -> PickupResult:
    """:func:`pickup` on a :class:`Simulator` holding the squeezed state.

    On success ``sim.state`` is the held one; the platform is off and friction stays anchored at
    the post-squeeze state.
    """
    outcome = pickup(sim.model, sim.state, squeeze_force=squeeze_force, control=sim.control,
                     options=sim.options)
    sim.set_state(outcome.state, dataclasses.replace(outcome.control, drive=None),
                  friction=outcome.friction)
    return outcome.result


def _run_directional(sim: Simulator, outcome: ShakeOutcome) -> ShakeResult:
    sim.set_state(outcome.state, dataclasses.replace(outcome.control, drive=None),
                  friction=outcome.friction)
    return outcome.result


def run_shake(sim: Simulator, *, squeeze_force: float,
              max_acceleration: float = DEFAULT_MAX_ACCELERATION,
              resolution: float = DEFAULT_RESOLUTION, directions: ArrayLike | None = None,
              pickup: bool = True,
              progress: Callable[[int, float], None] | None = None,
              workers: int = 1) -> ShakeResult:
    """:func:`shake_test` on a :class:`Simulator` holding the squeezed state.

    Afterwards ``sim.state`` is the held base state (fingers locked, gravity off), or the
    squeezed state when there was no grasp to shake; the arguments are those of
    :func:`shake_test`.
    """
    return _run_directional(sim, shake_test(
        sim.model, sim.state, squeeze_force=squeeze_force, control=sim.control,
        options=sim.options, max_acceleration=max_acceleration, resolution=resolution,
        directions=directions, pickup=pickup, progress=progress, workers=workers))


def run_twist(sim: Simulator, *, squeeze_force: float,
              max_angular_acceleration: float = DEFAULT_MAX_ANGULAR_ACCELERATION,
              resolution: float = DEFAULT_ANGULAR_RESOLUTION,
              directions: ArrayLike | None = None, pickup: bool = True,
              progress: Callable[[int, float], None] | None = None,
              workers: int = 1) -> ShakeResult:
    """:func:`twist_test` on a :class:`Simulator` holding the squeezed state (see
    :func:`run_shake`)."""
    return _run_directional(sim, twist_test(
        sim.model, sim.state, squeeze_force=squeeze_force, control=sim.control,
        options=sim.options, max_angular_acceleration=max_angular_acceleration,
        resolution=resolution, directions=directions, pickup=pickup, progress=progress,
        workers=workers))


def run_dynamic_shake(sim: Simulator, *, direction: ArrayLike, time_step: float = 2e-3,
                      jerk: float = 100.0, max_acceleration: float = DEFAULT_MAX_ACCELERATION
                      ) -> float:
    """:func:`dynamic_shake` from ``sim``'s state and control (e.g. after :func:`run_shake`);
    ``sim`` is not changed."""
    return dynamic_shake(sim.model, sim.state, sim.control, direction=direction,
                         options=sim.options, time_step=time_step, jerk=jerk,
                         max_acceleration=max_acceleration)


def simulate_grasp_test(mesh: TetMesh, material: Material, grasp: Grasp, *,
                        target_force: float | None = None, steps: int = 20,
                        settings: SolverSettings | None = None, gripper: Gripper | None = None,
                        shake: bool = True,
                        max_acceleration: float = DEFAULT_MAX_ACCELERATION,
                        resolution: float = DEFAULT_RESOLUTION,
                        callback=None, workers: int = 1, settled: Settled | None = None
                        ) -> tuple[Trajectory, ShakeResult | None]:
    """Squeeze, then (optionally) pickup and shake: the metric data and its ground truth.

    Args:
        mesh, material, grasp: The object and the grasp.
        target_force: Total squeeze force [N]; None uses DefGraspSim's F*.
        steps: Squeeze load steps.
        settings, gripper: Solver settings and gripper.
        shake: Run the pickup and the shake after the squeeze.
        max_acceleration, resolution: Shake cap and bisection resolution [m/s^2].
        callback: Per-squeeze-step callback (see :meth:`ProtocolSqueeze.run`).
        workers: Processes for the shake's direction chains (see :func:`shake_test`).
        settled: The object's rest state (:func:`~softgrasp.sim.protocols.settle`, once per
            object); None settles it here.
    """
    settings = SolverSettings() if settings is None else settings
    model = SimModel(Scene(mesh, material, grasp, Gripper() if gripper is None else gripper),
                     settings.model_settings)
    options = settings.solve_options
    squeezed = ProtocolSqueeze(target_force=target_force, steps=steps,
                               settle=settled is None).squeeze(
        model, None if settled is None else settled.state(model), options=options,
        callback=callback)
    if not shake:
        return squeezed.trajectory, None
    outcome = shake_test(model, squeezed.state, squeeze_force=squeezed.force,
                         control=squeezed.control, options=options,
                         max_acceleration=max_acceleration, resolution=resolution,
                         workers=workers)
    return squeezed.trajectory, outcome.result

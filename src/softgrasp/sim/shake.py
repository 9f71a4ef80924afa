"""Ground truth: pickup and DefGraspSim's shake test ("linear instability").

Protocol (``docs/ground-truth.md``; how it runs on the engine's values:
``docs/engine.md#protocols``):

1. **Pickup.** After the squeeze reaches its target force the platform is switched off and the
   object is held against gravity by the same squeeze force (force control), friction anchored
   at the post-squeeze state. Success: an equilibrium exists with both fingers in contact. Then
   the fingers are locked where they are (displacement control), as DefGraspSim does.
2. **Shake.** Back to the post-squeeze state (the pickup only decides whether there is a grasp,
   its sag is not carried over, as in DefGraspSim's gravity-free shake mode), gravity off,
   fingers locked: the *base state*. For each of the 16 Deserno directions d (fixed in the
   object frame, the same table as the gravity metric) the gripper's acceleration a along d is
   raised; in the gripper frame that is the body load -rho a d on the object. Two criteria
   (:class:`~softgrasp.ground_truth.ShakeCriterion`):

   - **slip onset** (quasi-static, the default): each direction is loaded along its own
     monotone ramp from the base state (:func:`softgrasp.sim.search.ramp_search`: every level
     is solved from the highest level that held, bisection only upwards), with the friction
     lag iterated to convergence at every level. A level *holds* when the solve converges,
     both fingers touch the object and neither contact patch has slid across its pad by more
     than :data:`SLIDE_OUT_FRACTION` of the pad width. The first level of a ramp and the
     steps after a hold come from the friction capacity of the contacts of the state the ramp
     is at (a deterministic function of that state), never from another direction, so the
     answer of a direction does not depend on the order of the directions or on the number
     of processes.
   - **contact loss** (DefGraspSim's rule): DefGraspSim's dynamic ramp (jerk 100 m/s^3 up to
     the cap) with inertia from the base state; the commanded acceleration when a finger has
     no contact left (:func:`dynamic_shake`).

   A direction that holds at the cap records the cap with status ``censored`` (its failure
   level is above the cap); a failed pickup records 0 everywhere (``no_grasp``).
3. **Linear instability** = the mean failure acceleration over the 16 directions (higher is
   better, as in the paper); the 16 values and the minimum are kept.

Every test here works on values: :func:`pickup`, :func:`shake_test`, :func:`twist_test` and
:func:`dynamic_shake` take a model, the squeezed state and options and return new values. The
``run_*`` functions are thin wrappers for a :class:`~softgrasp.sim.simulator.Simulator`.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from softgrasp.constants import (
    SHAKE_MAX_ACCELERATION,
    SHAKE_RELATIVE_RESOLUTION,
    SHAKE_RESOLUTION,
    SHAKE_TIME_STEP,
)
from softgrasp.contacts import Trajectory
from softgrasp.errors import InvalidConfigError, SolverDivergedError
from softgrasp.fem.material import Material
from softgrasp.geometry.directions import gravity_directions
from softgrasp.geometry.mesh import TetMesh
from softgrasp.ground_truth import (
    FailureMode,
    PickupReason,
    PickupResult,
    ShakeCriterion,
    ShakeKind,
    ShakeResult,
    ShakeStatus,
)
from softgrasp.sim._fork import ForkedCalls, WorkQueue, can_fork
from softgrasp.sim.model import (
    CONTACT_FORCE_MIN,
    Control,
    DisplacementDrive,
    ForceDrive,
    FrictionLag,
    SimModel,
    SimState,
)
from softgrasp.sim.protocols import ProtocolSqueeze, Settled
from softgrasp.sim.scene import Grasp, Gripper, Scene
from softgrasp.sim.search import ladder as ladder_levels
from softgrasp.sim.search import ladder_search, ramp_search
from softgrasp.sim.settings import LagUpdate, SolveOptions, SolverSettings
from softgrasp.sim.simulator import Simulator
from softgrasp.sim.step import step

__all__ = ["DynamicShake", "PickupOutcome", "PickupResult", "ShakeOutcome", "ShakeResult",
           "dynamic_shake", "patch_slip", "pickup", "run_dynamic_shake", "run_pickup",
           "run_shake", "run_twist", "shake_options", "shake_test", "simulate_grasp_test",
           "twist_test"]

logger = logging.getLogger(__name__)

DEFAULT_MAX_ACCELERATION = SHAKE_MAX_ACCELERATION
"""DefGraspSim's acceleration cap [m/s^2]."""
DEFAULT_RESOLUTION = SHAKE_RESOLUTION
"""Smallest width of a direction's final bracket [m/s^2] (see
:data:`DEFAULT_RELATIVE_RESOLUTION`)."""
DEFAULT_RELATIVE_RESOLUTION = SHAKE_RELATIVE_RESOLUTION
"""Width of a direction's final bracket as a fraction of the answer."""
DEFAULT_MAX_ANGULAR_ACCELERATION = 1250.0
"""DefGraspSim's twist cap [rad/s^2]."""
DEFAULT_ANGULAR_RESOLUTION = 10.0
"""Smallest width of a twist direction's final bracket [rad/s^2]."""
SHAKE_NEWTON_ITERATIONS = 40
"""Newton iterations allowed per friction lag pass of a shake level: a level that needs more
is treated as having no equilibrium (``docs/ground-truth.md#levels``)."""
SHAKE_LAG_PASSES = 6
"""Friction lag passes allowed per pickup and shake level."""
SHAKE_LAG_TOLERANCE = 1e-2
"""A shake level's friction lag has converged when the contact normal forces at its result
differ from those it was lagged at by at most this fraction (``docs/engine.md#friction``)."""
SHAKE_LAG_UPDATE = LagUpdate.AITKEN
"""How the pickup's and shake's lag passes relax, unless the caller set a fixed relaxation:
plain re-lagging can settle into a period-2 oscillation of the normal forces near the friction
limit, and a fixed relaxation of 1/2 (v2's) halves the error of a lag that would converge at
once, so that the pass limit, not the physics, ended levels (``docs/ground-truth.md#levels``)."""
SLIDE_OUT_FRACTION = 0.25
"""A level whose contact patch of either finger has slid relative to its pad, as a whole, by
more than this fraction of the pad width has no hold: the object is sliding out of the grasp.
The patch's slide is the normal-force-weighted mean of its vertices' tangential displacements
since the squeezed state, i.e. the translation of the patch at its centre of pressure;
rotation about a point of the patch (pivoting) does not count (``docs/ground-truth.md#levels``).
"""
RUNAWAY_SLIDE = 2.0
"""A shake level's Newton solve stops as soon as an iterate has slid a contact patch by more
than this multiple of the slide-out limit (``SolveOptions.max_patch_slip``): such a level has
no equilibrium within reach and is recorded as ``no_equilibrium``, the mode its solve ends in
when it runs on (``docs/ground-truth.md#levels``). On the benchmark grasp the iterates of
levels whose solves converged slid at most 4.1 mm (0.8 x the limit); those of levels without
equilibrium ran on to 7-200 mm."""
FIRST_FRACTION = 0.8
"""A ramp's first level is this fraction of the friction capacity estimate of the base state."""
STEP_FRACTION = 0.8
"""After a hold the next level goes this fraction of the way to the capacity estimate of the
held state (never less than the bracket width)."""
PICKUP_SETTLE_TIME_STEP = 0.02
"""Implicit-Euler step of the pickup's settle [s]: long enough that the step's numerical
damping stops a pivoting object's swing within :data:`PICKUP_SETTLE_DURATION` (a hanging
pendulum of about 2 Hz loses about a quarter of its amplitude per step), short enough that the
object swings down the same way (capsule-g000 of the planning run: the centre of mass settles
44.4 mm below where it was with 20 ms steps, swings about 44 mm with 2 ms steps;
``docs/ground-truth.md#pickup``)."""
PICKUP_SETTLE_DURATION = 1.0
"""Longest settle of a pickup [s]; an object still moving faster than
:data:`PICKUP_REST_SPEED` then is only held if the equilibrium check finds it held."""
PICKUP_REST_SPEED = 1e-2
"""The settle ends once no vertex has moved faster than this [m/s] for
:data:`PICKUP_REST_STEPS` steps in a row (one slow step may be a swing's turning point)."""
PICKUP_REST_STEPS = 3
"""Steps in a row below :data:`PICKUP_REST_SPEED` that end the settle."""
PICKUP_SETTLE_HALVINGS = 1
"""A settle step whose solve fails is solved again as two half steps before the failure ends
the settle (a new contact or a fast turn can need the shorter step); more halvings were
measured to cost 50-100 s on grasps that failed anyway."""
DEFGRASPSIM_JERK = 100.0
"""DefGraspSim's shake ramp rate [m/s^3]."""
DYNAMIC_TIME_STEP = SHAKE_TIME_STEP
"""Implicit-Euler step of the contact-loss test [s] (``docs/ground-truth.md#contact-loss``)."""

@dataclass(frozen=True, eq=False)
class PickupOutcome:
    """What :func:`pickup` returns.

    Attributes:
        result: The pickup's result.
        state: The held state (the squeezed state when the pickup failed without a state to
            show; the state it ended in when a finger lost contact).
        control: The control that holds it (squeeze force, platform off, friction anchored at
            the squeezed state, or at the settled state after a settle).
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


@dataclass(frozen=True)
class DynamicShake:
    """What :func:`dynamic_shake` returns.

    Attributes:
        level: The commanded acceleration [m/s^2] at the first time step at which a finger had
            no contact left (or whose solve did not converge), or the cap.
        reached_cap: Whether the ramp reached the cap with both fingers touching.
        mode: :class:`~softgrasp.ground_truth.FailureMode` (contact lost, diverged, or none).
        steps: Time steps taken.
        iterations: Newton iterations spent.
    """

    level: float
    reached_cap: bool
    mode: FailureMode
    steps: int
    iterations: int


@dataclass(frozen=True)
class _Direction:
    """One direction's answer (what travels back from a forked process)."""

    index: int
    level: float
    status: ShakeStatus
    iterations: int
    levels: int
    lag_unconverged: int
    mode: FailureMode


def _check_squeeze_force(squeeze_force: float) -> None:
    if not (math.isfinite(squeeze_force) and squeeze_force > 0):
        raise InvalidConfigError(f"squeeze_force must be > 0 N, got {squeeze_force}")


def _quasi_static(options: SolveOptions | None, test: str) -> SolveOptions:
    options = SolveOptions() if options is None else options
    if options.time_step is not None:
        raise InvalidConfigError(f"the {test} is quasi-static: SolveOptions.time_step must be "
                                 f"None, got {options.time_step}")
    return options


def _held_lag(options: SolveOptions) -> SolveOptions:
    """The friction lag of a hold: iterated to :data:`SHAKE_LAG_TOLERANCE` (or the caller's
    tolerance), at most :data:`SHAKE_LAG_PASSES` passes (or the caller's count), relaxed by
    :data:`SHAKE_LAG_UPDATE` from 1 unless the caller chose a relaxation or an update (a
    fixed 0.5 is ground truth v2's lag)."""
    tolerance = (SHAKE_LAG_TOLERANCE if options.friction_lag_tolerance is None
                 else options.friction_lag_tolerance)
    update = options.friction_lag_update
    if options.friction_lag_relaxation == 1.0 and update is LagUpdate.FIXED:
        update = SHAKE_LAG_UPDATE
    return dataclasses.replace(
        options, friction_lag_passes=max(SHAKE_LAG_PASSES, options.friction_lag_passes),
        friction_lag_tolerance=tolerance, friction_lag_update=update,
        time_increment=0.0, extrapolate=False)


def shake_options(options: SolveOptions) -> SolveOptions:
    """The per-level options of the shake and twist tests, from the caller's options.

    At most :data:`SHAKE_NEWTON_ITERATIONS` Newton iterations per pass, the friction lag
    iterated to convergence (:data:`SHAKE_LAG_TOLERANCE`, at most :data:`SHAKE_LAG_PASSES`
    passes, relaxed by :data:`SHAKE_LAG_UPDATE`, unless the caller set its own), the
    caller's motion cut-off (none by default) and no time increment (the levels are not a time
    sequence).
    """
    return dataclasses.replace(
        _held_lag(options),
        max_newton_iterations=min(options.max_newton_iterations, SHAKE_NEWTON_ITERATIONS))


def _both_touch(model: SimModel, state: SimState) -> tuple[bool, tuple[int, int]]:
    counts = model.finger_contact_counts(state)
    return counts[0] > 0 and counts[1] > 0, counts


def patch_slip(model: SimModel, state: SimState, anchor: SimState,
               finger_normal: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """How far each finger's contact patch has slid on its pad since ``anchor`` [m], (2,).

    The slide of finger k's patch is |sum_i lambda_i P (x_i - x_i^anchor)| / sum_i lambda_i
    over the object surface vertices i that finger k loads (lambda_i > 0), with P the
    projection onto the pad plane (normal to the closing axis, along which alone the fingers
    move): the translation of the patch relative to the pad at its centre of pressure. A patch
    that pivots about a point of itself has rotated, not slid; 0 for a finger without contact.

    Args:
        model: The model.
        state: The state.
        anchor: Where the slip is measured from (the squeezed state of a shake).
        finger_normal: The per-vertex finger normal forces of ``state`` [N],
            (2, surface_count, 3) (``ContactReport.finger_normal``); computed when None.
    """
    if finger_normal is None:
        finger_normal = model.contact_report(state, platform=False).finger_normal
    return model.patch_slip(state.positions, anchor.positions, finger_normal)


def pickup(model: SimModel, squeezed: SimState, *, squeeze_force: float,
           control: Control | None = None, options: SolveOptions | None = None,
           settle: bool = True) -> PickupOutcome:
    """Switch the platform off and hold the object with ``squeeze_force`` [N] (force control).

    The pickup holds when an equilibrium with both fingers touching exists: first sought next
    to the squeezed state (one quasi-static solve, friction anchored at it), and, when there is
    none there and ``settle`` is set, where the object comes to rest after moving under gravity
    (a pivoting grasp swings down about the fingers; reason ``settled``; see :func:`_settle`
    and ``docs/ground-truth.md#pickup``).

    Args:
        model: The model.
        squeezed: The squeezed state (after :meth:`ProtocolSqueeze.squeeze`).
        squeeze_force: Total squeeze force [N] held during the pickup.
        control: The squeeze's control (its body load is kept; default gravity).
        options: Per-solve options (quasi-static); the pickup iterates the friction lag to
            convergence as a shake level does and has no motion cut-off beyond the caller's:
            an off-centre grasp may pivot by centimetres at its far end before friction
            balances the gravity torque, and that is still a hold.
        settle: Look for a settled equilibrium when the squeezed state has none nearby
            (default); False gives the quasi-static pickup alone (the only one before the settle).
    """
    _check_squeeze_force(squeeze_force)
    options = _held_lag(_quasi_static(options, "pickup"))
    control = model.control() if control is None else control
    held = dataclasses.replace(control, drive=ForceDrive(squeeze_force), platform=False,
                               friction_anchor=squeezed)
    com_before = model.mesh.center_of_mass(squeezed.positions)
    try:
        result = step(model, squeezed, held, options, index=0)
    except SolverDivergedError as error:
        if not settle:
            return PickupOutcome(PickupResult(False, PickupReason.DIVERGED, math.nan, (0, 0),
                                              error.iterations, str(error)), squeezed, held,
                                 None)
        return _settle(model, squeezed, held, options, com_before, error.iterations)
    touching, counts = _both_touch(model, result.state)
    sag = _sag(model, result.state, com_before)
    reason = PickupReason.OK if touching else PickupReason.LOST_CONTACT
    return PickupOutcome(PickupResult(touching, reason, sag, counts, result.iterations),
                         result.state, held, result.friction)


def _sag(model: SimModel, state: SimState, com_before: NDArray[np.float64]) -> float:
    """How far the centre of mass has moved from ``com_before`` [m]."""
    return float(np.linalg.norm(model.mesh.center_of_mass(state.positions) - com_before))


def _at_rest(state: SimState) -> SimState:
    return dataclasses.replace(state, velocities=np.zeros_like(state.positions))


def _settle_step(model: SimModel, state: SimState, control: Control, options: SolveOptions,
                 halvings: int, stage: str) -> tuple[SimState, int]:
    """One implicit-Euler step of ``options.time_step``, split into two halves (recursively,
    ``halvings`` times) when its solve fails; the new state and the Newton iterations spent.

    Raises:
        SolverDivergedError: when the shortest steps fail too (its iteration count is the
            whole step's).
    """
    try:
        result = step(model, state, control, options, stage=stage)
        return result.state, result.iterations
    except SolverDivergedError as error:
        if halvings == 0 or options.time_step is None:
            raise
        spent = error.iterations
    half = dataclasses.replace(options, time_step=0.5 * options.time_step)
    try:
        for part in ("first", "second"):
            state, more = _settle_step(model, state, control, half, halvings - 1,
                                       f"{stage}, {part} half")
            spent += more
    except SolverDivergedError as error:
        error.iterations += spent  # the message names the last solve's; the count is the step's
        raise
    return state, spent


def _settle(model: SimModel, squeezed: SimState, held: Control, options: SolveOptions,
            com_before: NDArray[np.float64], spent: int) -> PickupOutcome:
    """The pickup when the squeezed state has no equilibrium nearby: let the object move
    (implicit Euler, friction on the last step's motion, the squeeze force held) until it is
    at rest (:data:`PICKUP_REST_STEPS` slow steps), drops or :data:`PICKUP_SETTLE_DURATION` has
    passed, then ask for an equilibrium with friction anchored where it came to rest
    (``docs/ground-truth.md#pickup``). ``spent``: the iterations of the failed first solve."""
    # A step that needs more iterations than a shake level has the object falling, not
    # settling: it ends the settle as "no equilibrium" without 100 iterations of proof. The
    # friction lag is iterated in every step as in the pickup's own solve (with one pass per
    # step, banana-g001 of the planning run failed a step that the iterated lag solves).
    dynamic = dataclasses.replace(
        options, time_step=PICKUP_SETTLE_TIME_STEP, time_increment=None,
        max_newton_iterations=min(options.max_newton_iterations, SHAKE_NEWTON_ITERATIONS))
    moving = dataclasses.replace(held, friction_anchor=None)
    state = _at_rest(squeezed)
    iterations = spent
    steps = int(round(PICKUP_SETTLE_DURATION / PICKUP_SETTLE_TIME_STEP))
    resting = 0
    for k in range(1, steps + 1):
        try:
            state, used = _settle_step(model, state, moving, dynamic, PICKUP_SETTLE_HALVINGS,
                                       f"pickup settle step {k} of {steps}")
        except SolverDivergedError as error:
            return PickupOutcome(PickupResult(False, PickupReason.DIVERGED, math.nan, (0, 0),
                                              iterations + error.iterations, str(error)),
                                 squeezed, held, None)
        iterations += used
        touching, counts = _both_touch(model, state)
        if not touching:
            sag = _sag(model, state, com_before)
            return PickupOutcome(PickupResult(False, PickupReason.LOST_CONTACT, sag, counts,
                                              iterations,
                                              f"a finger lost contact "
                                              f"{k * PICKUP_SETTLE_TIME_STEP:g} s into the "
                                              f"settle"), state, moving, None)
        slow = float(np.linalg.norm(state.velocities, axis=1).max(initial=0.0))
        resting = resting + 1 if slow <= PICKUP_REST_SPEED else 0
        if resting == PICKUP_REST_STEPS:
            break
    else:
        return PickupOutcome(PickupResult(False, PickupReason.DIVERGED, math.nan, (0, 0),
                                          iterations,
                                          f"no rest within {PICKUP_SETTLE_DURATION:g} s of the "
                                          f"settle (a vertex still moves at {slow:.3g} m/s): no "
                                          f"equilibrium the object reaches"),
                             squeezed, held, None)
    settled = _at_rest(state)
    anchored = dataclasses.replace(held, friction_anchor=settled)
    try:
        result = step(model, settled, anchored, options, index=0,
                      stage="pickup at the settled state")
    except SolverDivergedError as error:
        return PickupOutcome(PickupResult(False, PickupReason.DIVERGED, math.nan, (0, 0),
                                          iterations + error.iterations,
                                          f"no equilibrium where the settle came to rest "
                                          f"after {k} steps: "
                                          f"{error}"), squeezed, held, None)
    iterations += result.iterations
    touching, counts = _both_touch(model, result.state)
    sag = _sag(model, result.state, com_before)
    reason = PickupReason.SETTLED if touching else PickupReason.LOST_CONTACT
    return PickupOutcome(PickupResult(touching, reason, sag, counts, iterations),
                         result.state, anchored, result.friction)


# ---------------------------------------------------------------------- loads
@dataclass(frozen=True)
class _Linear:
    """The shake's load along d: -a d per unit mass, and its friction capacity estimate."""

    direction: NDArray[np.float64]
    resolution = DEFAULT_RESOLUTION
    """The default bracket width of its levels [m/s^2]."""

    def body_acceleration(self, level: float, state: SimState) -> NDArray[np.float64]:
        return -level * self.direction

    def capacity(self, model: SimModel, state: SimState, finger_normal: NDArray[np.float64],
                 base_totals: NDArray[np.float64], level: float) -> float:
        """The load level [m/s^2] at which the contacts of ``state`` would fail.

        Two rigid-body bounds with the normal forces of ``state``: friction, the tangential
        load m a |d_t| against mu sum lambda (the friction force the lag of this state can
        give), and contact loss, the normal force of the finger the load pulls away from
        extrapolated linearly from the base state to zero (at the base state: each finger
        takes half of m a |d_n|).
        """
        axis = model.closing_axis
        normal = float(self.direction @ axis)
        tangential = float(np.linalg.norm(self.direction - normal * axis))
        totals = np.linalg.norm(finger_normal, axis=2).sum(axis=1)
        mass = model.object_mass
        friction = math.inf
        if tangential > 1e-9:
            friction = model.settings.friction * float(totals.sum()) / (mass * tangential)
        loss = math.inf
        if abs(normal) > 1e-9:
            finger = 0 if normal < 0 else 1  # -a d pushes the object away from this finger
            if level <= 0:
                loss = 2 * float(totals[finger]) / (mass * abs(normal))
            else:
                drop = (float(base_totals[finger]) - float(totals[finger])) / level
                if drop > 0:
                    loss = level + float(totals[finger]) / drop
        return min(friction, loss)


@dataclass(frozen=True)
class _Angular:
    """The twist's Euler load about the axis d through ``centre``, lagged at the start state,
    and its friction-torque capacity estimate."""

    direction: NDArray[np.float64]
    centre: NDArray[np.float64]
    resolution = DEFAULT_ANGULAR_RESOLUTION
    """The default bracket width of its levels [rad/s^2]."""

    def body_acceleration(self, level: float, state: SimState) -> NDArray[np.float64]:
        return -level * np.cross(self.direction, state.positions - self.centre)

    def capacity(self, model: SimModel, state: SimState, finger_normal: NDArray[np.float64],
                 base_totals: NDArray[np.float64], level: float) -> float:
        """mu sum lambda_i rho_i / I: the friction torque of the contacts about the axis over
        the moment of inertia (normal-force couples, which carry torques about axes in the pad
        plane, are left out, so this is low for those axes)."""
        surface = state.positions[model.surface_ids] - self.centre
        arm = np.linalg.norm(np.cross(self.direction, surface), axis=1)
        torque = model.settings.friction * float(
            sum(np.linalg.norm(finger_normal[k], axis=1) @ arm for k in range(2)))
        inertia = float(model.masses @ np.linalg.norm(
            np.cross(self.direction, state.positions - self.centre), axis=1) ** 2)
        return torque / inertia if inertia > 0 else math.inf


_Load = _Linear | _Angular


# ---------------------------------------------------------------------- the slip-onset ramp
def _failure_width(load: _Load, mode: FailureMode, lo: float) -> float:
    """The widest final bracket below a failure of ``mode`` seen from the hold at ``lo``.

    A level whose lag did not converge when reached from a far hold may converge from a nearer
    one (the ramp's holds go on above it), so it ends the search only within the load's default
    bracket (m/s^2 or rad/s^2) of the hold below it, however coarse the caller's bracket
    (``docs/ground-truth.md#lag-v2-1``); any other failure leaves the caller's bracket.
    """
    if mode == FailureMode.LAG_UNCONVERGED:
        return max(load.resolution, DEFAULT_RELATIVE_RESOLUTION * lo)
    return math.inf


def _slip_onset(model: SimModel, base: SimState, base_control: Control, anchor: SimState,
                load: _Load, options: SolveOptions, *, index: int, cap: float,
                resolution: float, relative_resolution: float, guess_scale: float,
                ladder: Sequence[float] = ()) -> _Direction:
    """The largest level that holds on the direction's monotone ramp from ``base`` (through
    ``ladder``'s levels, when one is given: :func:`~softgrasp.sim.search.ladder_search`)."""
    locked = dataclasses.replace(base_control, drive=DisplacementDrive(base.closing))
    slide_limit = SLIDE_OUT_FRACTION * model.scene.gripper.geometry.pad_width
    options = dataclasses.replace(options, max_patch_slip=RUNAWAY_SLIDE * slide_limit)
    base_normal = model.contact_report(base, platform=False).finger_normal
    base_totals = np.linalg.norm(base_normal, axis=2).sum(axis=1)
    # The ramp is at the highest level that held (the base state at first).
    state, normal, at = base, base_normal, 0.0
    iterations = solved = unconverged = 0
    modes: dict[float, FailureMode] = {}

    def holds(level: float) -> bool:
        nonlocal state, normal, at, iterations, solved, unconverged
        control = dataclasses.replace(locked, body_acceleration=load.body_acceleration(
            level, state))
        solved += 1
        try:
            result = step(model, state, control, options, index=solved)
        except SolverDivergedError as error:
            iterations += error.iterations
            modes[level] = FailureMode.NO_EQUILIBRIUM
            logger.debug("direction %d level %.4f from %.4f: no equilibrium (%d iterations)",
                         index, level, at, error.iterations)
            return False
        iterations += result.iterations
        logger.debug("direction %d level %.4f from %.4f: solved in %d iterations, %d lag "
                     "passes (change %.2e)", index, level, at, result.iterations,
                     result.lag_passes, result.lag_change)
        found = model.contact_report(result.state, platform=False).finger_normal
        if not (np.linalg.norm(found, axis=2) > CONTACT_FORCE_MIN).any(axis=1).all():
            modes[level] = FailureMode.CONTACT_LOST
            return False
        if patch_slip(model, result.state, anchor, found).max() > slide_limit:
            modes[level] = FailureMode.SLID_OUT
            return False
        if not result.lag_converged:
            # No normal forces consistent with the equilibrium they give: the friction lag
            # oscillates, as it does at the onset of slip. Counted as a failure, so that a
            # hold never rests on an inconsistent lag (it made answers depend on the path:
            # docs/ground-truth.md#levels).
            unconverged += 1
            modes[level] = FailureMode.LAG_UNCONVERGED
            return False
        state, normal, at = result.state, found, level
        return True

    def capacity() -> float:
        return load.capacity(model, state, normal, base_totals, at)

    def propose(lo: float) -> float:
        return lo + STEP_FRACTION * (capacity() - lo)

    def failure_width(level: float, lo: float) -> float:
        return _failure_width(load, modes.get(level, FailureMode.NONE), lo)

    def retry(level: float) -> bool:
        # A level without equilibrium from a lower hold had none from any higher one either
        # (benchmark grasp: 23 of 23 asked again failed again), so it is asked again only from
        # within a bracket width; a lagged, unconverged one may converge from closer by (8 of
        # 23 held) and is asked again as before (docs/ground-truth.md#failure-search).
        return modes.get(level) != FailureMode.NO_EQUILIBRIUM

    if ladder:
        search = ladder_search(holds, ladder, resolution=resolution,
                               relative_resolution=relative_resolution, propose=propose,
                               retry=retry, failure_width=failure_width)
    else:
        first = guess_scale * FIRST_FRACTION * capacity()
        search = ramp_search(holds, cap=cap, resolution=resolution,
                             relative_resolution=relative_resolution,
                             first=first if math.isfinite(first) else cap, propose=propose,
                             retry=retry, failure_width=failure_width)
    status = ShakeStatus.CENSORED if search.reached_cap else ShakeStatus.FAILED
    above = search.bracket[1]
    mode = modes.get(above, FailureMode.NONE) if math.isfinite(above) else FailureMode.NONE
    return _Direction(index, search.level, status, iterations, solved, unconverged, mode)


def _contact_loss(model: SimModel, base: SimState, base_control: Control, load: _Load,
                  options: SolveOptions, *, index: int, cap: float, time_step: float
                  ) -> _Direction:
    if not isinstance(load, _Linear):
        raise InvalidConfigError("the contact-loss criterion is DefGraspSim's linear shake; "
                                 "the twist has only the slip-onset criterion")
    run = dynamic_shake(model, base, base_control, direction=load.direction, options=options,
                        time_step=time_step, max_acceleration=cap)
    status = ShakeStatus.CENSORED if run.reached_cap else ShakeStatus.FAILED
    return _Direction(index, run.level, status, run.iterations, run.steps, 0, run.mode)


def _unit_directions(directions: ArrayLike | None) -> NDArray[np.float64]:
    dirs = gravity_directions(16) if directions is None else np.asarray(directions, float)
    if dirs.ndim != 2 or dirs.shape[1] != 3 or not np.allclose(np.linalg.norm(dirs, axis=1), 1):
        raise InvalidConfigError(f"directions must be unit vectors (k, 3), got {dirs.shape}")
    return dirs


def _check_search(cap: float, resolution: float, relative_resolution: float,
                  guess_scale: float) -> None:
    if not (cap > 0 and 0 < resolution <= cap):
        raise InvalidConfigError(f"need 0 < resolution <= cap, got {resolution}, {cap}")
    if not (math.isfinite(relative_resolution) and 0 <= relative_resolution < 1):
        raise InvalidConfigError(
            f"relative_resolution must be in [0, 1), got {relative_resolution}")
    if not (math.isfinite(guess_scale) and guess_scale > 0):
        raise InvalidConfigError(f"guess_scale must be > 0, got {guess_scale}")


def _directional_test(model: SimModel, squeezed: SimState, loads: Sequence[_Load], *,
                      control: Control | None, options: SolveOptions | None,
                      squeeze_force: float, pickup_first: bool, cap: float, resolution: float,
                      relative_resolution: float, kind: ShakeKind, criterion: ShakeCriterion,
                      guess_scale: float, time_step: float, start: float,
                      progress: Callable[[int, float], None] | None, workers: int,
                      ladder: Sequence[float] = ()) -> ShakeOutcome:
    """Pickup, then lock the fingers, switch gravity off and find the failure level along each
    direction.

    The directional tests start from the squeezed state with gravity off, as DefGraspSim's
    gravity-free ``lin_acc``/``ang_acc`` modes do: the pickup under gravity decides whether there
    is a grasp to test, but its sag (an off-centre grasp can pivot by centimetres) is not carried
    into the shake. Friction stays anchored at the post-squeeze state. Because the pickup and the
    directions are independent, the base state (fingers locked, gravity off) is solved first and
    the forked processes start before the pickup runs; a failed pickup cancels them.
    """
    criterion = ShakeCriterion(criterion)
    if ladder:
        if criterion != ShakeCriterion.SLIP_ONSET:
            raise InvalidConfigError(f"a shake ladder ({list(ladder)} m/s^2) is a slip-onset "
                                     f"test; the {criterion} criterion has its own ramp: "
                                     "leave shake.levels empty")
        ladder = ladder_levels(ladder)
        cap = ladder[-1]  # the top of the ladder is the cap: held there is censored
        resolution = min(resolution, cap)
    _check_search(cap, resolution, relative_resolution, guess_scale)
    if criterion == ShakeCriterion.CONTACT_LOSS and not (math.isfinite(time_step)
                                                          and time_step > 0):
        raise InvalidConfigError(f"time_step must be > 0 s, got {time_step}")
    if pickup_first:
        _check_squeeze_force(squeeze_force)  # before the base solve and the fork
    options = _quasi_static(options, f"{kind} test")
    control = model.control() if control is None else control
    count = len(loads)
    dirs = np.array([load.direction for load in loads])
    child_cpu = 0.0

    def result(held: PickupResult, found: Sequence[_Direction]) -> ShakeResult:
        ordered = sorted(found, key=lambda item: item.index)
        if not ordered:  # no grasp: every direction records 0
            ordered = [_Direction(j, 0.0, ShakeStatus.NO_GRASP, 0, 0, 0, FailureMode.NONE)
                       for j in range(count)]
        return ShakeResult(
            dirs, np.array([d.level for d in ordered]), tuple(d.status for d in ordered),
            np.array([d.iterations for d in ordered], dtype=np.int64), cap, resolution, held,
            time.process_time() - start + child_cpu, kind, criterion=criterion,
            relative_resolution=relative_resolution,
            levels=np.array([d.levels for d in ordered], dtype=np.int64),
            lag_unconverged=np.array([d.lag_unconverged for d in ordered], dtype=np.int64),
            failure_modes=tuple(d.mode for d in ordered))

    level_options = shake_options(options)
    # Lock the fingers, switch gravity and the platform off: the base state of every direction.
    base_control = dataclasses.replace(
        control, drive=DisplacementDrive(squeezed.closing), body_acceleration=np.zeros(3),
        platform=False, friction_anchor=squeezed)
    try:
        base_result = step(model, squeezed, base_control, level_options, index=0)
        base_ok = _both_touch(model, base_result.state)[0]
    except SolverDivergedError:
        base_result, base_ok = None, False
    base = squeezed if base_result is None else base_result.state

    def solve(j: int) -> _Direction:
        if criterion == ShakeCriterion.CONTACT_LOSS:
            answer = _contact_loss(model, base, base_control, loads[j], options, index=j,
                                   cap=cap, time_step=time_step)
        else:
            answer = _slip_onset(model, base, base_control, squeezed, loads[j], level_options,
                                 index=j, cap=cap, resolution=resolution,
                                 relative_resolution=relative_resolution,
                                 guess_scale=guess_scale, ladder=ladder)
        logger.info("%s direction %d (%s): %.3f (%s, %s, %d levels, %d Newton iterations)",
                    kind, j, criterion, answer.level, answer.status, answer.mode,
                    answer.levels, answer.iterations)
        return answer

    # Directions are handed out as the processes become free, not in fixed shares: they cost
    # unlike amounts (66 to 663 Newton iterations on the benchmark grasp) and the parent runs
    # the pickup first (docs/engine.md#forking).
    forking = base_ok and can_fork(workers, count)
    queue = WorkQueue(count, shared=forking)
    forked = None
    try:
        if forking:
            forked = ForkedCalls(lambda _: queue.drain(solve), [None] * (min(workers, count) - 1),
                                 name="softgrasp-shake")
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
            return ShakeOutcome(result(held, ()), squeezed, after, None)

        def solve_reported(j: int) -> _Direction:
            answer = solve(j)
            if progress is not None:
                progress(j, answer.level)
            return answer

        found = queue.drain(solve_reported)
        if forked is not None:
            late, child_cpu = forked.collect()
            forked = None
            for item in (item for part in late for item in part):
                if progress is not None:
                    progress(item.index, item.level)  # the children's, once they are back
                found.append(item)
    finally:
        if forked is not None:
            forked.cancel()
    assert base_result is not None  # base_ok
    return ShakeOutcome(result(held, found), base, base_control, base_result.friction)


def shake_test(model: SimModel, squeezed: SimState, *, squeeze_force: float,
               control: Control | None = None, options: SolveOptions | None = None,
               max_acceleration: float = DEFAULT_MAX_ACCELERATION,
               resolution: float = DEFAULT_RESOLUTION,
               relative_resolution: float = DEFAULT_RELATIVE_RESOLUTION,
               directions: ArrayLike | None = None, pickup: bool = True,
               criterion: ShakeCriterion | str = ShakeCriterion.SLIP_ONSET,
               time_step: float = DYNAMIC_TIME_STEP, guess_scale: float = 1.0,
               progress: Callable[[int, float], None] | None = None,
               workers: int = 1, ladder: Sequence[float] = ()) -> ShakeOutcome:
    """Pickup, then the shake along every direction, on values.

    Args:
        model: The model.
        squeezed: The squeezed state (after :meth:`ProtocolSqueeze.squeeze`).
        squeeze_force: Total squeeze force of the squeeze [N], held during pickup.
        control: The squeeze's control (default gravity and the scene's platform).
        options: The caller's per-solve options (quasi-static); the levels use
            :func:`shake_options` of them.
        max_acceleration: Cap [m/s^2].
        resolution: Smallest width of the final bracket [m/s^2] (slip onset).
        relative_resolution: Width of the final bracket as a fraction of the level.
        directions: Unit directions (k, 3) in the object frame; default the 16 Deserno ones.
        pickup: Run the pickup (platform off under gravity) first; False shakes straight
            from the squeezed state, as DefGraspSim's gravity-free ``lin_acc`` mode.
        criterion: ``"slip-onset"`` (quasi-static, default) or ``"contact-loss"``
            (DefGraspSim's dynamic ramp, :func:`dynamic_shake`).
        time_step: Implicit-Euler step of the contact-loss test [s].
        guess_scale: Scales the first level of every ramp (a check of how much the answers
            depend on where the ramp starts; they should not beyond the resolution).
        progress: Called with (direction index, failure acceleration) after each direction.
        workers: Processes for the directions (forked, Linux only; each direction is
            independent, so the answers do not depend on the number).
        ladder: Levels [m/s^2] each asked directly from the one below it, with the search
            between two levels only where the upper one failed in a way that may hold from
            closer by (slip onset only, :func:`~softgrasp.sim.search.ladder_search`); the top
            level is the cap (``max_acceleration`` is not used). Empty: the search up to
            ``max_acceleration``.

    Returns:
        The result (a failed pickup records 0 for every direction, not an exception) and the
        base state it ends in.
    """
    start = time.process_time()
    dirs = _unit_directions(directions)
    return _directional_test(model, squeezed, [_Linear(d) for d in dirs], control=control,
                             options=options, squeeze_force=squeeze_force, pickup_first=pickup,
                             cap=max_acceleration, resolution=resolution,
                             relative_resolution=relative_resolution, kind=ShakeKind.LINEAR,
                             criterion=ShakeCriterion(criterion), guess_scale=guess_scale,
                             time_step=time_step, start=start, progress=progress,
                             workers=workers, ladder=ladder)


def twist_test(model: SimModel, squeezed: SimState, *, squeeze_force: float,
               control: Control | None = None, options: SolveOptions | None = None,
               max_angular_acceleration: float = DEFAULT_MAX_ANGULAR_ACCELERATION,
               resolution: float = DEFAULT_ANGULAR_RESOLUTION,
               relative_resolution: float = DEFAULT_RELATIVE_RESOLUTION,
               directions: ArrayLike | None = None, pickup: bool = True,
               guess_scale: float = 1.0,
               progress: Callable[[int, float], None] | None = None,
               workers: int = 1) -> ShakeOutcome:
    """Pickup, then the quasi-static twist test ("angular instability") along every direction.

    The gripper's angular acceleration alpha about the axis along d through the grasp centre p
    (DefGraspSim re-centres the hand so that the point between the fingertips is on the twist
    axis) loads each vertex with the Euler force -m alpha d x (x - p), applied as a lagged load
    (fixed at the positions each level starts from; the Euler force is not conservative). The
    levels follow the same monotone ramp as the shake's slip onset.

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
    return _directional_test(model, squeezed, [_Angular(d, centre[:3]) for d in dirs],
                             control=control, options=options, squeeze_force=squeeze_force,
                             pickup_first=pickup, cap=max_angular_acceleration,
                             resolution=resolution, relative_resolution=relative_resolution,
                             kind=ShakeKind.ANGULAR, criterion=ShakeCriterion.SLIP_ONSET,
                             guess_scale=guess_scale, time_step=DYNAMIC_TIME_STEP, start=start,
                             progress=progress, workers=workers)


def dynamic_shake(model: SimModel, base: SimState, control: Control, *, direction: ArrayLike,
                  options: SolveOptions | None = None, time_step: float = DYNAMIC_TIME_STEP,
                  jerk: float = DEFGRASPSIM_JERK,
                  max_acceleration: float = DEFAULT_MAX_ACCELERATION) -> DynamicShake:
    """DefGraspSim's ramp with inertia (implicit Euler) along one direction.

    The gripper acceleration ramps as a_k = min(max_acceleration, jerk k dt); in the gripper
    frame the object feels -a_k d. The fingers stay locked at ``base``; the run stops at the
    first step after which a finger has no contact left (DefGraspSim's failure rule) and
    returns the commanded acceleration of that step, or ``max_acceleration`` when the ramp
    reaches the cap with both fingers touching (DefGraspSim stops there too). Friction is
    referenced to the previous time step (it acts on velocities), so the control's friction
    anchor is not used. A step whose solve does not converge ends the run too, recorded as
    :attr:`~softgrasp.ground_truth.FailureMode.DIVERGED` (never as a hold).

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
    if not (math.isfinite(time_step) and time_step > 0 and math.isfinite(jerk) and jerk > 0
            and math.isfinite(max_acceleration) and max_acceleration > 0):
        raise InvalidConfigError(f"dynamic shake needs time_step, jerk and max_acceleration > "
                                 f"0, got {time_step}, {jerk}, {max_acceleration}")
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    options = dataclasses.replace(SolveOptions() if options is None else options,
                                  time_step=time_step, time_increment=None, extrapolate=False)
    state = SimState(base.time, base.positions, np.zeros_like(base.positions), base.closing,
                     base.finger_offsets)
    # The previous step is the friction reference: dynamic friction works on velocities.
    locked = dataclasses.replace(control, drive=DisplacementDrive(base.closing),
                                 friction_anchor=None)
    steps = int(math.ceil(max_acceleration / (jerk * time_step) - 1e-9))
    iterations = 0
    for k in range(1, steps + 1):
        a = min(max_acceleration, jerk * k * time_step)
        try:
            result = step(model, state,
                          dataclasses.replace(locked, body_acceleration=-a * d), options,
                          index=k)
        except SolverDivergedError as error:
            return DynamicShake(a, False, FailureMode.DIVERGED, k, iterations + error.iterations)
        iterations += result.iterations
        state = result.state
        if not _both_touch(model, state)[0]:
            return DynamicShake(a, False, FailureMode.CONTACT_LOST, k, iterations)
    return DynamicShake(max_acceleration, True, FailureMode.NONE, steps, iterations)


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
              resolution: float = DEFAULT_RESOLUTION,
              relative_resolution: float = DEFAULT_RELATIVE_RESOLUTION,
              directions: ArrayLike | None = None, pickup: bool = True,
              criterion: ShakeCriterion | str = ShakeCriterion.SLIP_ONSET,
              time_step: float = DYNAMIC_TIME_STEP, guess_scale: float = 1.0,
              progress: Callable[[int, float], None] | None = None,
              workers: int = 1, ladder: Sequence[float] = ()) -> ShakeResult:
    """:func:`shake_test` on a :class:`Simulator` holding the squeezed state.

    Afterwards ``sim.state`` is the held base state (fingers locked, gravity off), or the
    squeezed state when there was no grasp to shake; the arguments are those of
    :func:`shake_test`.
    """
    return _run_directional(sim, shake_test(
        sim.model, sim.state, squeeze_force=squeeze_force, control=sim.control,
        options=sim.options, max_acceleration=max_acceleration, resolution=resolution,
        relative_resolution=relative_resolution, directions=directions, pickup=pickup,
        criterion=criterion, time_step=time_step, guess_scale=guess_scale, progress=progress,
        workers=workers, ladder=ladder))


def run_twist(sim: Simulator, *, squeeze_force: float,
              max_angular_acceleration: float = DEFAULT_MAX_ANGULAR_ACCELERATION,
              resolution: float = DEFAULT_ANGULAR_RESOLUTION,
              relative_resolution: float = DEFAULT_RELATIVE_RESOLUTION,
              directions: ArrayLike | None = None, pickup: bool = True,
              progress: Callable[[int, float], None] | None = None,
              workers: int = 1) -> ShakeResult:
    """:func:`twist_test` on a :class:`Simulator` holding the squeezed state (see
    :func:`run_shake`)."""
    return _run_directional(sim, twist_test(
        sim.model, sim.state, squeeze_force=squeeze_force, control=sim.control,
        options=sim.options, max_angular_acceleration=max_angular_acceleration,
        resolution=resolution, relative_resolution=relative_resolution,
        directions=directions, pickup=pickup, progress=progress, workers=workers))


def run_dynamic_shake(sim: Simulator, *, direction: ArrayLike,
                      time_step: float = DYNAMIC_TIME_STEP, jerk: float = DEFGRASPSIM_JERK,
                      max_acceleration: float = DEFAULT_MAX_ACCELERATION) -> DynamicShake:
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
                        relative_resolution: float = DEFAULT_RELATIVE_RESOLUTION,
                        criterion: ShakeCriterion | str = ShakeCriterion.SLIP_ONSET,
                        time_step: float = DYNAMIC_TIME_STEP,
                        callback=None, workers: int = 1, settled: Settled | None = None,
                        ladder: Sequence[float] = ()) -> tuple[Trajectory, ShakeResult | None]:
    """Squeeze, then (optionally) pickup and shake: the metric data and its ground truth.

    Args:
        mesh, material, grasp: The object and the grasp.
        target_force: Total squeeze force [N]; None uses DefGraspSim's F*.
        steps: Squeeze load steps.
        settings, gripper: Solver settings and gripper.
        shake: Run the pickup and the shake after the squeeze.
        max_acceleration, resolution, relative_resolution: Shake cap and the final bracket's
            widths (see :func:`shake_test`).
        criterion, time_step: The failure criterion and the contact-loss time step.
        ladder: Shake levels that shape the ramp and cap it (see :func:`shake_test`).
        callback: Per-squeeze-step callback (see :meth:`ProtocolSqueeze.run`).
        workers: Processes for the shake's directions (see :func:`shake_test`).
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
                         relative_resolution=relative_resolution, criterion=criterion,
                         time_step=time_step, workers=workers, ladder=ladder)
    return squeezed.trajectory, outcome.result

"""Ground truth: pickup and DefGraspSim's shake test ("linear instability"), quasi-statically.

Protocol (``defgraspsim-protocol.md`` §1.7-§1.8, ``solver-notes.md`` §3.6):

1. **Pickup.** After the squeeze reaches its target force the platform is removed and the object
   is held against gravity by the same squeeze force (force control), friction anchored at the
   post-squeeze state. Success: an equilibrium exists with both fingers in contact. Then the
   fingers are locked where they are (displacement control), as DefGraspSim does.
2. **Shake.** Back to the post-squeeze state (the pickup only decides whether there is a grasp,
   its sag is not carried over, as in DefGraspSim's gravity-free shake mode), gravity off,
   fingers locked. For each of the 16 Deserno directions d (fixed in the
   object frame, the same table as the gravity metric) the gripper's acceleration a along d is
   raised; in the gripper frame that is the body load -rho a d on the object. A level *holds*
   when an equilibrium exists with both fingers touching the object. The failure acceleration is
   found by bracketing and bisection to ``resolution`` (0.5 m/s^2), capped at
   ``max_acceleration`` (50 m/s^2): a direction that holds at the cap records the cap, one that
   fails at once records 0. Every level starts from the converged state of the last level that
   held, with friction anchored at the post-squeeze state. The directions are searched in
   :data:`CHAINS` fixed chains (each search starts from the previous direction's answer); the
   chains are independent, so they can run in parallel processes with the same answers.
3. **Linear instability** = the mean failure acceleration over the 16 directions (higher is
   better, as in the paper); the 16 values and the minimum are kept.

Failure means no equilibrium (Newton does not converge: the object accelerates away, which the
step clamp turns into a stalled solve) or a finger with no contact left. A centre-of-mass
displacement threshold is deliberately not used: a soft object deforms by millimetres under the
load long before it slips.

The dynamic variant (:func:`run_dynamic_shake`) integrates the same loads with implicit Euler
and inertia along DefGraspSim's ramp (jerk 100 m/s^3 up to 50 m/s^2), failing when a finger loses
all contacts; it exists to measure how far the quasi-static answer is from the dynamic one.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import multiprocessing
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from softgrasp._files import write_text_atomic
from softgrasp.contacts import Trajectory
from softgrasp.errors import InvalidConfigError, SolverDivergedError, TrajectoryFormatError
from softgrasp.fem.material import Material
from softgrasp.geometry.directions import gravity_directions
from softgrasp.geometry.mesh import TetMesh
from softgrasp.sim.protocols import ProtocolSqueeze
from softgrasp.sim.scene import Grasp, Gripper, Scene
from softgrasp.sim.settings import SolverSettings
from softgrasp.sim.simulator import DisplacementDrive, ForceDrive, SimState, Simulator

__all__ = ["PickupResult", "ShakeResult", "run_dynamic_shake", "run_pickup", "run_shake",
           "run_twist", "simulate_grasp_test"]

logger = logging.getLogger(__name__)

DEFAULT_MAX_ACCELERATION = 50.0
"""DefGraspSim's acceleration cap [m/s^2]."""
DEFAULT_RESOLUTION = 0.5
"""Bisection resolution of the failure acceleration [m/s^2]."""
DEFAULT_MAX_ANGULAR_ACCELERATION = 1250.0
"""DefGraspSim's twist cap [rad/s^2]."""
DEFAULT_ANGULAR_RESOLUTION = 10.0
"""Bisection resolution of the twist failure level [rad/s^2]."""
KIND_LINEAR, KIND_ANGULAR = "linear", "angular"
SHAKE_NEWTON_ITERATIONS = 40
"""Newton iterations allowed per shake level: near capacity a level needs 5-35 (solver-notes
§3.6); a level that needs more is treated as having no equilibrium."""
SHAKE_MAX_MOTION = 2e-2
"""A shake level whose solve moves a vertex by more than this [m] along any axis has no nearby
equilibrium: the object is sliding out ("motion grows without bound"). Each level starts from
the last level that held, and a holding level moves vertices by elastic deformation, micro-slip
(0.3-0.5 mm at 20 m/s^2, solver-notes §3.6) and pivoting. Pivoting can come close to the cut-off
on tall objects: on two tall-cylinder grasps, levels that held moved by up to 19.4 and 18.7 mm
(4.1 and 6.4 mm on the short cylinder), so there a hold that needs more than 20 mm counts as a
failure. The Coulomb tests check that the cut-off moves no answer in the pad plane."""
SHAKE_LAG_PASSES = 2
"""Normal-force lag passes per shake level (solver-notes §6: two to three for hold/shake)."""
BRACKET_STEPS = 4
"""First bracketing step around a guess, in units of the resolution (2 m/s^2 for the shake)."""
CHAINS = 2
"""The directions are searched in this many independent chains (consecutive blocks of the
direction table). Within a chain each search starts from the previous direction's answer; the
first direction of a chain starts cold. Fixed, so that the answers do not depend on how many
processes run the chains."""

SHAKE_FILE_FORMAT = "softgrasp.shake"

STATUS_HELD = "held"          # equilibrium at the cap
STATUS_FAILED = "failed"      # bracketed failure below the cap
STATUS_NO_GRASP = "no_grasp"  # pickup failed: nothing to shake, every direction records 0


@dataclass(frozen=True)
class PickupResult:
    """Outcome of removing the platform with the squeeze force held.

    Attributes:
        success: An equilibrium exists with both fingers in contact.
        reason: "ok", "diverged" (no equilibrium) or "lost_contact".
        sag: Centre-of-mass displacement from the squeezed state [m].
        contact_counts: Contacts on (left, right) after pickup.
        iterations: Newton iterations spent.
        message: The solver message when it failed.
    """

    success: bool
    reason: str
    sag: float
    contact_counts: tuple[int, int]
    iterations: int
    message: str = ""


@dataclass(frozen=True)
class ShakeResult:
    """The shake (or twist) ground truth of one grasp.

    Attributes:
        directions: The test directions in the object frame, shape (k, 3) (the 16 Deserno ones
            by default).
        failure_accelerations: Largest level that held per direction, shape (k,), in
            [0, max_acceleration]: linear acceleration [m/s^2] for the shake, angular
            acceleration [rad/s^2] for the twist; the cap means it never failed, 0 that it
            failed at once.
        statuses: Per direction: "held" (reached the cap), "failed" or "no_grasp".
        iterations: Newton iterations spent per direction, shape (k,).
        max_acceleration: The cap [m/s^2 or rad/s^2].
        resolution: Bisection resolution [m/s^2 or rad/s^2].
        pickup: The pickup that preceded the test.
        cpu_time_s: CPU time of pickup + test in this process [s].
        kind: "linear" (shake) or "angular" (twist).
    """

    directions: NDArray[np.float64]
    failure_accelerations: NDArray[np.float64]
    statuses: tuple[str, ...]
    iterations: NDArray[np.int64]
    max_acceleration: float
    resolution: float
    pickup: PickupResult
    cpu_time_s: float
    kind: str = KIND_LINEAR

    @property
    def mean(self) -> float:
        """Linear (angular) instability: the mean failure level over the directions."""
        return float(np.mean(self.failure_accelerations))

    @property
    def minimum(self) -> float:
        """Worst direction's failure acceleration [m/s^2]."""
        return float(np.min(self.failure_accelerations))

    @property
    def pickup_success(self) -> bool:
        """Whether the pickup held."""
        return self.pickup.success

    def as_dict(self) -> dict[str, float | int | bool | str]:
        """Flat JSON-able values with unit-suffixed names."""
        if self.kind == KIND_LINEAR:
            test, mean_name, min_name, value, unit = (
                "shake", "linear_instability", "min_failure_accel", "failure_accel", "m_s2")
        else:
            test, mean_name, min_name, value, unit = (
                "twist", "angular_instability", "min_failure_ang_accel", "failure_ang_accel",
                "rad_s2")
        out: dict[str, float | int | bool | str] = {
            f"{mean_name}_{unit}": self.mean,
            f"{min_name}_{unit}": self.minimum,
            "pickup_success": self.pickup.success,
            "pickup_reason": self.pickup.reason,
            "pickup_sag_m": self.pickup.sag,
            f"{test}_newton_iterations": int(self.iterations.sum()),
            f"{test}_cpu_time_s": self.cpu_time_s,
        }
        for j, (level, status) in enumerate(zip(self.failure_accelerations, self.statuses,
                                                strict=True)):
            out[f"{value}_{j:02d}_{unit}"] = float(level)
            out[f"{test}_status_{j:02d}"] = status
        return out

    def save(self, path: str | os.PathLike) -> Path:
        """Write the result as JSON (atomically); :meth:`load` reads it back."""
        data = {
            "format": SHAKE_FILE_FORMAT,
            "kind": self.kind,
            "directions": self.directions.tolist(),
            "failure_levels": self.failure_accelerations.tolist(),
            "statuses": list(self.statuses),
            "iterations": self.iterations.tolist(),
            "max_level": self.max_acceleration,
            "resolution": self.resolution,
            "pickup": dataclasses.asdict(self.pickup),
            "cpu_time_s": self.cpu_time_s,
            "mean_level": self.mean,
        }
        return write_text_atomic(path, json.dumps(data, indent=1))

    @classmethod
    def load(cls, path: str | os.PathLike) -> ShakeResult:
        """Read a result written by :meth:`save`."""
        try:
            data = json.loads(Path(path).read_text())
            if data.get("format") != SHAKE_FILE_FORMAT:
                raise ValueError(f"format is {data.get('format')!r}")
            pickup = data["pickup"]
            pickup["contact_counts"] = tuple(pickup["contact_counts"])
            return cls(np.array(data["directions"], dtype=float),
                       np.array(data["failure_levels"], dtype=float),
                       tuple(data["statuses"]), np.array(data["iterations"], dtype=np.int64),
                       float(data["max_level"]), float(data["resolution"]),
                       PickupResult(**pickup), float(data["cpu_time_s"]), data["kind"])
        except (OSError, ValueError, KeyError, TypeError) as error:
            raise TrajectoryFormatError(f"cannot read a shake result from {path}: {error}"
                                        ) from error


def _both_fingers_touch(sim: Simulator) -> tuple[bool, tuple[int, int]]:
    counts = sim.contact_frame().contact_counts()
    return counts[0] > 0 and counts[1] > 0, counts


def _solve_level(sim: Simulator, drive, *, step_index: int) -> tuple[bool, int]:
    """One quasi-static solve from ``sim.state``; True if it holds (state advanced)."""
    saved = sim.state
    try:
        result = sim.step(drive, step_index=step_index, time_increment=0.0)
    except SolverDivergedError as error:
        sim.state = saved
        return False, error.iterations
    touching, _ = _both_fingers_touch(sim)
    if not touching:
        sim.state = saved
        return False, result.iterations
    return True, result.iterations


def _check_squeeze_force(squeeze_force: float) -> None:
    if not (math.isfinite(squeeze_force) and squeeze_force > 0):
        raise InvalidConfigError(f"squeeze_force must be > 0 N, got {squeeze_force}")


def run_pickup(sim: Simulator, *, squeeze_force: float) -> PickupResult:
    """Remove the platform and hold the object against gravity with ``squeeze_force`` [N].

    ``sim`` must hold the squeezed state (after :meth:`ProtocolSqueeze.run`). On success the
    state is the held one; friction stays anchored at the post-squeeze state.
    """
    _check_squeeze_force(squeeze_force)
    squeezed = sim.state
    com_before = sim.mesh.center_of_mass(squeezed.positions)
    sim.anchor_friction()
    sim.remove_platform()
    settings = sim.settings
    # No motion cut-off here: an off-centre grasp may pivot by centimetres at its far end
    # before friction balances the gravity torque, and that is still a hold.
    sim.settings = dataclasses.replace(
        settings, friction_lag_passes=max(SHAKE_LAG_PASSES, settings.friction_lag_passes))
    try:
        result = sim.step(ForceDrive(squeeze_force), step_index=0, time_increment=0.0)
    except SolverDivergedError as error:
        sim.state = squeezed
        return PickupResult(False, "diverged", math.nan, (0, 0), error.iterations, str(error))
    finally:
        sim.settings = settings
    touching, counts = _both_fingers_touch(sim)
    sag = float(np.linalg.norm(sim.mesh.center_of_mass(sim.state.positions) - com_before))
    if not touching:
        return PickupResult(False, "lost_contact", sag, counts, result.iterations)
    return PickupResult(True, "ok", sag, counts, result.iterations)


BodyLoad = Callable[[float, SimState], NDArray[np.float64]]
"""Body acceleration (3,) or (vertex_count, 3) [m/s^2] at a load level, from the state the
level starts from (a lagged load)."""


def _failure_level(sim: Simulator, base: SimState, load: BodyLoad, *, cap: float,
                   resolution: float, guess: float | None) -> tuple[float, str, int]:
    """Bracket and bisect the largest load level that still holds (fingers locked)."""
    locked = DisplacementDrive(base.closing)
    iterations = 0

    def holds(level: float) -> bool:
        nonlocal iterations
        sim.set_body_acceleration(load(level, sim.state))
        ok, spent = _solve_level(sim, locked, step_index=int(round(level / resolution)))
        iterations += spent
        return ok

    sim.state = base
    lo, hi = 0.0, cap
    if guess is None:
        if holds(cap):
            return cap, STATUS_HELD, iterations
    else:
        # Search outwards from the guess (the previous direction's answer; neighbouring
        # directions fail at similar levels) in doubling steps, then bisect the bracket.
        step = BRACKET_STEPS * resolution
        level = min(max(guess, resolution), cap)
        if holds(level):
            lo = level
            while lo < cap:
                level = min(cap, lo + step)
                if not holds(level):
                    hi = level
                    break
                lo, step = level, 2 * step
            else:
                return cap, STATUS_HELD, iterations
        else:
            hi = level
            while hi - step > 0:
                level = hi - step
                if holds(level):
                    lo = level
                    break
                hi, step = level, 2 * step
    while hi - lo > resolution:
        middle = 0.5 * (lo + hi)
        if holds(middle):
            lo = middle  # the state now holds at lo: the next level starts from it
        else:
            hi = middle
    return lo, STATUS_FAILED, iterations


def _unit_directions(directions: ArrayLike | None) -> NDArray[np.float64]:
    dirs = gravity_directions(16) if directions is None else np.asarray(directions, float)
    if dirs.ndim != 2 or dirs.shape[1] != 3 or not np.allclose(np.linalg.norm(dirs, axis=1), 1):
        raise InvalidConfigError(f"directions must be unit vectors (k, 3), got {dirs.shape}")
    return dirs


def _directional_test(sim: Simulator, dirs: NDArray[np.float64],
                      load_along: Callable[[NDArray[np.float64]], BodyLoad], *,
                      squeeze_force: float, pickup: bool, cap: float, resolution: float,
                      kind: str, start: float, progress: Callable[[int, float], None] | None,
                      workers: int = 1) -> ShakeResult:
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
    if pickup:
        _check_squeeze_force(squeeze_force)  # before the base solve and the fork
    count = len(dirs)
    failure = np.zeros(count)
    iterations = np.zeros(count, dtype=np.int64)
    statuses = [STATUS_FAILED] * count
    child_cpu = 0.0

    def result(held: PickupResult, statuses: tuple[str, ...]) -> ShakeResult:
        return ShakeResult(dirs, failure, statuses, iterations, cap, resolution, held,
                           time.process_time() - start + child_cpu, kind)

    squeezed, settings, gravity = sim.state, sim.settings, sim.body_acceleration.copy()
    sim.anchor_friction()
    sim.remove_platform()
    shake_settings = dataclasses.replace(
        settings, max_newton_iterations=min(settings.max_newton_iterations,
                                            SHAKE_NEWTON_ITERATIONS),
        friction_lag_passes=max(SHAKE_LAG_PASSES, settings.friction_lag_passes),
        max_motion=SHAKE_MAX_MOTION if settings.max_motion is None else settings.max_motion)
    forked = None
    try:
        # Lock the fingers and switch gravity off: the base state of every direction.
        sim.settings = shake_settings
        sim.set_body_acceleration(np.zeros(3))
        base_ok, _ = _solve_level(sim, DisplacementDrive(squeezed.closing), step_index=0)
        base = sim.state

        def chain(indices: range, report: bool = True) -> list[tuple[int, float, str, int]]:
            found, guess = [], None
            for j in indices:
                value, status, spent = _failure_level(sim, base, load_along(dirs[j]), cap=cap,
                                                      resolution=resolution, guess=guess)
                guess = value if status == STATUS_FAILED else None
                logger.info("%s direction %d: %.2f (%s, %d Newton iterations)", kind, j,
                            value, status, spent)
                if report and progress is not None:
                    progress(j, value)
                found.append((j, value, status, spent))
            return found

        bounds = np.linspace(0, count, min(CHAINS, count) + 1).round().astype(int)
        chains = [range(a, b) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
        if base_ok and _forking(workers, len(chains)):
            forked = _ForkedChains(chain, chains[1:])
        # The pickup, with the caller's settings and gravity, from the squeezed state.
        sim.settings = settings
        sim.set_body_acceleration(gravity)
        sim.state = squeezed
        if pickup:
            held = run_pickup(sim, squeeze_force=squeeze_force)
        else:
            held = PickupResult(True, "skipped", 0.0, sim.contact_frame().contact_counts(), 0)
        if not held.success or not base_ok:
            # Without gravity and with locked fingers a held object has nothing pulling it
            # out; if the base state still has no equilibrium, there is no grasp to test.
            logger.info("no grasp to shake (pickup %s, base state %s): every direction "
                        "records 0", held.reason, "ok" if base_ok else "diverged")
            sim.state = squeezed
            return result(held, (STATUS_NO_GRASP,) * count)
        sim.settings = shake_settings
        sim.set_body_acceleration(np.zeros(3))
        if forked is None:
            found = [item for indices in chains for item in chain(indices)]
        else:
            found = chain(chains[0])
            late, child_cpu = forked.collect()
            forked = None
            for j, value, _, _ in late:
                if progress is not None:
                    progress(j, value)  # the children's directions, once they are back
            found += late
        for j, value, status, spent in found:
            failure[j], iterations[j], statuses[j] = value, spent, status
        sim.state = base
        sim.set_body_acceleration(np.zeros(3))
    finally:
        if forked is not None:
            forked.cancel()
        sim.settings = settings
    return result(held, tuple(statuses))


def _forking(workers: int, chains: int) -> bool:
    """Whether to run chains in forked processes (fork is only safe to rely on on Linux)."""
    if min(workers, chains) <= 1:
        return False
    if "fork" not in multiprocessing.get_all_start_methods():
        logger.info("parallel shake needs the fork start method; running the chains serially")
        return False
    return True


class _ForkedChains:
    """Chains running in forked child processes, one per chain.

    A forked child starts with the parent's simulator in the base state, so each chain does the
    same arithmetic wherever it runs.
    """

    def __init__(self, chain: Callable[..., list], chains: list[range]):
        context = multiprocessing.get_context("fork")
        self.children = []
        for index, indices in enumerate(chains, start=1):
            receiver, sender = context.Pipe(duplex=False)
            process = context.Process(target=_chain_child, args=(chain, indices, sender),
                                      name=f"softgrasp-shake-chain-{index}", daemon=True)
            process.start()
            sender.close()
            self.children.append((process, receiver))

    def collect(self) -> tuple[list, float]:
        """Wait for every child: their (index, level, status, iterations) and CPU time [s]."""
        found, cpu = [], 0.0
        children, self.children = self.children, []
        for process, receiver in children:
            try:
                outcome, payload = receiver.recv()
            except EOFError:
                outcome, payload = "error", "the process died"
            finally:
                receiver.close()
                process.join()
            if outcome == "error":
                raise RuntimeError(f"shake chain {process.name} failed: {payload}")
            found.extend(payload[0])
            cpu += payload[1]
        return found, cpu

    def cancel(self) -> None:
        """Stop the children that are still running (failed pickup, error)."""
        for process, receiver in self.children:
            process.terminate()
            process.join()
            receiver.close()
        self.children = []


def _chain_child(chain: Callable[[range], list], indices: range, sender) -> None:
    """Body of a forked chain process: run the chain, send (outcome, payload) back."""
    from softgrasp._process import die_with_parent

    die_with_parent()  # a killed parent (or pool worker) takes its chains with it
    try:
        cpu = time.process_time()
        found = chain(indices, False)
        sender.send(("ok", (found, time.process_time() - cpu)))
    except BaseException as error:  # noqa: BLE001 - reported to the parent, which raises
        sender.send(("error", f"{type(error).__name__}: {error}"))
    finally:
        sender.close()


def run_shake(sim: Simulator, *, squeeze_force: float,
              max_acceleration: float = DEFAULT_MAX_ACCELERATION,
              resolution: float = DEFAULT_RESOLUTION, directions: ArrayLike | None = None,
              pickup: bool = True,
              progress: Callable[[int, float], None] | None = None,
              workers: int = 1) -> ShakeResult:
    """Pickup, then the quasi-static shake along every direction.

    Args:
        sim: Simulator holding the squeezed state (after :meth:`ProtocolSqueeze.run`).
        squeeze_force: Total squeeze force of the squeeze [N], held during pickup.
        max_acceleration: Cap [m/s^2].
        resolution: Bisection resolution [m/s^2].
        directions: Unit directions (k, 3) in the object frame; default the 16 Deserno ones.
        pickup: Run the pickup (platform removal under gravity) first; False shakes straight
            from the squeezed state, as DefGraspSim's gravity-free ``lin_acc`` mode.
        progress: Called with (direction index, failure acceleration) after each direction.
        workers: Processes for the direction chains (:data:`CHAINS` of them; forked, Linux
            only). The answers are the same for any number of workers.

    Returns:
        The shake result; a failed pickup records 0 for every direction (not an exception).
        Afterwards ``sim.state`` is the held base state (fingers locked, gravity off), or
        the squeezed state when there was no grasp to shake.
    """
    start = time.process_time()
    dirs = _unit_directions(directions)
    return _directional_test(sim, dirs, lambda d: (lambda a, state: -a * d),
                             squeeze_force=squeeze_force, pickup=pickup, cap=max_acceleration,
                             resolution=resolution, kind=KIND_LINEAR, start=start,
                             progress=progress, workers=workers)


def run_twist(sim: Simulator, *, squeeze_force: float,
              max_angular_acceleration: float = DEFAULT_MAX_ANGULAR_ACCELERATION,
              resolution: float = DEFAULT_ANGULAR_RESOLUTION,
              directions: ArrayLike | None = None, pickup: bool = True,
              progress: Callable[[int, float], None] | None = None,
              workers: int = 1) -> ShakeResult:
    """Pickup, then the quasi-static twist test ("angular instability") along every direction.

    The gripper's angular acceleration alpha about the axis along d through the grasp centre p
    (DefGraspSim re-centres the hand so that the point between the fingertips is on the twist
    axis) loads each vertex with the Euler force -m alpha d x (x - p), applied as a lagged load
    (fixed at the positions each level starts from; the Euler force is not conservative).

    Limitation: only the Euler term is modelled. DefGraspSim ramps alpha at 2500 rad/s^3, so at
    its 1250 rad/s^2 cap the angular velocity is 312 rad/s and the centrifugal load
    omega^2 r dominates; a quasi-static test has no angular velocity, so its failure levels
    measure the torque capacity of the grasp, not DefGraspSim's dynamic twist.

    The arguments are those of :func:`run_shake`, with the cap and resolution in rad/s^2.
    """
    start = time.process_time()
    dirs = _unit_directions(directions)
    centre = sim.scene.grasp.X_object_grasp @ np.array(
        [0.0, 0.0, sim.scene.gripper.geometry.standoff, 1.0])

    def load_along(d: NDArray[np.float64]) -> BodyLoad:
        return lambda alpha, state: -alpha * np.cross(d, state.positions - centre[:3])

    return _directional_test(sim, dirs, load_along, squeeze_force=squeeze_force, pickup=pickup,
                             cap=max_angular_acceleration, resolution=resolution,
                             kind=KIND_ANGULAR, start=start,
                             progress=progress, workers=workers)


def run_dynamic_shake(sim: Simulator, *, direction: ArrayLike, time_step: float = 2e-3,
                      jerk: float = 100.0, max_acceleration: float = DEFAULT_MAX_ACCELERATION
                      ) -> float:
    """DefGraspSim's ramp with inertia (implicit Euler) along one direction.

    The gripper acceleration ramps as a(t) = min(max_acceleration, jerk t); in the gripper frame
    the object feels -a(t) d. The fingers stay locked; the run stops when a finger has no
    contact left (DefGraspSim's failure rule) and returns the commanded acceleration then, or
    ``max_acceleration`` if the ramp reaches the cap. Friction is referenced to the previous
    time step (it acts on velocities), so the friction anchor is released; the state is
    restored afterwards.

    Args:
        sim: Simulator after :func:`run_shake`'s set-up (pickup done, gravity off), or after a
            pickup; its state is used as the start and restored afterwards.
        direction: Unit direction (3,), object frame.
        time_step: Implicit-Euler step [s].
        jerk: Ramp rate [m/s^3].
        max_acceleration: Cap [m/s^2].
    """
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    base, settings = sim.state, sim.settings
    sim.settings = dataclasses.replace(settings, time_step=time_step)
    sim.state = SimState(base.time, base.positions, np.zeros_like(base.positions), base.closing,
                         base.finger_offsets)
    locked = DisplacementDrive(base.closing)
    steps = int(math.ceil(max_acceleration / (jerk * time_step)))
    # The previous step is the friction reference: dynamic friction works on velocities.
    sim.release_friction_anchor()
    try:
        for k in range(1, steps + 1):
            a = min(max_acceleration, jerk * k * time_step)
            sim.set_body_acceleration(-a * d)
            try:
                sim.step(locked, step_index=k, time_increment=time_step)
            except SolverDivergedError:
                return a
            if not _both_fingers_touch(sim)[0]:
                return a
        return max_acceleration
    finally:
        sim.settings = settings
        sim.state = base


def simulate_grasp_test(mesh: TetMesh, material: Material, grasp: Grasp, *,
                        target_force: float | None = None, steps: int = 20,
                        settings: SolverSettings | None = None, gripper: Gripper | None = None,
                        shake: bool = True,
                        max_acceleration: float = DEFAULT_MAX_ACCELERATION,
                        resolution: float = DEFAULT_RESOLUTION,
                        callback=None, workers: int = 1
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
        workers: Processes for the shake's direction chains (see :func:`run_shake`).
    """
    sim = Simulator(Scene(mesh, material, grasp, Gripper() if gripper is None else gripper),
                    settings)
    protocol = ProtocolSqueeze(target_force=target_force, steps=steps)
    trajectory = protocol.run(sim, callback=callback)
    if not shake:
        return trajectory, None
    force = protocol.force_levels(sim)[-1]
    result = run_shake(sim, squeeze_force=force, max_acceleration=max_acceleration,
                       resolution=resolution, workers=workers)
    return trajectory, result

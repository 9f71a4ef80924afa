"""The ground-truth results of one grasp: the pickup and the shake (or twist) test.

Plain frozen values with no simulator behind them (numpy only), so that the simulator
(:mod:`softgrasp.sim.shake`) produces them, :mod:`softgrasp.io.ground_truth` reads and writes
them, and the experiments consume them, each from its own layer.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from softgrasp.errors import InvalidInputError

__all__ = ["FailureMode", "PickupReason", "PickupResult", "ShakeCriterion", "ShakeKind",
           "ShakeResult", "ShakeStatus", "is_censored"]


class ShakeStatus(StrEnum):
    """Outcome of one test direction (compares equal to its string value).

    ``"held"``, the name files written before censoring was recorded use for a direction that
    held at the cap, reads as :attr:`CENSORED`.
    """

    CENSORED = "censored"   # held at the cap: the failure level is above it (right-censored)
    FAILED = "failed"       # failure bracketed below the cap
    NO_GRASP = "no_grasp"   # pickup failed: nothing to shake, every direction records 0

    @classmethod
    def _missing_(cls, value: object) -> ShakeStatus | None:
        return cls.CENSORED if value == "held" else None


def is_censored(status: object) -> bool:
    """Whether a direction's status (a :class:`ShakeStatus` or its string; ``"held"`` in files
    written before censoring was recorded) means it held at the cap."""
    try:
        return ShakeStatus(str(status)) is ShakeStatus.CENSORED
    except ValueError:
        return False


class ShakeCriterion(StrEnum):
    """What counts as the failure of a direction (``docs/ground-truth.md#criteria``)."""

    SLIP_ONSET = "slip-onset"      # quasi-static: no equilibrium, a finger without contact or
    #                                a contact patch slid out (the onset of gross slip)
    CONTACT_LOSS = "contact-loss"  # DefGraspSim's: dynamic ramp until a finger has no contact


class FailureMode(StrEnum):
    """How the first level above a direction's answer failed."""

    NONE = ""                          # censored, or no grasp
    NO_EQUILIBRIUM = "no_equilibrium"  # the solve did not converge (the object slides away)
    CONTACT_LOST = "contact_lost"      # a finger has no contact left
    SLID_OUT = "slid_out"              # a contact patch slid across its pad
    DIVERGED = "diverged"              # a dynamic time step did not converge
    LAG_UNCONVERGED = "lag_unconverged"  # solved, but the friction lag did not converge


class ShakeKind(StrEnum):
    """Which directional test: linear acceleration (shake) or angular acceleration (twist)."""

    LINEAR = "linear"
    ANGULAR = "angular"


class PickupReason(StrEnum):
    """Why a pickup held or not."""

    OK = "ok"
    SETTLED = "settled"            # held where the object came to rest (e.g. after pivoting)
    DIVERGED = "diverged"          # no equilibrium
    LOST_CONTACT = "lost_contact"  # an equilibrium, but a finger has no contact left
    SKIPPED = "skipped"            # not run (the test started from the squeezed state)


@dataclass(frozen=True)
class PickupResult:
    """Outcome of removing the platform with the squeeze force held.

    Attributes:
        success: An equilibrium exists with both fingers in contact (next to the squeezed
            state, or where the object settled).
        reason: Why (:class:`PickupReason`).
        sag: Centre-of-mass displacement from the squeezed state [m] (NaN when diverged).
        contact_counts: Contacts on (left, right) after pickup.
        iterations: Newton iterations spent.
        message: The solver message when it failed.
    """

    success: bool
    reason: PickupReason
    sag: float
    contact_counts: tuple[int, int]
    iterations: int
    message: str = ""

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "reason", PickupReason(self.reason))
        except ValueError:
            raise InvalidInputError(
                f"PickupResult.reason must be one of {[r.value for r in PickupReason]}, got "
                f"{self.reason!r}") from None
        object.__setattr__(self, "contact_counts", tuple(int(c) for c in self.contact_counts))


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
        statuses: Per direction (:class:`ShakeStatus`).
        iterations: Newton iterations spent per direction, shape (k,).
        max_acceleration: The cap [m/s^2 or rad/s^2].
        resolution: Bisection resolution [m/s^2 or rad/s^2] (the absolute floor of the final
            bracket; see ``relative_resolution``).
        pickup: The pickup that preceded the test.
        cpu_time_s: CPU time of pickup + test [s], including forked processes.
        kind: :class:`ShakeKind` (linear: shake, angular: twist).
        criterion: :class:`ShakeCriterion` the levels were judged by.
        relative_resolution: The final bracket's width as a fraction of the level (0 in files
            written before it existed).
        levels: Levels solved per direction, shape (k,) (0 when not recorded).
        lag_unconverged: Per direction, how many levels solved but did not reach the friction
            lag tolerance in the allowed passes (counted as failures), shape (k,)
            (``docs/ground-truth.md#levels``).
        failure_modes: Per direction, how the first level above the answer failed
            (:class:`FailureMode`; empty when censored or not recorded).

    Raises:
        InvalidInputError: on mismatched shapes or an unknown status or kind.
    """

    directions: NDArray[np.float64]
    failure_accelerations: NDArray[np.float64]
    statuses: tuple[ShakeStatus, ...]
    iterations: NDArray[np.int64]
    max_acceleration: float
    resolution: float
    pickup: PickupResult
    cpu_time_s: float
    kind: ShakeKind = ShakeKind.LINEAR
    criterion: ShakeCriterion = ShakeCriterion.SLIP_ONSET
    relative_resolution: float = 0.0
    levels: NDArray[np.int64] | None = None
    lag_unconverged: NDArray[np.int64] | None = None
    failure_modes: tuple[FailureMode, ...] | None = None

    def __post_init__(self) -> None:
        directions = np.array(self.directions, dtype=float)
        levels = np.array(self.failure_accelerations, dtype=float)
        iterations = np.array(self.iterations, dtype=np.int64)
        count = len(levels)
        tried = np.zeros(count, np.int64) if self.levels is None else np.array(self.levels,
                                                                                np.int64)
        unconverged = (np.zeros(count, np.int64) if self.lag_unconverged is None
                       else np.array(self.lag_unconverged, np.int64))
        modes = (FailureMode.NONE,) * count if self.failure_modes is None else self.failure_modes
        if (directions.shape != (count, 3) or levels.shape != (count,)
                or iterations.shape != (count,) or len(self.statuses) != count
                or tried.shape != (count,) or unconverged.shape != (count,)
                or len(modes) != count):
            raise InvalidInputError(
                f"ShakeResult needs one direction (3,), level, status, iteration count, level "
                f"count, lag count and failure mode per direction, got directions "
                f"{directions.shape}, levels {levels.shape}, {len(self.statuses)} statuses, "
                f"iterations {iterations.shape}, level counts {tried.shape}, lag counts "
                f"{unconverged.shape} and {len(modes)} failure modes")
        try:
            statuses = tuple(ShakeStatus(s) for s in self.statuses)
            kind = ShakeKind(self.kind)
            criterion = ShakeCriterion(self.criterion)
            modes = tuple(FailureMode(m) for m in modes)
        except ValueError as error:
            raise InvalidInputError(f"ShakeResult: {error}") from None
        for name, values in (("directions", directions), ("failure_accelerations", levels),
                             ("iterations", iterations), ("levels", tried),
                             ("lag_unconverged", unconverged)):
            values.flags.writeable = False
            object.__setattr__(self, name, values)
        object.__setattr__(self, "statuses", statuses)
        object.__setattr__(self, "kind", kind)
        object.__setattr__(self, "criterion", criterion)
        object.__setattr__(self, "failure_modes", modes)
        object.__setattr__(self, "relative_resolution", float(self.relative_resolution))

    @property
    def mean(self) -> float:
        """Linear (angular) instability: the mean failure level over the directions."""
        return float(np.mean(self.failure_accelerations))

    @property
    def minimum(self) -> float:
        """Worst direction's failure level."""
        return float(np.min(self.failure_accelerations))

    @property
    def pickup_success(self) -> bool:
        """Whether the pickup held."""
        return self.pickup.success

    @property
    def censored(self) -> NDArray[np.bool_]:
        """Per direction, whether it held at the cap (its failure level is only known to be
        above the cap), shape (k,)."""
        return np.array([s == ShakeStatus.CENSORED for s in self.statuses], dtype=bool)

    @property
    def mean_censored(self) -> bool:
        """Whether :attr:`mean` is a lower bound (some direction is censored)."""
        return bool(self.censored.any())

    def as_dict(self) -> dict[str, float | int | bool | str]:
        """Flat JSON-able values with unit-suffixed names."""
        if self.kind == ShakeKind.LINEAR:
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
            "pickup_reason": str(self.pickup.reason),
            "pickup_sag_m": self.pickup.sag,
            f"{test}_newton_iterations": int(self.iterations.sum()),
            f"{test}_cpu_time_s": self.cpu_time_s,
            f"{test}_criterion": str(self.criterion),
            f"{test}_censored_count": int(self.censored.sum()),
            f"{mean_name}_censored": self.mean_censored,
            f"{test}_levels": int(np.asarray(self.levels).sum()),
            f"{test}_lag_unconverged": int(np.asarray(self.lag_unconverged).sum()),
        }
        for j, (level, status) in enumerate(zip(self.failure_accelerations, self.statuses,
                                                strict=True)):
            out[f"{value}_{j:02d}_{unit}"] = float(level)
            out[f"{test}_status_{j:02d}"] = str(status)
        return out


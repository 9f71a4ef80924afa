"""Solver settings of the quasi-static FEM + IPC grasp simulator (``solver-notes.md`` §6.3).

All lengths are in metres, forces in newtons, pressures in pascals.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from softgrasp.errors import InvalidConfigError

#: Barrier stiffness as a fraction of Young's modulus when ``barrier_stiffness`` is None.
BARRIER_STIFFNESS_PER_MODULUS = 0.1


@dataclass(frozen=True)
class SolverSettings:
    """Frozen numerical settings of one simulation.

    Attributes:
        dhat: Barrier activation distance d^ [m] (0.1-0.2 mm keeps the squeeze force within about
            2 % of the d^ -> 0 limit, ``solver-notes.md`` §3.2).
        barrier_stiffness: Barrier stiffness kappa [Pa]. With the physical barrier and area
            weighting kappa is a contact *pressure*: p = kappa phi(d / d^). None (the default)
            uses ``0.1 * E`` of the object (2e4 Pa for E = 2e5 Pa): the contact layer must stay
            much stiffer than the object (kappa / d^ >> E / L, ``solver-notes.md`` §7), so
            kappa scales with E.
        friction: Coulomb friction coefficient mu [-] for finger and platform contacts (0 turns
            friction off).
        eps_v: Friction smoothing displacement per load step [m] (static friction is elastic up
            to this slip).
        newton_tolerance: Converged when the Newton step satisfies |dq|_inf < this [m].
        max_newton_iterations: Newton iterations allowed per solve before
            :class:`~softgrasp.errors.SolverDivergedError`.
        max_step: Clamp of |dq|_inf before CCD [m] (an unbounded step crashes CCD).
        hessian_shift: Levenberg shift of the Hessian as a multiple of the lumped mass matrix
            [1/s^2] (regularises frictionless null modes; the gradient is not changed).
        finger_stiffness: Penalty stiffness k of displacement control 1/2 k (s - s*)^2 [N/m].
        friction_lag_passes: Normal-force lag updates per load step (>= 1).
        min_step_fraction: A CCD- or line-search step fraction below this counts as a step
            collapse (divergence).
        time_step: Implicit-Euler time step [s] for dynamic steps; None means quasi-static
            (no inertia).
        max_motion: If set, a Newton iterate that has moved an object vertex by more than this
            along any axis from the start of the solve [m] ends it with SolverDivergedError
            ("motion grows without bound"). The shake uses it to stop solves with no nearby
            equilibrium early; None (default) never stops on motion.
        linear_solver: Name passed to :func:`softgrasp.fem.linear_solver.make_linear_solver`.
        ipc_threads: Threads ipctk may use, process-wide (None leaves ipctk's default). The
            default 1 makes runs reproducible: with more TBB threads ipctk 1.6.1 occasionally
            adds or drops a near-zero-weight IMPROVED_MAX_APPROX pair between two builds at the
            same positions, and on 2 cores the CPU time is the same.

    Raises:
        InvalidConfigError: on a non-finite or out-of-range value (the message names it).
    """

    dhat: float = 2e-4
    barrier_stiffness: float | None = None
    friction: float = 0.8
    eps_v: float = 1e-5
    newton_tolerance: float = 1e-6
    max_newton_iterations: int = 100
    max_step: float = 0.01
    hessian_shift: float = 1e-6
    finger_stiffness: float = 1e8
    friction_lag_passes: int = 1
    min_step_fraction: float = 1e-10
    time_step: float | None = None
    max_motion: float | None = None
    linear_solver: str = "auto"
    ipc_threads: int | None = 1

    def __post_init__(self) -> None:
        positive = ("dhat", "eps_v", "newton_tolerance", "max_step", "finger_stiffness",
                    "min_step_fraction")
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise InvalidConfigError(f"SolverSettings.{name} must be finite and > 0, "
                                         f"got {value!r}")
        for name in ("barrier_stiffness", "time_step", "max_motion"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise InvalidConfigError(f"SolverSettings.{name} must be None or finite and > 0,"
                                         f" got {value!r}")
        if not (math.isfinite(self.friction) and self.friction >= 0):
            raise InvalidConfigError(f"SolverSettings.friction must be >= 0, got {self.friction}")
        if not (math.isfinite(self.hessian_shift) and self.hessian_shift >= 0):
            raise InvalidConfigError(
                f"SolverSettings.hessian_shift must be >= 0, got {self.hessian_shift}")
        for name in ("max_newton_iterations", "friction_lag_passes"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 1):
                raise InvalidConfigError(f"SolverSettings.{name} must be an int >= 1, "
                                         f"got {value!r}")
        if self.ipc_threads is not None and not (isinstance(self.ipc_threads, int)
                                                 and self.ipc_threads >= 1):
            raise InvalidConfigError(
                f"SolverSettings.ipc_threads must be None or an int >= 1, got {self.ipc_threads}")

    def resolved_barrier_stiffness(self, youngs_modulus: float) -> float:
        """Barrier stiffness kappa [Pa] for an object of Young's modulus [Pa]."""
        if self.barrier_stiffness is not None:
            return float(self.barrier_stiffness)
        return BARRIER_STIFFNESS_PER_MODULUS * float(youngs_modulus)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable dictionary of the fields."""
        return asdict(self)

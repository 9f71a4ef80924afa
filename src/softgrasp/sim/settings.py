"""Settings of the FEM + IPC grasp simulator, split by when they are read
(``docs/engine.md#settings``).

- :class:`ModelSettings` are read once, when a :class:`~softgrasp.sim.model.SimModel` is built
  (the contact layers, the energy's constants, the linear solver). Changing one means building a
  new model.
- :class:`SolveOptions` are read by every call of :func:`~softgrasp.sim.step.step` (the Newton
  loop, the friction lag, the time step), so a protocol may change them per solve.
- :class:`SolverSettings` is the flat union of both, kept for callers that configure everything
  in one place; :attr:`SolverSettings.model_settings` and :attr:`SolverSettings.solve_options`
  give the two parts.

All lengths are in metres, forces in newtons, pressures in pascals.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

from softgrasp.constants import FRICTION
from softgrasp.errors import InvalidConfigError

__all__ = ["BARRIER_STIFFNESS_PER_MODULUS", "ModelSettings", "SolveOptions", "SolverSettings"]

#: Barrier stiffness as a fraction of Young's modulus when ``barrier_stiffness`` is None.
BARRIER_STIFFNESS_PER_MODULUS = 0.1


def _positive(owner: str, name: str, value: Any) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise InvalidConfigError(f"{owner}.{name} must be finite and > 0, got {value!r}")


def _optional_positive(owner: str, name: str, value: Any) -> None:
    if value is not None and not (isinstance(value, int | float) and math.isfinite(value)
                                  and value > 0):
        raise InvalidConfigError(f"{owner}.{name} must be None or finite and > 0, got {value!r}")


def _count(owner: str, name: str, value: Any) -> None:
    if not (isinstance(value, int) and not isinstance(value, bool) and value >= 1):
        raise InvalidConfigError(f"{owner}.{name} must be an int >= 1, got {value!r}")


@dataclass(frozen=True)
class ModelSettings:
    """Build-time settings: read once by :class:`~softgrasp.sim.model.SimModel`.

    Attributes:
        dhat: Barrier activation distance d^ [m] (``docs/engine.md#contact``).
        barrier_stiffness: Barrier stiffness kappa [Pa]. With the physical barrier and area
            weighting kappa is a contact *pressure*: p = kappa phi(d / d^). None (the default)
            uses ``0.1 * E`` of the object (2e4 Pa for E = 2e5 Pa): the contact layer must stay
            much stiffer than the object (kappa / d^ >> E / L), so kappa scales with E.
        friction: Coulomb friction coefficient mu [-] for finger and platform contacts (0 turns
            friction off).
        eps_v: Friction smoothing displacement per load step [m] (static friction is elastic up
            to this slip).
        hessian_shift: Levenberg shift of the Hessian as a multiple of the lumped mass matrix
            [1/s^2] (regularises frictionless null modes; the gradient is not changed).
        finger_stiffness: Penalty stiffness k of displacement control 1/2 k (s - s*)^2 [N/m].
        linear_solver: Name passed to :func:`softgrasp.fem.linear_solver.make_linear_solver`.

    Raises:
        InvalidConfigError: on a non-finite or out-of-range value (the message names it).
    """

    dhat: float = 2e-4
    barrier_stiffness: float | None = None
    friction: float = FRICTION
    eps_v: float = 1e-5
    hessian_shift: float = 1e-6
    finger_stiffness: float = 1e8

    linear_solver: str = "auto"

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for name in ("dhat", "eps_v", "finger_stiffness"):
            _positive(owner, name, getattr(self, name))
        _optional_positive(owner, "barrier_stiffness", self.barrier_stiffness)
        for name in ("friction", "hessian_shift"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise InvalidConfigError(f"{owner}.{name} must be finite and >= 0, got "
                                         f"{value!r}")
        if not isinstance(self.linear_solver, str):
            raise InvalidConfigError(f"{owner}.linear_solver must be a solver name, got "
                                     f"{self.linear_solver!r}")

    def resolved_barrier_stiffness(self, youngs_modulus: float) -> float:
        """Barrier stiffness kappa [Pa] for an object of Young's modulus [Pa]."""
        if self.barrier_stiffness is not None:
            return float(self.barrier_stiffness)
        return BARRIER_STIFFNESS_PER_MODULUS * float(youngs_modulus)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable dictionary of the fields."""
        return asdict(self)


@dataclass(frozen=True)
class SolveOptions:
    """Per-solve options: read by every :func:`~softgrasp.sim.step.step` call.

    Attributes:
        newton_tolerance: Converged when the Newton step satisfies |dq|_inf < this [m].
        max_newton_iterations: Newton iterations allowed per solve (per friction lag pass)
            before :class:`~softgrasp.errors.SolverDivergedError`.
        max_step: Clamp of |dq|_inf before CCD [m] (an unbounded step crashes CCD).
        min_step_fraction: A CCD- or line-search step fraction below this counts as a step
            collapse (divergence).
        friction_lag_passes: Friction lag updates per step (>= 1): normal forces and tangent
            bases are re-linearised at the result of the previous pass.
        max_motion: If set, a Newton iterate that has moved an object vertex by more than this
            along any axis from the start of the solve [m] ends it with SolverDivergedError
            ("motion grows without bound"). The shake uses it to stop solves with no nearby
            equilibrium early; None (default) never stops on motion.
        time_step: Implicit-Euler time step [s]; None means quasi-static (no inertia).
        time_increment: What the step adds to the state's time [s]: None advances a
            quasi-static step by 1 (a load-step counter) and a dynamic one by ``time_step``. An
            explicit value must equal ``time_step`` when that is set.
        extrapolate: Start Newton from the previous force step's increment, scaled by the force
            increments (a linear predictor, kept only if it is collision free and lowers the
            energy). Needs a :class:`~softgrasp.sim.model.ForceDrive`.

    Raises:
        InvalidConfigError: on a non-finite or out-of-range value (the message names it).
    """

    newton_tolerance: float = 1e-6
    max_newton_iterations: int = 100
    max_step: float = 0.01
    min_step_fraction: float = 1e-10
    friction_lag_passes: int = 1
    max_motion: float | None = None
    time_step: float | None = None
    time_increment: float | None = None
    extrapolate: bool = False

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for name in ("newton_tolerance", "max_step", "min_step_fraction"):
            _positive(owner, name, getattr(self, name))
        for name in ("max_newton_iterations", "friction_lag_passes"):
            _count(owner, name, getattr(self, name))
        for name in ("max_motion", "time_step"):
            _optional_positive(owner, name, getattr(self, name))
        increment = self.time_increment
        if increment is not None:
            if not (isinstance(increment, int | float) and math.isfinite(increment)
                    and increment >= 0):
                raise InvalidConfigError(
                    f"{owner}.time_increment must be None or finite and >= 0, got {increment!r}")
            if self.time_step is not None and increment != self.time_step:
                raise InvalidConfigError(
                    f"{owner}.time_increment ({increment!r} s) must equal time_step "
                    f"({self.time_step!r} s) in a dynamic step; leave it None")
        if not isinstance(self.extrapolate, bool):
            raise InvalidConfigError(f"{owner}.extrapolate must be a bool, got "
                                     f"{self.extrapolate!r}")

    @property
    def resolved_time_increment(self) -> float:
        """What a step adds to the state's time [s] (see ``time_increment``)."""
        if self.time_increment is not None:
            return float(self.time_increment)
        return 1.0 if self.time_step is None else float(self.time_step)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable dictionary of the fields."""
        return asdict(self)


_MODEL_FIELDS = tuple(f.name for f in fields(ModelSettings))
_SOLVE_FIELDS = tuple(f.name for f in fields(SolveOptions) if f.name not in
                      ("time_increment", "extrapolate"))


@dataclass(frozen=True)
class SolverSettings:
    """Every build-time setting and the default per-solve options in one frozen value.

    The fields are those of :class:`ModelSettings` and :class:`SolveOptions` (without the
    per-step ``time_increment`` and ``extrapolate``); see there for their meaning.
    :class:`~softgrasp.sim.simulator.Simulator` takes one; the value-based API takes the two
    parts (:attr:`model_settings`, :attr:`solve_options`).

    Raises:
        InvalidConfigError: on a non-finite or out-of-range value (the message names it).
    """

    dhat: float = 2e-4
    barrier_stiffness: float | None = None
    friction: float = FRICTION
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

    def __post_init__(self) -> None:
        # Validate through the parts, but name this class in the message.
        for part, names in ((ModelSettings, _MODEL_FIELDS), (SolveOptions, _SOLVE_FIELDS)):
            try:
                part(**{name: getattr(self, name) for name in names})
            except InvalidConfigError as error:
                raise InvalidConfigError(str(error).replace(part.__name__, "SolverSettings")
                                         ) from None

    @classmethod
    def combine(cls, model_settings: ModelSettings, solve_options: SolveOptions
                ) -> SolverSettings:
        """The flat settings of a model's build-time settings and a solve's options."""
        values = {name: getattr(model_settings, name) for name in _MODEL_FIELDS}
        values.update({name: getattr(solve_options, name) for name in _SOLVE_FIELDS})
        return cls(**values)

    @property
    def model_settings(self) -> ModelSettings:
        """The build-time part."""
        return ModelSettings(**{name: getattr(self, name) for name in _MODEL_FIELDS})

    @property
    def solve_options(self) -> SolveOptions:
        """The per-solve part."""
        return SolveOptions(**{name: getattr(self, name) for name in _SOLVE_FIELDS})

    def resolved_barrier_stiffness(self, youngs_modulus: float) -> float:
        """Barrier stiffness kappa [Pa] for an object of Young's modulus [Pa]."""
        return self.model_settings.resolved_barrier_stiffness(youngs_modulus)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable dictionary of the fields."""
        return asdict(self)

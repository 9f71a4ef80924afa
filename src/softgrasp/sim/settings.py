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
from enum import StrEnum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from softgrasp.constants import FRICTION, GRAVITY
from softgrasp.errors import InvalidConfigError

REFERENCE_GRAVITY = GRAVITY
"""|g| of the reference pressure [m/s^2] (whatever the scene's gravity)."""

__all__ = ["APPROACH_PRESSURE_FRACTION", "BARRIER_COMPLIANCE_RATIO", "DHAT_PER_EDGE",
           "LAG_RELAXATION_FLOOR", "RESIDUAL_TOLERANCE", "ContactParameters", "LagUpdate",
           "ModelSettings", "SolveOptions", "SolverSettings", "barrier_pressure"]

# The contact layer's rule (docs/engine.md#barrier-rule).
DHAT_PER_EDGE = 0.05
"""Default d^ as a fraction of the object's median surface edge length h."""
BARRIER_COMPLIANCE_RATIO = 0.02
"""Default kappa makes the barrier's normal compliance this fraction of the object's (an element
of size h, modulus E) at the reference pressure."""
APPROACH_PRESSURE_FRACTION = 0.1
"""The fingers (and the platform) start at the gap where the barrier pressure is this fraction
of the reference pressure."""
MIN_BARRIER_STIFFNESS_PER_PRESSURE = 10.0
"""kappa is at least this many reference pressures (only very soft objects, E < ~3 kPa, reach
it), so the reference pressure stays in the barrier's near-onset regime."""

#: Default relative force residual of a converged solve (``docs/engine.md#convergence-rule``).
RESIDUAL_TOLERANCE = 1e-4


class LagUpdate(StrEnum):
    """How a friction lag pass picks the positions the next pass is lagged at
    (``docs/engine.md#friction``)."""

    FIXED = "fixed"
    """p_k+1 = p_k + w (x_k - p_k) with the fixed relaxation w."""
    AITKEN = "aitken"
    """The same update with w chosen per pass from the last two lag residuals r = x - p
    (Irons-Tuck, Aitken's delta-squared for vectors), starting at the given relaxation."""


LAG_RELAXATION_FLOOR = 0.05
"""Smallest relaxation :attr:`LagUpdate.AITKEN` picks (it never picks more than 1)."""


def _positive(owner: str, name: str, value: Any) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise InvalidConfigError(f"{owner}.{name} must be finite and > 0, got {value!r}")


def _optional_positive(owner: str, name: str, value: Any) -> None:
    if value is not None and not (isinstance(value, int | float) and math.isfinite(value)
                                  and value > 0):
        raise InvalidConfigError(f"{owner}.{name} must be None or finite and > 0, got {value!r}")


def _lag_convergence(owner: str, tolerance: Any, relaxation: Any) -> None:
    if tolerance is not None and not (isinstance(tolerance, int | float)
                                      and not isinstance(tolerance, bool) and 0 < tolerance < 1):
        raise InvalidConfigError(f"{owner}.friction_lag_tolerance must be None or in (0, 1), "
                                 f"got {tolerance!r}")
    if not (isinstance(relaxation, int | float) and not isinstance(relaxation, bool)
            and 0 < relaxation <= 1):
        raise InvalidConfigError(f"{owner}.friction_lag_relaxation must be in (0, 1], got "
                                 f"{relaxation!r}")


def _count(owner: str, name: str, value: Any) -> None:
    if not (isinstance(value, int) and not isinstance(value, bool) and value >= 1):
        raise InvalidConfigError(f"{owner}.{name} must be an int >= 1, got {value!r}")


def barrier_pressure(gap: float | NDArray[np.float64], dhat: float, barrier_stiffness: float
                     ) -> float | NDArray[np.float64]:
    """Contact pressure [Pa] of ipctk's area-weighted physical barrier at ``gap`` [m].

    With x = gap / d^: p = 2 kappa x (2 (x^2 - 1) ln(x^2) + (x^2 - 1)^2 / x^2) for 0 < x < 1 and
    0 beyond; near the onset p = 24 kappa (1 - x)^2 (``docs/engine.md#barrier-rule``).
    """
    x = np.clip(np.asarray(gap, dtype=float) / dhat, 1e-300, 1.0)
    y = x * x
    p = 2.0 * barrier_stiffness * x * (2.0 * (y - 1.0) * np.log(y) + (y - 1.0) ** 2 / y)
    return p if p.ndim else float(p)


@dataclass(frozen=True)
class ContactParameters:
    """The contact layer of one model, resolved from :class:`ModelSettings` and the object
    (``docs/engine.md#barrier-rule``).

    Attributes:
        dhat: Barrier activation distance d^ [m].
        barrier_stiffness: kappa [Pa].
        reference_pressure: p_ref = rho g V^(1/3), the object's weight over its cross-section
            [Pa]: the lowest mean contact pressure the rule is designed for.
        approach_gap: Where the fingers stop on their approach, and the platform's default gap
            below the object [m]: the barrier pressure there is
            ``APPROACH_PRESSURE_FRACTION`` p_ref. A finger at d^ touches with zero force; the
            closing DOF s counts from there.
        edge_length: The object's median surface edge length h [m].
    """

    dhat: float
    barrier_stiffness: float
    reference_pressure: float
    approach_gap: float
    edge_length: float

    def pressure(self, gap: float) -> float:
        """Barrier pressure [Pa] at a gap [m] (:func:`barrier_pressure`)."""
        return float(barrier_pressure(gap, self.dhat, self.barrier_stiffness))

    def compliance_ratio(self, pressure: float, youngs_modulus: float) -> float:
        """Normal compliance of the barrier layer over that of an element of size h at
        ``pressure`` [Pa]: d^ E / (2 h sqrt(24 kappa p)) (near the onset)."""
        return (self.dhat * youngs_modulus
                / (2.0 * self.edge_length * math.sqrt(24.0 * self.barrier_stiffness * pressure)))


@dataclass(frozen=True)
class ModelSettings:
    """Build-time settings: read once by :class:`~softgrasp.sim.model.SimModel`.

    Attributes:
        dhat: Barrier activation distance d^ [m]; None (the default) takes ``DHAT_PER_EDGE``
            times the object's median surface edge length (``docs/engine.md#barrier-rule``).
        barrier_stiffness: Barrier stiffness kappa [Pa]. With the physical barrier and area
            weighting kappa is a contact *pressure* (:func:`barrier_pressure`). None (the
            default) takes the rule of ``docs/engine.md#barrier-rule``: the barrier's compliance
            is ``BARRIER_COMPLIANCE_RATIO`` of the object's at the reference pressure,
            kappa = (d^ E / (2 h c))^2 / (24 p_ref).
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

    dhat: float | None = None
    barrier_stiffness: float | None = None
    friction: float = FRICTION
    eps_v: float = 1e-5
    hessian_shift: float = 1e-6
    finger_stiffness: float = 1e8

    linear_solver: str = "auto"

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for name in ("eps_v", "finger_stiffness"):
            _positive(owner, name, getattr(self, name))
        for name in ("dhat", "barrier_stiffness"):
            _optional_positive(owner, name, getattr(self, name))
        for name in ("friction", "hessian_shift"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise InvalidConfigError(f"{owner}.{name} must be finite and >= 0, got "
                                         f"{value!r}")
        if not isinstance(self.linear_solver, str):
            raise InvalidConfigError(f"{owner}.linear_solver must be a solver name, got "
                                     f"{self.linear_solver!r}")

    def resolve_contact(self, *, edge_length: float, youngs_modulus: float, density: float,
                        volume: float) -> ContactParameters:
        """The contact layer for an object (``docs/engine.md#barrier-rule``).

        Args:
            edge_length: The object's median surface edge length h [m].
            youngs_modulus: E [Pa].
            density: rho [kg/m^3].
            volume: V [m^3].

        Raises:
            InvalidConfigError: a non-positive object size, modulus or density.
        """
        for name, value in (("edge length", edge_length), ("Young's modulus", youngs_modulus),
                            ("density", density), ("volume", volume)):
            if not (math.isfinite(value) and value > 0):
                raise InvalidConfigError(f"the contact rule needs a finite {name} > 0, got "
                                         f"{value!r}")
        h, e = float(edge_length), float(youngs_modulus)
        p_ref = float(density) * REFERENCE_GRAVITY * float(volume) ** (1.0 / 3.0)
        dhat = DHAT_PER_EDGE * h if self.dhat is None else float(self.dhat)
        kappa = self.barrier_stiffness
        if kappa is None:
            kappa = max((dhat * e / (2.0 * h * BARRIER_COMPLIANCE_RATIO)) ** 2 / (24.0 * p_ref),
                        MIN_BARRIER_STIFFNESS_PER_PRESSURE * p_ref)
        # The gap of the approach pressure: p(x) falls monotonically to 0 at x = 1; start from
        # the near-onset root of p = 24 kappa (1 - x)^2 and bisect the exact law.
        target = APPROACH_PRESSURE_FRACTION * p_ref
        lower, upper = 0.5, 1.0
        for _ in range(80):
            middle = 0.5 * (lower + upper)
            if barrier_pressure(middle * dhat, dhat, kappa) > target:
                lower = middle
            else:
                upper = middle
        return ContactParameters(dhat, float(kappa), p_ref, dhat * 0.5 * (lower + upper), h)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable dictionary of the fields."""
        return asdict(self)


@dataclass(frozen=True)
class SolveOptions:
    """Per-solve options: read by every :func:`~softgrasp.sim.step.step` call.

    Attributes:
        residual_tolerance: Converged when the total unbalanced force is at most this fraction
            of the load scale [-] (``docs/engine.md#convergence-rule``): the one convergence
            rule of every solve.
        max_newton_iterations: Newton iterations allowed per solve (per friction lag pass)
            before :class:`~softgrasp.errors.SolverDivergedError`.
        max_step: Clamp of |dq|_inf before CCD [m] (an unbounded step crashes CCD).
        min_step_fraction: A CCD- or line-search step fraction below this counts as a step
            collapse (divergence).
        friction_lag_passes: Friction lag passes per step (>= 1): normal forces and tangent
            bases are re-linearised at the result of the previous pass. Without
            ``friction_lag_tolerance`` exactly this many passes run; with it, at most this many.
        friction_lag_tolerance: None (the default) runs ``friction_lag_passes`` passes. A value
            in (0, 1) iterates the lag to convergence (``docs/engine.md#friction``): passes run
            until the contact normal forces at a pass's result differ from those it was lagged
            at by at most this fraction (sum over the object surface vertices of the change of
            each vertex's normal force vector, over the sum of their magnitudes; it measures the
            normal forces and the tangent bases together), at most ``friction_lag_passes``;
            the step reports whether it converged (``StepResult.lag_converged``).
        friction_lag_relaxation: Under-relaxation w in (0, 1] of the lag update: pass k + 1 is
            lagged at p_k + w (x_k - p_k) (p_k the lag of pass k, x_k its result). 1 (the
            default) lags at the result; about 0.5 damps the period-2 oscillation of the normal
            forces that plain re-lagging can fall into near the friction limit. With
            ``friction_lag_update`` AITKEN, the relaxation of the second pass.
        friction_lag_update: :class:`LagUpdate`: FIXED (the default) relaxes every pass by
            ``friction_lag_relaxation``; AITKEN picks each pass's relaxation from the last two
            lag residuals r_k = x_k - p_k: w_k = -w_k-1 r_k-1 . (r_k - r_k-1) / |r_k - r_k-1|^2,
            clipped to [:data:`LAG_RELAXATION_FLOOR`, 1]. A lag that converges fast unrelaxed
            keeps w = 1 and one that falls into a period-2 oscillation gets w = 1/2, without
            having to know which in advance (``docs/engine.md#friction``).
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
        max_patch_slip: If set (with a friction anchor), a Newton iterate at which a finger's
            contact patch has slid in the pad plane by more than this since the anchor [m]
            ends the solve with SolverDivergedError ("the contact patch slides without
            bound"): the slide of :meth:`~softgrasp.sim.model.SimModel.patch_slip`, weighted
            by the normal forces the pass is lagged at. The shake sets it to a multiple of its
            slide-out limit to stop levels that run away early
            (``docs/ground-truth.md#levels``); None (default) never stops on it.

    Raises:
        InvalidConfigError: on a non-finite or out-of-range value (the message names it).
    """

    residual_tolerance: float = RESIDUAL_TOLERANCE
    max_newton_iterations: int = 100
    max_step: float = 0.01
    min_step_fraction: float = 1e-10
    friction_lag_passes: int = 1
    friction_lag_tolerance: float | None = None
    friction_lag_relaxation: float = 1.0
    friction_lag_update: LagUpdate = LagUpdate.FIXED
    max_motion: float | None = None
    time_step: float | None = None
    time_increment: float | None = None
    extrapolate: bool = False
    max_patch_slip: float | None = None

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for name in ("residual_tolerance", "max_step", "min_step_fraction"):
            _positive(owner, name, getattr(self, name))
        for name in ("max_newton_iterations", "friction_lag_passes"):
            _count(owner, name, getattr(self, name))
        for name in ("max_motion", "time_step", "max_patch_slip"):
            _optional_positive(owner, name, getattr(self, name))
        _lag_convergence(owner, self.friction_lag_tolerance, self.friction_lag_relaxation)
        if not isinstance(self.friction_lag_update, LagUpdate):
            try:
                object.__setattr__(self, "friction_lag_update",
                                   LagUpdate(self.friction_lag_update))
            except ValueError:
                raise InvalidConfigError(
                    f"{owner}.friction_lag_update must be one of "
                    f"{[update.value for update in LagUpdate]}, got "
                    f"{self.friction_lag_update!r}") from None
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
                      ("time_increment", "extrapolate", "max_patch_slip",
                       "friction_lag_update"))


@dataclass(frozen=True)
class SolverSettings:
    """Every build-time setting and the default per-solve options in one frozen value.

    The fields are those of :class:`ModelSettings` and :class:`SolveOptions` (without the
    per-step ``time_increment``, ``extrapolate`` and ``max_patch_slip``, and the protocols'
    ``friction_lag_update``); see there for their
    meaning.
    :class:`~softgrasp.sim.simulator.Simulator` takes one; the value-based API takes the two
    parts (:attr:`model_settings`, :attr:`solve_options`).

    Raises:
        InvalidConfigError: on a non-finite or out-of-range value (the message names it).
    """

    dhat: float | None = None
    barrier_stiffness: float | None = None
    friction: float = FRICTION
    eps_v: float = 1e-5
    residual_tolerance: float = RESIDUAL_TOLERANCE
    max_newton_iterations: int = 100
    max_step: float = 0.01
    hessian_shift: float = 1e-6
    finger_stiffness: float = 1e8
    friction_lag_passes: int = 1
    min_step_fraction: float = 1e-10
    time_step: float | None = None
    max_motion: float | None = None
    linear_solver: str = "auto"
    friction_lag_tolerance: float | None = None
    friction_lag_relaxation: float = 1.0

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

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable dictionary of the fields."""
        return asdict(self)

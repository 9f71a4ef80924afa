"""Experiment configuration: TOML in, a frozen dataclass that rejects unknown keys, JSON out."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import tomllib
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from softgrasp.errors import InvalidConfigError


@dataclass(frozen=True)
class MaterialConfig:
    """Object material (the paper's values by default)."""

    youngs_modulus: float = 2e5
    poisson_ratio: float = 0.3
    density: float = 1000.0


@dataclass(frozen=True)
class SqueezeConfig:
    """Squeeze protocol.

    Attributes:
        target_force: Total squeeze force [N] (sum over both fingers), or None for DefGraspSim's
            F* = (1 + log10(E)/10) m g / mu.
        steps: Force-controlled load steps up to the target.
        force_levels: Explicit total-force levels [N] (overrides target_force and steps), e.g. a
            sweep 1..20 N.
    """

    target_force: float | None = None
    steps: int = 20
    force_levels: tuple[float, ...] = ()


@dataclass(frozen=True)
class MetricsConfig:
    """Metric options (``docs/metrics.md``).

    Attributes:
        friction: mu.
        edge_count: Friction-cone edges K.
        budget: Budget of the plain metric columns: BF (default, mesh-converged), B1 (the
            paper), B0, B2 or BN; B1's columns are always written too.
        reference: Torque reference point.
        include_b3: Also Q_sec / Q_dir with the L-infinity budget B3 (LPs, slow).
    """

    friction: float = 0.8
    edge_count: int = 8
    budget: str = "BF"
    reference: str = "contacts"
    include_b3: bool = True


@dataclass(frozen=True)
class ShakeConfig:
    """Quasi-static shake ground truth."""

    enabled: bool = True
    resolution: float = 0.5
    max_acceleration: float = 50.0


@dataclass(frozen=True)
class AnalysisConfig:
    """Monotonicity analysis (``docs/metrics.md#monotonicity``); the values are stated with results.

    Attributes:
        bootstrap: Bootstrap resamples of the Spearman / Kendall intervals.
        confidence: Level of those intervals.
        seed: Seed of the bootstrap.
        window: Moving-mean window of Mon (1 = no smoothing).
        gs_ties: P2 handling of equal ground truth: ``"average"`` or ``"id"``.
        p1_key: P1 sort key: ``"force"`` (total squeeze force) or ``"time"`` (load step).
        plateau_fraction: Force sweeps: the plateau starts at the first force from which the
            curve stays within ``1 - plateau_fraction`` (relative) of its final value (for at
            least three levels).
    """

    bootstrap: int = 1000
    confidence: float = 0.95
    seed: int = 0
    window: int = 1
    gs_ties: str = "average"
    p1_key: str = "force"
    plateau_fraction: float = 0.95


@dataclass(frozen=True)
class SweepConfig:
    """Force sweep (the paper's Fig. 7): the object and grasps drawn one curve each.

    Attributes:
        object: Object of the per-grasp figure ("" = the first object).
        grasps: Grasp indices on that object (empty = the first three that succeeded).
    """

    object: str = ""
    grasps: tuple[int, ...] = ()


@dataclass(frozen=True)
class TimingConfig:
    """Timing (the paper's Table II): grasps per resolution of each object.

    Attributes:
        resolutions: Mesh resolutions to time (~400, 1500, 3000, 5500 vertices).
        grasps_per_resolution: Grasps timed per object and resolution (median reported).
    """

    resolutions: tuple[str, ...] = ("coarse", "medium", "fine", "timing")
    grasps_per_resolution: int = 2


@dataclass(frozen=True)
class PlanConfig:
    """Grasp planning.

    Attributes:
        metric: Ranking metric (:data:`PLAN_METRICS`): ``"gravity"`` (Q_sec of the configured
            budget, uncapped; default), ``"gravity_b1"`` (the paper's Q_sec), ``"gravity_b3"``,
            ``"epsilon"`` or ``"volume"``.
        top: Grasps exported.
        quality: Quality [N] whose smallest reaching grip force is reported (None: skip).
        max_stress: Rank only grasps whose peak von Mises stress at the target force is at most
            this [Pa] (None: no limit).
        max_deformation: Rank only grasps whose largest deformation (rigid motion removed) at
            the target force is at most this [m] (None: no limit).
        pickup: Lift each of the ``top`` grasps in simulation (squeeze, then the pickup under
            gravity) and report whether it holds.
        grasps: A grasp file (``softgrasp sample``'s ``.h5`` or ``.json``, poses in the mesh's
            object frame) to score instead of sampling ("" = sample ``grasps_per_object``).
        rolls: Rolls per contact pair when sampling (distinct pairs come first).
    """

    metric: str = "gravity"
    top: int = 10
    quality: float | None = None
    max_stress: float | None = None
    max_deformation: float | None = None
    pickup: bool = True
    grasps: str = ""
    rolls: int = 4


@dataclass(frozen=True)
class PlanningConfig:
    """The paper's real-world experiment, in simulation (``softgrasp run planning``).

    Attributes:
        top: Grasps chosen per object by each metric (k); every candidate is executed
            (pickup + shake), so the choice is made in the analysis.
        metrics: The metrics that choose (keys of :data:`PLAN_METRICS`); a random choice of
            ``top`` grasps per object is always the baseline.
        shake_levels: Accelerations [m/s^2] of the shake success tests: a grasp passes at level
            a when its pickup held and its linear instability (mean failure acceleration over
            the 16 directions) is at least a.
    """

    top: int = 10
    metrics: tuple[str, ...] = ("epsilon", "volume", "gravity", "gravity_b3")
    shake_levels: tuple[float, ...] = (2.5, 5.0, 10.0)


@dataclass(frozen=True)
class ExperimentConfig:
    """One experiment, resolved.

    Attributes:
        name: Experiment kind: ``monotonicity``, ``force_sweep``, ``timing``, ``plan`` or
            ``planning``.
        objects: Built-in object names (empty = all ten).
        resolution: Mesh resolution of the built-in objects.
        grasps_per_object: Grasp candidates sampled per object.
        seed: Seed of the grasp sampler (one stream per object).
        workers: Worker processes (0 = one per core).
        mesh: A tet mesh file to use instead of built-in objects ("" = built-in objects).
        save_trajectories: Write each grasp's trajectory to ``trajectories/<task>.h5``.
    """

    name: str = "monotonicity"
    objects: tuple[str, ...] = ()
    resolution: str = "coarse"
    grasps_per_object: int = 60
    seed: int = 0
    workers: int = 0
    mesh: str = ""
    save_trajectories: bool = True
    material: MaterialConfig = field(default_factory=MaterialConfig)
    squeeze: SqueezeConfig = field(default_factory=SqueezeConfig)
    metrics: MetricsConfig = field(default_factory=MetricsConfig)
    shake: ShakeConfig = field(default_factory=ShakeConfig)
    analysis: AnalysisConfig = field(default_factory=AnalysisConfig)
    sweep: SweepConfig = field(default_factory=SweepConfig)
    timing: TimingConfig = field(default_factory=TimingConfig)
    plan: PlanConfig = field(default_factory=PlanConfig)
    planning: PlanningConfig = field(default_factory=PlanningConfig)

    def __post_init__(self) -> None:
        if self.grasps_per_object < 1:
            raise InvalidConfigError(
                f"grasps_per_object must be >= 1, got {self.grasps_per_object}")
        if self.workers < 0:
            raise InvalidConfigError(f"workers must be >= 0, got {self.workers}")
        if self.squeeze.steps < 1:
            raise InvalidConfigError(f"squeeze.steps must be >= 1, got {self.squeeze.steps}")
        if self.squeeze.target_force is not None and not self.squeeze.target_force > 0:
            raise InvalidConfigError(
                f"squeeze.target_force must be > 0 N or absent, got {self.squeeze.target_force}")
        if any(not f > 0 for f in self.squeeze.force_levels):
            raise InvalidConfigError("squeeze.force_levels must all be > 0 N")
        if not self.shake.resolution > 0 or not self.shake.max_acceleration > 0:
            raise InvalidConfigError("shake.resolution and shake.max_acceleration must be > 0")
        if self.name not in EXPERIMENTS:
            raise InvalidConfigError(f"name must be one of {EXPERIMENTS}, got {self.name!r}")
        if self.metrics.budget not in METRIC_BUDGETS:
            raise InvalidConfigError(f"metrics.budget must be one of {METRIC_BUDGETS} (B3 is "
                                     f"include_b3), got {self.metrics.budget!r}")
        if self.analysis.gs_ties not in ("average", "id"):
            raise InvalidConfigError("analysis.gs_ties must be 'average' or 'id'")
        if self.analysis.p1_key not in ("force", "time"):
            raise InvalidConfigError("analysis.p1_key must be 'force' or 'time'")
        if self.analysis.bootstrap < 0 or not 0 < self.analysis.confidence < 1:
            raise InvalidConfigError("analysis.bootstrap must be >= 0 and confidence in (0, 1)")
        if not 0 < self.analysis.plateau_fraction <= 1:
            raise InvalidConfigError("analysis.plateau_fraction must be in (0, 1]")
        if self.plan.metric not in PLAN_METRICS:
            raise InvalidConfigError(f"plan.metric must be one of {tuple(PLAN_METRICS)}, got "
                                     f"{self.plan.metric!r}")
        if self.plan.rolls < 1:
            raise InvalidConfigError(f"plan.rolls must be >= 1, got {self.plan.rolls}")
        if self.plan.top < 1 or self.timing.grasps_per_resolution < 1:
            raise InvalidConfigError("plan.top and timing.grasps_per_resolution must be >= 1")
        unknown = sorted(set(self.planning.metrics) - set(PLAN_METRICS))
        if unknown or not self.planning.metrics:
            raise InvalidConfigError(f"planning.metrics must name metrics from "
                                     f"{tuple(PLAN_METRICS)}, got {list(self.planning.metrics)}")
        if self.planning.top < 1:
            raise InvalidConfigError(f"planning.top must be >= 1, got {self.planning.top}")
        if any(not (math.isfinite(a) and a > 0) for a in self.planning.shake_levels):
            raise InvalidConfigError("planning.shake_levels must be accelerations > 0 m/s^2, "
                                     f"got {list(self.planning.shake_levels)}")
        for name in ("max_stress", "max_deformation"):
            limit = getattr(self.plan, name)
            if limit is not None and not (math.isfinite(limit) and limit > 0):
                raise InvalidConfigError(f"plan.{name} must be a number > 0 (SI units: Pa, m) "
                                         f"or absent, got {limit}")

    @property
    def worker_count(self) -> int:
        """Worker processes to use."""
        return self.workers or (os.cpu_count() or 1)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (JSON-serialisable) of every resolved value."""
        return dataclasses.asdict(self)

    def with_overrides(self, **changes: Any) -> ExperimentConfig:
        """A copy with top-level fields replaced (used by CLI flags)."""
        return dataclasses.replace(self, **{k: v for k, v in changes.items() if v is not None})


EXPERIMENTS = ("monotonicity", "force_sweep", "timing", "plan", "planning")
"""Experiment kinds (``name``)."""

METRIC_BUDGETS = ("BF", "B1", "B0", "B2", "BN")
"""Budgets ``metrics.budget`` may name (``docs/metrics.md#budgets``)."""

PLAN_METRICS = {  # ranking metric -> (metric, budget (None: metrics.budget), uncapped)
    "gravity": ("q_sec", None, True), "gravity_b1": ("q_sec", "B1", False),
    "gravity_b3": ("q_sec", "B3", False), "epsilon": ("epsilon", None, False),
    "volume": ("volume", None, False)}
"""Ranking metrics of ``plan``: ``gravity`` is Q_sec of the configured budget without the weight
cap (it keeps ranking grasps that hold more than their weight), ``gravity_b1`` the paper's
Q_sec (B1), ``gravity_b3`` Q_sec with B3 (needs include_b3)."""


def _build(cls: type, data: dict[str, Any], where: str) -> Any:
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise InvalidConfigError(
            f"unknown key(s) {unknown} in {where or 'the top level'}; known: {sorted(names)}")
    values = {}
    for name, value in data.items():
        hint = hints[name]
        key = f"{where}.{name}" if where else name
        if dataclasses.is_dataclass(hint):
            if not isinstance(value, dict):
                raise InvalidConfigError(f"[{key}] must be a table, got {value!r}")
            values[name] = _build(hint, value, key)
        else:
            values[name] = _coerce(hint, value, key)
    return cls(**values)


def _coerce(hint: Any, value: Any, key: str) -> Any:
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        (inner,) = [a for a in args if a is not type(None)]
        return _coerce(inner, value, key)
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise InvalidConfigError(f"{key} must be a list, got {value!r}")
        return tuple(_coerce(args[0], v, f"{key}[]") for v in value)
    if hint is float and isinstance(value, int | float) and not isinstance(value, bool):
        return float(value)
    if isinstance(value, hint) and not (hint is int and isinstance(value, bool)):
        return value
    raise InvalidConfigError(f"{key} must be of type {hint.__name__}, got {value!r}")


def config_from_dict(data: dict[str, Any]) -> ExperimentConfig:
    """Build a config from nested dicts; unknown keys and wrong types raise InvalidConfigError."""
    return _build(ExperimentConfig, dict(data), "")


def load_config(path: str | os.PathLike) -> ExperimentConfig:
    """Read a TOML experiment configuration."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError as error:
        raise InvalidConfigError(f"no configuration file at {path}") from error
    except tomllib.TOMLDecodeError as error:
        raise InvalidConfigError(f"{path} is not valid TOML: {error}") from error
    return config_from_dict(data)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise InvalidConfigError(f"cannot write {value!r} as TOML")


def config_toml(config: ExperimentConfig) -> str:
    """The resolved configuration as TOML that :func:`load_config` reads back (None is omitted)."""
    data = config.to_dict()
    lines = [f"{k} = {_toml_value(v)}" for k, v in data.items()
             if not isinstance(v, dict) and v is not None]
    for key, table in data.items():
        if isinstance(table, dict):
            lines.append(f"\n[{key}]")
            lines.extend(f"{k} = {_toml_value(v)}" for k, v in table.items() if v is not None)
    return "\n".join(lines) + "\n"


def config_json(config: ExperimentConfig) -> str:
    """The resolved configuration as indented JSON."""
    return json.dumps(config.to_dict(), indent=2, sort_keys=True)

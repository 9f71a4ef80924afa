"""Experiment configuration: TOML in, a frozen dataclass that rejects unknown keys, JSON out.

Every value is checked when the configuration is built (types, finite numbers, ranges, counts,
known names), so a typo is an error before a run directory exists. The sections split into the
simulation part (what each grasp task computes: objects, seeds, material, squeeze, metrics,
shake, timing) and the analysis part (:data:`ANALYSIS_SECTIONS`: tables, figures, ranking);
a run directory is resumed whenever the simulation part matches
(:meth:`ExperimentConfig.simulation_dict`), so changing an analysis setting re-analyses the
finished grasps instead of simulating them again.
"""

from __future__ import annotations

import dataclasses
import enum
import json
import math
import os
import tomllib
import types
import typing
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any

from softgrasp.constants import (
    CONE_EDGE_COUNT,
    DENSITY,
    FRICTION,
    POISSON_RATIO,
    SHAKE_MAX_ACCELERATION,
    SHAKE_RELATIVE_RESOLUTION,
    SHAKE_RESOLUTION,
    SHAKE_TIME_STEP,
    YOUNGS_MODULUS,
)
from softgrasp.errors import InvalidConfigError, InvalidMaterialError
from softgrasp.ground_truth import ShakeCriterion
from softgrasp.objects.catalogue import RESOLUTIONS, Resolution

# Counts beyond these are typos, not experiments (``squeeze.steps = 1e19`` would run forever).
MAX_LOAD_STEPS = 1000
MAX_GRASPS_PER_OBJECT = 10_000
MAX_WORKERS = 1024
MAX_BOOTSTRAP = 1_000_000
MAX_WINDOW = 1000
MAX_SEED = 2**63 - 1
MAX_ROLLS = 360



class ExperimentKind(StrEnum):
    """The experiments ``softgrasp run`` knows (a configuration's ``name``)."""

    MONOTONICITY = "monotonicity"  # the paper's Table I / Fig. 4
    FORCE_SWEEP = "force_sweep"    # Figs. 5 and 7
    TIMING = "timing"              # Table II
    PLAN = "plan"                  # rank the candidates of one object
    PLANNING = "planning"          # the paper's real-world experiment, in simulation
    CONVERGENCE = "convergence"    # the same grasps at several resolutions (issue 15)


class GroundTruthTies(StrEnum):
    """Protocol P2's order of grasps with equal ground truth (``analysis.gs_ties``)."""

    AVERAGE = "average"  # average over the orders of the tied grasps
    ID = "id"            # by task id


class P1Key(StrEnum):
    """What protocol P1 orders a grasp's squeeze by (``analysis.p1_key``)."""

    FORCE = "force"  # the total squeeze force
    TIME = "time"    # the load step


def _check(condition: bool, message: str) -> None:
    if not condition:
        raise InvalidConfigError(message)


def _finite(value: float) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _count(value: Any, key: str, low: int, high: int) -> None:
    _check(isinstance(value, int) and not isinstance(value, bool) and low <= value <= high,
           f"{key} must be an integer in [{low}, {high}], got {value!r}")


def _positive(value: Any, key: str, unit: str = "") -> None:
    _check(_finite(value) and value > 0,
           f"{key} must be a finite number > 0{' ' + unit if unit else ''}, got {value!r}")


def _choice(value: Any, key: str, choices: typing.Iterable[str]) -> None:
    choices = tuple(choices)
    _check(value in choices, f"{key} must be one of {', '.join(repr(str(c)) for c in choices)}, "
                             f"got {value!r}")


def _set_enum(owner: Any, name: str, kind: type[enum.Enum], key: str) -> None:
    """Check that ``owner.name`` is a value of ``kind`` and store it as the member (a frozen
    dataclass built from strings, e.g. from TOML or JSON, holds the enum)."""
    value = getattr(owner, name)
    _check(isinstance(value, str) and value in kind._value2member_map_,
           f"{key} must be one of {', '.join(repr(m.value) for m in kind)}, got {value!r}")
    object.__setattr__(owner, name, kind(value))


@dataclass(frozen=True)
class MaterialConfig:
    """Object material (the paper's values by default)."""

    youngs_modulus: float = YOUNGS_MODULUS
    poisson_ratio: float = POISSON_RATIO
    density: float = DENSITY

    def __post_init__(self) -> None:
        from softgrasp.fem.material import Material

        try:  # the material's own range checks (one place)
            Material(self.youngs_modulus, self.poisson_ratio, self.density)
        except (InvalidMaterialError, TypeError) as error:
            raise InvalidConfigError(f"[material] {error}") from error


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

    def __post_init__(self) -> None:
        _count(self.steps, "squeeze.steps", 1, MAX_LOAD_STEPS)
        if self.target_force is not None:
            _positive(self.target_force, "squeeze.target_force", "N (or leave it out for "
                      "DefGraspSim's F*)")
        _check(len(self.force_levels) <= MAX_LOAD_STEPS,
               f"squeeze.force_levels has {len(self.force_levels)} levels, more than "
               f"{MAX_LOAD_STEPS}")
        for level in self.force_levels:
            _positive(level, "every squeeze.force_levels value", "N")


@dataclass(frozen=True)
class MetricsConfig:
    """Metric options (``docs/metrics.md``; the defaults every experiment shares:
    ``docs/experiments-protocols.md#configurations``).

    Attributes:
        friction: mu.
        edge_count: Friction-cone edges K.
        budget: Budget of the plain metric columns: BF (default, mesh-converged), B1 (the
            paper), B0, B2 or BN; B1's columns are always written too.
        reference: Torque reference point.
        include_b3: Also Q_sec / Q_dir with the L-infinity budget B3 (LPs, slow).
    """

    friction: float = FRICTION
    edge_count: int = CONE_EDGE_COUNT
    budget: str = "BF"
    reference: str = "contacts"
    include_b3: bool = True

    def __post_init__(self) -> None:
        from softgrasp.wrench import REFERENCES

        _positive(self.friction, "metrics.friction")
        _count(self.edge_count, "metrics.edge_count", 3, 1024)
        _choice(self.budget, "metrics.budget", METRIC_BUDGETS)  # B3 is include_b3
        _choice(self.reference, "metrics.reference", REFERENCES)


@dataclass(frozen=True)
class ShakeConfig:
    """The shake ground truth (``docs/ground-truth.md``).

    Attributes:
        enabled: Run the pickup and the shake.
        resolution: Smallest width of a direction's final bracket [m/s^2].
        max_acceleration: The cap [m/s^2]; a direction that holds there is censored.
        relative_resolution: Width of the final bracket as a fraction of the level.
        criterion: ``"slip-onset"`` (quasi-static) or ``"contact-loss"`` (DefGraspSim's
            dynamic ramp).
        time_step: Implicit-Euler step of the contact-loss test [s].
        levels: A ladder of levels [m/s^2] (slip onset only): each is asked directly from
            the one below it, the search runs between two levels only where the upper one
            failed in a way that may hold from closer by, and the top level is the cap
            (``max_acceleration`` is not used): exact for "does it survive a shake of a?"
            (the planning experiment), a lower bound of the failure acceleration otherwise.
            Empty: the search up to ``max_acceleration``.
    """

    enabled: bool = True
    resolution: float = SHAKE_RESOLUTION
    max_acceleration: float = SHAKE_MAX_ACCELERATION
    relative_resolution: float = SHAKE_RELATIVE_RESOLUTION
    criterion: ShakeCriterion = ShakeCriterion.SLIP_ONSET
    time_step: float = SHAKE_TIME_STEP
    levels: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        _positive(self.resolution, "shake.resolution", "m/s^2")
        _check(isinstance(self.levels, tuple), f"shake.levels must be a list of accelerations "
                                               f"[m/s^2], got {self.levels!r}")
        for level in self.levels:
            _positive(level, "every shake.levels value", "m/s^2")
        _positive(self.max_acceleration, "shake.max_acceleration", "m/s^2")
        _check(_finite(self.relative_resolution) and 0 <= self.relative_resolution < 1,
               f"shake.relative_resolution must be a number in [0, 1), got "
               f"{self.relative_resolution!r}")
        _set_enum(self, "criterion", ShakeCriterion, "shake.criterion")
        _positive(self.time_step, "shake.time_step", "s")
        _check(not self.levels or self.criterion == ShakeCriterion.SLIP_ONSET,
               f"shake.levels (a ladder of slip-onset tests) cannot be used with the "
               f"{self.criterion} criterion; leave shake.levels out or use slip-onset")


@dataclass(frozen=True)
class AnalysisConfig:
    """Monotonicity analysis (``docs/experiments-protocols.md#monotonicity``); the values are
    stated with the results.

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
    gs_ties: GroundTruthTies = GroundTruthTies.AVERAGE
    p1_key: P1Key = P1Key.FORCE
    plateau_fraction: float = 0.95

    def __post_init__(self) -> None:
        _count(self.bootstrap, "analysis.bootstrap", 0, MAX_BOOTSTRAP)
        _check(_finite(self.confidence) and 0 < self.confidence < 1,
               f"analysis.confidence must be in (0, 1), got {self.confidence!r}")
        _count(self.seed, "analysis.seed", 0, MAX_SEED)
        _count(self.window, "analysis.window", 1, MAX_WINDOW)
        _set_enum(self, "gs_ties", GroundTruthTies, "analysis.gs_ties")
        _set_enum(self, "p1_key", P1Key, "analysis.p1_key")
        _check(_finite(self.plateau_fraction) and 0 < self.plateau_fraction <= 1,
               f"analysis.plateau_fraction must be in (0, 1], got {self.plateau_fraction!r}")


@dataclass(frozen=True)
class SweepConfig:
    """Force sweep (the paper's Fig. 7): the object and grasps drawn one curve each.

    Attributes:
        object: Object of the per-grasp figure ("" = the first object).
        grasps: Grasp indices on that object (empty = the first three that succeeded).
    """

    object: str = ""
    grasps: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        for index in self.grasps:
            _count(index, "every sweep.grasps index", 0, MAX_GRASPS_PER_OBJECT - 1)


@dataclass(frozen=True)
class TimingConfig:
    """Timing (the paper's Table II): grasps per resolution of each object.

    Attributes:
        resolutions: Mesh resolutions to time (~400, 1500, 3000, 5500 vertices).
        grasps_per_resolution: Grasps timed per object and resolution (median reported).
    """

    resolutions: tuple[Resolution, ...] = RESOLUTIONS
    grasps_per_resolution: int = 2

    def __post_init__(self) -> None:
        _check(len(self.resolutions) > 0, "timing.resolutions is empty; list at least one of "
                                          f"{', '.join(RESOLUTIONS)}")
        for resolution in self.resolutions:
            _choice(resolution, "every timing.resolutions entry", RESOLUTIONS)
        object.__setattr__(self, "resolutions", tuple(Resolution(r) for r in self.resolutions))
        _check(len(set(self.resolutions)) == len(self.resolutions),
               f"timing.resolutions repeats a resolution: {list(self.resolutions)}")
        _count(self.grasps_per_resolution, "timing.grasps_per_resolution", 1,
               MAX_GRASPS_PER_OBJECT)


@dataclass(frozen=True)
class ConvergenceConfig:
    """Mesh-convergence study (``softgrasp run convergence``): the same grasps at several
    resolutions of the built-in objects (``docs/experiments-protocols.md#convergence``).

    Attributes:
        resolutions: Mesh resolutions, coarse to fine in the catalogue's order (~400, 1500,
            3000, 5500 vertices), at least three: the observed order of convergence needs
            three successive ones. The grasps are sampled on the first.
        shake_resolutions: The resolutions at which the ground truth (pickup + shake) runs when
            ``shake.enabled`` (it costs about 30 s per grasp at ~400 vertices and 10 min at
            ~5500); the others are squeezed and scored only.
    """

    resolutions: tuple[Resolution, ...] = RESOLUTIONS
    shake_resolutions: tuple[Resolution, ...] = RESOLUTIONS

    def __post_init__(self) -> None:
        _check(len(self.resolutions) >= 3,
               f"convergence.resolutions needs at least three resolutions (the observed order "
               f"of convergence takes three successive ones), got {list(self.resolutions)}; "
               f"list three or four of {', '.join(RESOLUTIONS)}")
        for resolution in (*self.resolutions, *self.shake_resolutions):
            _choice(resolution, "every convergence.resolutions / shake_resolutions entry",
                    RESOLUTIONS)
        for name in ("resolutions", "shake_resolutions"):
            object.__setattr__(self, name, tuple(Resolution(r) for r in getattr(self, name)))
        _check(len(set(self.resolutions)) == len(self.resolutions),
               f"convergence.resolutions repeats a resolution: {list(self.resolutions)}")
        ordered = sorted(self.resolutions, key=RESOLUTIONS.index)
        _check(list(self.resolutions) == ordered,
               f"convergence.resolutions must go from coarse to fine, got "
               f"{list(self.resolutions)}; write {ordered}")
        extra = [r for r in self.shake_resolutions if r not in self.resolutions]
        _check(not extra, f"convergence.shake_resolutions {extra} are not in "
                          f"convergence.resolutions {list(self.resolutions)}")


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

    def __post_init__(self) -> None:
        _choice(self.metric, "plan.metric", PLAN_METRICS)
        _count(self.top, "plan.top", 1, MAX_GRASPS_PER_OBJECT)
        if self.quality is not None:
            _positive(self.quality, "plan.quality", "(the ranking metric's unit)")
        for name, unit in (("max_stress", "Pa"), ("max_deformation", "m")):
            if getattr(self, name) is not None:
                _positive(getattr(self, name), f"plan.{name}", f"{unit} (or absent)")
        _check(isinstance(self.grasps, str), f"plan.grasps must be a grasp file path (or \"\"), "
                                             f"got {self.grasps!r}")
        _count(self.rolls, "plan.rolls", 1, MAX_ROLLS)


@dataclass(frozen=True)
class PlanningConfig:
    """The paper's real-world experiment, in simulation (``softgrasp run planning``).

    Attributes:
        top: Grasps chosen per object by each metric (k); every candidate is executed
            (pickup + shake), so the choice is made in the analysis.
        metrics: The metrics that choose (keys of :data:`PLAN_METRICS`); a random choice of
            ``top`` grasps per object is always the baseline.
        shake_levels: Accelerations [m/s^2] of the shake success tests: a grasp passes at level
            a when its pickup held and, on a shake ladder (``shake.levels``, which must contain
            them), every direction held at a; with the full search, when its linear
            instability (mean failure acceleration over the 16 directions) is at least a.
    """

    top: int = 10
    metrics: tuple[str, ...] = ("epsilon", "volume", "gravity_b1", "gravity", "gravity_b3")
    shake_levels: tuple[float, ...] = (2.5, 5.0, 10.0)

    def __post_init__(self) -> None:
        _count(self.top, "planning.top", 1, MAX_GRASPS_PER_OBJECT)
        _check(len(self.metrics) > 0 and set(self.metrics) <= set(PLAN_METRICS),
               f"planning.metrics must name metrics from {tuple(PLAN_METRICS)}, got "
               f"{list(self.metrics)}")
        for level in self.shake_levels:
            _positive(level, "every planning.shake_levels value", "m/s^2")


@dataclass(frozen=True)
class ExperimentConfig:
    """One experiment, resolved.

    Attributes:
        name: Experiment kind: ``monotonicity``, ``force_sweep``, ``timing``, ``plan``,
            ``planning`` or ``convergence``.
        objects: Built-in object names (empty = all ten).
        resolution: Mesh resolution of the built-in objects.
        grasps_per_object: Grasp candidates sampled per object.
        seed: Seed of the grasp sampler (one stream per object).
        workers: Worker processes (0 = one per core).
        mesh: A tet mesh file to use instead of built-in objects ("" = built-in objects).
        save_trajectories: Write each grasp's trajectory to ``trajectories/<task>.h5``.
    """

    name: ExperimentKind = ExperimentKind.MONOTONICITY
    objects: tuple[str, ...] = ()
    resolution: Resolution = Resolution.COARSE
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
    convergence: ConvergenceConfig = field(default_factory=ConvergenceConfig)
    plan: PlanConfig = field(default_factory=PlanConfig)
    planning: PlanningConfig = field(default_factory=PlanningConfig)

    def __post_init__(self) -> None:
        _set_enum(self, "name", ExperimentKind, "name")
        _check(isinstance(self.objects, tuple), f"objects must be a list, got {self.objects!r}")
        from softgrasp.objects import list_objects

        known = list_objects()
        for name in self.objects:
            _check(name in known, f"objects: unknown object {name!r}; built-in objects: "
                                  f"{', '.join(known)} (see `softgrasp objects`)")
        _check(len(set(self.objects)) == len(self.objects),
               f"objects repeats an object: {list(self.objects)}")
        _set_enum(self, "resolution", Resolution, "resolution")
        _count(self.grasps_per_object, "grasps_per_object", 1, MAX_GRASPS_PER_OBJECT)
        _count(self.seed, "seed", 0, MAX_SEED)
        _count(self.workers, "workers", 0, MAX_WORKERS)
        _check(isinstance(self.mesh, str), f"mesh must be a path, got {self.mesh!r}")
        for section in ("material", "squeeze", "metrics", "shake", "analysis", "sweep",
                        "timing", "convergence", "plan", "planning"):
            value = getattr(self, section)
            expected = typing.get_type_hints(type(self))[section]
            _check(isinstance(value, expected),
                   f"[{section}] must be a {expected.__name__}, got {value!r}")
        if self.sweep.object and self.objects and not self.mesh:
            _check(self.sweep.object in self.objects,
                   f"sweep.object {self.sweep.object!r} is not one of objects "
                   f"{list(self.objects)}")
        if self.name == ExperimentKind.PLAN and self.plan.grasps:
            count = 1 if self.mesh else len(self.objects)
            _check(count == 1, f"plan.grasps scores the grasps of one object, but the plan has "
                               f"{count or 'all'} objects; give one object (or mesh), or leave "
                               f"plan.grasps out to sample candidates")
        if self.name == ExperimentKind.PLANNING and not self.shake.enabled:
            raise InvalidConfigError("the planning experiment executes every grasp (pickup and "
                                     "shake): set shake.enabled = true (and drop --no-shake)")
        if self.name == ExperimentKind.PLANNING and self.shake.levels:
            missing = sorted(set(self.planning.shake_levels) - set(self.shake.levels))
            _check(not missing, f"planning.shake_levels {missing} m/s^2 are not on the shake "
                                f"ladder shake.levels {list(self.shake.levels)}: add them to "
                                "shake.levels (or leave shake.levels out to search)")
        if self.name == ExperimentKind.CONVERGENCE and self.mesh:
            raise InvalidConfigError(
                f"the convergence study compares the built-in objects at several resolutions; "
                f"mesh {self.mesh!r} has one: leave mesh out and list objects")
        if self.shake.enabled and self.squeeze.force_levels and \
                self.name in SHAKEN_EXPERIMENTS:  # the others turn the shake off
            raise InvalidConfigError(
                "the shake ground truth needs a target force and steps, not explicit "
                "squeeze.force_levels; set shake.enabled = false (or --no-shake)")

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

    def simulation_dict(self) -> dict[str, Any]:
        """The values that decide what each grasp task computes: :meth:`to_dict` without the
        analysis sections (:data:`ANALYSIS_SECTIONS`) and the execution fields
        (:data:`EXECUTION_FIELDS`), but with the plan fields that pick its candidates
        (:data:`PLAN_CANDIDATE_FIELDS`). Finished tasks of a run are reused when this matches."""
        data = self.to_dict()
        for name in (*ANALYSIS_SECTIONS, *EXECUTION_FIELDS):
            data.pop(name)
        if self.name == ExperimentKind.PLAN:  # its grasp file and rolls pick the candidates
            data["plan"] = {key: getattr(self.plan, key) for key in PLAN_CANDIDATE_FIELDS}
        return data

    def check_metric_options(self) -> None:
        """Evaluate the metrics once on a synthetic two-finger frame with these options, so an
        option combination the metrics refuse is an error before any grasp is simulated.

        Raises:
            InvalidConfigError: naming the ``[metrics]`` section and the metrics' message.
        """
        import numpy as np

        from softgrasp.contacts import ContactFrame
        from softgrasp.errors import InvalidInputError
        from softgrasp.metrics import frame_metrics

        side = np.array([[0.0, -0.01, -0.01], [0.0, 0.01, -0.01], [0.0, 0.01, 0.01],
                         [0.0, -0.01, 0.01]])
        points = np.concatenate([side + [-0.02, 0, 0], side + [0.02, 0, 0]])
        normals = np.repeat([[1.0, 0, 0], [-1.0, 0, 0]], 4, axis=0)
        frame = ContactFrame(time=0.0, points=points, normals=normals,
                             normal_forces=np.full(8, 0.5), finger_ids=np.repeat([0, 1], 4),
                             object_com=np.zeros(3), object_mass=0.1, grip_force=2.0)
        m = self.metrics
        try:
            frame_metrics(frame, torque_scale=0.05, friction=m.friction,
                          edge_count=m.edge_count, budget=m.budget, reference=m.reference,
                          include_b3=False)
        except InvalidInputError as error:
            raise InvalidConfigError(f"[metrics] {error}") from error


EXPERIMENTS: tuple[ExperimentKind, ...] = tuple(ExperimentKind)
"""Experiment kinds (``name``)."""

SHAKEN_EXPERIMENTS = (ExperimentKind.MONOTONICITY, ExperimentKind.TIMING, ExperimentKind.PLANNING,
                      ExperimentKind.CONVERGENCE)
"""Experiments that run the shake when ``shake.enabled`` (force sweeps and plans turn it off)."""

ANALYSIS_SECTIONS = ("analysis", "sweep", "plan", "planning")
"""Sections that only change the analysis of finished grasps (tables, figures, ranking)."""

PLAN_CANDIDATE_FIELDS = ("grasps", "rolls")
"""Fields of the ``plan`` section that decide a plan's tasks (kept by
:meth:`ExperimentConfig.simulation_dict`)."""

EXECUTION_FIELDS = ("workers",)
"""Fields that change how a run executes, not what it computes."""

METRIC_BUDGETS = ("BF", "B1", "B0", "B2", "BN")
"""Budgets ``metrics.budget`` may name (``docs/metrics.md#budgets``)."""

PLAN_METRICS = {  # ranking metric -> (metric, budget (None: metrics.budget), uncapped)
    "gravity": ("q_sec", None, True), "gravity_b1": ("q_sec", "B1", False),
    "gravity_b3": ("q_sec", "B3", False), "epsilon": ("epsilon", None, False),
    "volume": ("volume", None, False)}
"""Ranking metrics of ``plan``: ``gravity`` is Q_sec of the configured budget without the weight
cap (it keeps ranking grasps that hold more than their weight), ``gravity_b1`` the paper's
Q_sec (B1), ``gravity_b3`` Q_sec with B3 (needs include_b3)."""


def build_section(cls: type, data: Any, where: str) -> Any:
    """One section dataclass (e.g. :class:`MetricsConfig`) from its JSON / TOML table ``data``;
    ``where`` names it in messages. Unknown keys and wrong types are errors; absent keys take
    the defaults.

    Raises:
        InvalidConfigError: ``data`` is not a table, or a bad key or value (named).
    """
    if not isinstance(data, dict):
        raise InvalidConfigError(f"[{where}] must be a table, got {data!r}")
    return _build(cls, data, where)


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
        if not math.isfinite(value):
            raise InvalidConfigError(f"{key} must be a finite number, got {value!r}")
        return float(value)
    if isinstance(hint, type) and issubclass(hint, StrEnum):
        hint = str  # the dataclass checks the value and stores the member (_set_enum)
    if isinstance(value, hint) and not (hint is int and isinstance(value, bool)):
        return value
    hint_text = {"int": "an integer", "float": "a number", "str": "a string",
                 "bool": "true or false"}.get(hint.__name__, hint.__name__)
    raise InvalidConfigError(f"{key} must be {hint_text} (type {hint.__name__}), got {value!r}")


def config_from_dict(data: dict[str, Any]) -> ExperimentConfig:
    """Build a config from nested dicts; unknown keys and wrong types raise InvalidConfigError."""
    return _build(ExperimentConfig, dict(data), "")


def read_config_text(path: str | os.PathLike) -> str:
    """The text of a TOML configuration file (UTF-8).

    Raises:
        InvalidConfigError: missing, a folder, unreadable, or not UTF-8.
    """
    path = Path(path)
    if path.is_dir():
        raise InvalidConfigError(f"{path}: is a folder, not a configuration file (.toml)")
    try:
        data = path.read_bytes()
    except FileNotFoundError as error:
        raise InvalidConfigError(f"no configuration file at {path}") from error
    except OSError as error:
        raise InvalidConfigError(f"{path}: cannot be read ({error.strerror or error})") \
            from error
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise InvalidConfigError(f"{path}: is not UTF-8 text (byte {error.start}); save it as "
                                 f"UTF-8") from error


def parse_config(text: str, source: str = "configuration") -> ExperimentConfig:
    """Build a configuration from TOML text given by a user.

    Stricter than :func:`config_from_dict`: the experiment ``name`` must be given (an empty
    file is an error, not the full default experiment) and ``objects``, when given, must name
    at least one object (leave it out for all ten).

    Raises:
        InvalidConfigError: invalid TOML, no name, an empty object list, or any bad value.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise InvalidConfigError(f"{source} is not valid TOML: {error}") from error
    if "name" not in data:
        raise InvalidConfigError(
            f"{source} has no experiment name; add e.g. name = \"monotonicity\" (one of "
            f"{', '.join(EXPERIMENTS)})")
    if data.get("objects") == []:
        raise InvalidConfigError(
            f"{source}: objects = [] names no object; list built-in objects (`softgrasp "
            f"objects`) or leave the key out for all ten")
    try:
        return config_from_dict(data)
    except InvalidConfigError as error:
        raise InvalidConfigError(f"{source}: {error}") from error


def load_config(path: str | os.PathLike) -> ExperimentConfig:
    """Read a TOML experiment configuration (see :func:`parse_config`)."""
    return parse_config(read_config_text(path), str(path))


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
    if not data["objects"]:
        data.pop("objects")  # absent: all built-in objects (an empty list is refused)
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

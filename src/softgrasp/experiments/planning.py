"""The paper's real-world experiment, in simulation: do the grasps a metric picks hold?

The paper sampled 50 grasp candidates per object, ranked them by each metric, executed the ten
best of each on a robot (lift, accelerate, reorient) and counted the grasps that kept the object
(success 68 % epsilon, 74 % volume, 86 % its metric). Here, per object:

1. ``grasps_per_object`` antipodal candidates (default 50), each squeezed to DefGraspSim's target
   force with the metrics at the target frame, then executed in simulation: pickup under gravity
   and the 16-direction shake (the monotonicity experiment's per-grasp protocol). Every
   candidate is executed, so the choice below is made in the analysis and the random baseline
   and the AUC see every candidate.
2. The top ``planning.top`` (k, default 10) by each metric of ``planning.metrics`` (epsilon,
   volume, Q_sec with the configured budget and with B3), and k drawn at random (seeded by
   ``analysis.seed`` and the object) as the baseline; "every candidate" gives the base rate (the
   expected value of the random choice).
3. Success of a chosen grasp: the pickup held (``pickup``), and, at each shake level a of
   ``planning.shake_levels`` (2.5, 5, 10 m/s^2), the pickup held and every one of the 16
   directions held at a, when the shake ran on a ladder of levels (``shake.levels``, the
   default configuration: the mean failure acceleration is then only a lower bound); with the
   full search instead, its linear instability (mean failure acceleration over the 16
   directions, the paper's ground truth scalar) is at least a, and the every-direction reading
   is tabled too.
4. Success rates per chooser over all objects with percentile bootstrap intervals, and the mean
   peak stress and deformation of the chosen grasps (what they do to the object),
   (``analysis.bootstrap`` resamples at ``analysis.confidence``, seed ``analysis.seed``),
   resampling the chosen grasps within each object; and per object and metric the AUC of the
   metric for pickup success over all its scored candidates (the probability that a grasp that
   held scores above one that did not, ties one half; undefined where only one outcome occurs),
   with its mean over the objects where it is defined.

Candidates whose squeeze failed or whose ground truth is missing are left out of every choice
(counted in the summary).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from softgrasp.constants import DIRECTION_COUNT
from softgrasp.experiments.budget_columns import plan_column
from softgrasp.experiments.columns import column
from softgrasp.experiments.config import ExperimentConfig, ExperimentKind
from softgrasp.experiments.evaluate import candidate_tasks
from softgrasp.experiments.payload import GraspPayload
from softgrasp.experiments.plan import object_of
from softgrasp.experiments.protocol import GraspExperiment, Rows
from softgrasp.experiments.results import Analysis, FigureKind, FigureSpec, group_by, ok_rows
from softgrasp.experiments.runner import Task

GROUND_TRUTH = "linear_instability_m_s2"
WORST_DIRECTION = "min_failure_accel_m_s2"
EVERY = "every candidate"
PICKUP = "pickup"
DAMAGE_MEANS = {"peak_von_mises_pa": "chosen_peak_von_mises_pa",
                "max_deformation_m": "chosen_max_deformation_m"}
"""Damage measure -> its mean over the chosen grasps (a held grasp can still crush)."""


def build_tasks(config: ExperimentConfig, run_dir: str | os.PathLike
                ) -> list[Task[GraspPayload]]:
    """One task per candidate of every object, with the pickup and the shake."""
    if not config.shake.enabled:
        from softgrasp.errors import InvalidConfigError

        raise InvalidConfigError("the planning experiment executes every grasp (pickup and "
                                 "shake): set shake.enabled = true (and drop --no-shake)")
    return candidate_tasks(config, run_dir)


def _number(row: Mapping[str, Any], name: str) -> float:
    value = row.get(name)
    if value is None or isinstance(value, bool | str):
        return math.nan
    return float(value)


def level_name(level: float | None) -> str:
    """``pickup`` or ``shake 5 m/s^2``."""
    return PICKUP if level is None else f"shake {level:g} m/s^2"


def passed(row: Mapping[str, Any], level: float | None, *, every_direction: bool = False
           ) -> bool:
    """Whether an executed grasp passed the pickup (``level`` None) or the shake at ``level``
    [m/s^2]: the pickup held and the mean (or, with ``every_direction``, the smallest) failure
    acceleration is at least ``level``."""
    if row.get("pickup_success") is not True:
        return False
    if level is None:
        return True
    value = _number(row, WORST_DIRECTION if every_direction else GROUND_TRUTH)
    return math.isfinite(value) and value >= level


def executed_rows(rows: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    """Rows whose squeeze succeeded and that have a ground truth."""
    return [r for r in ok_rows(rows) if r.get("pickup_success") is not None
            and math.isfinite(_number(r, GROUND_TRUTH))]


def top_k(rows: Sequence[Mapping[str, Any]], metric_column: str, k: int
          ) -> list[Mapping[str, Any]]:
    """The ``k`` rows with the largest finite ``metric_column`` (ties by task id)."""
    scored = [r for r in rows if math.isfinite(_number(r, metric_column))]
    return sorted(scored, key=lambda r: (-_number(r, metric_column), str(r["task_id"])))[:k]


def random_k(rows: Sequence[Mapping[str, Any]], k: int, seed: int, object_index: int
             ) -> list[Mapping[str, Any]]:
    """``k`` rows drawn without replacement, from a stream fixed by (seed, object index)."""
    rng = np.random.default_rng([int(seed), int(object_index), 7])
    order = sorted(rows, key=lambda r: str(r["task_id"]))
    picked = rng.choice(len(order), size=min(k, len(order)), replace=False)
    return [order[int(i)] for i in sorted(picked)]


def auc(scores: Sequence[float], outcomes: Sequence[bool]) -> float:
    """Area under the ROC curve of ``scores`` for ``outcomes`` (Mann-Whitney U / (n+ n-)),
    ties counted one half; NaN when only one outcome occurs."""
    from scipy.stats import rankdata

    s = np.asarray(scores, dtype=float)
    y = np.asarray(outcomes, dtype=bool)
    positives, negatives = int(y.sum()), int((~y).sum())
    if positives == 0 or negatives == 0:
        return math.nan
    ranks = rankdata(s)
    return float((ranks[y].sum() - positives * (positives + 1) / 2) / (positives * negatives))


def bootstrap_rate(groups: Sequence[Sequence[bool]], *, resamples: int, confidence: float,
                   rng: np.random.Generator) -> tuple[float, float, float]:
    """Success rate over all groups and its percentile bootstrap interval, resampling within
    each group (an object's chosen grasps); (NaN, NaN, NaN) without grasps."""
    arrays = [np.asarray(g, dtype=float) for g in groups if len(g)]
    if not arrays:
        return math.nan, math.nan, math.nan
    rate = float(np.concatenate(arrays).mean())
    if resamples < 1:
        return rate, math.nan, math.nan
    total = sum(len(g) for g in arrays)
    sums = np.zeros(resamples)
    for g in arrays:
        picks = rng.integers(0, len(g), size=(resamples, len(g)))
        sums += g[picks].sum(axis=1)
    tail = (1 - confidence) / 2
    low, high = np.quantile(sums / total, [tail, 1 - tail])
    return rate, float(low), float(high)


def choosers(config: ExperimentConfig) -> dict[str, str | None]:
    """Chooser label -> metric column (None: random choice, or every candidate)."""
    out: dict[str, str | None] = {}
    for key in config.planning.metrics:
        name = plan_column(key, config.metrics.budget)
        out[f"top {config.planning.top} by {column(name).label}"] = name
    out[f"{config.planning.top} chosen at random"] = None
    out[EVERY] = None
    return out


def _chosen(group: Sequence[Mapping[str, Any]], label: str, name: str | None,
            config: ExperimentConfig, object_index: int) -> list[Mapping[str, Any]]:
    k = config.planning.top
    if name is not None:
        return top_k(group, name, k)
    if label == EVERY:
        return list(group)
    return random_k(group, k, config.analysis.seed, object_index)


def _cell(rate: float, low: float, high: float) -> str:
    if not math.isfinite(rate):
        return "-"
    if not math.isfinite(low):
        return f"{rate:.2f}"
    return f"{rate:.2f} [{low:.2f}, {high:.2f}]"


def analyse(rows: Sequence[Mapping[str, Any]], config: ExperimentConfig) -> Analysis:
    """Success rates per chooser and test with bootstrap intervals, per-object AUC."""
    a = config.analysis
    executed = executed_rows(rows)
    by_object = group_by(executed, "object")
    objects = list(by_object)
    levels: list[float | None] = [None, *config.planning.shake_levels]
    # On a ladder (shake.levels) the failure accelerations are capped at its top level: exact
    # for "held in every direction at a", only a lower bound of the mean.
    ladder = bool(config.shake.levels)
    rng = np.random.default_rng(a.seed)
    chosen = {label: {name_: _chosen(group, label, metric, config, i)
                      for i, (name_, group) in enumerate(by_object.items())}
              for label, metric in choosers(config).items()}
    long_rows, strict_rows, wide_rows = [], [], []
    for label in choosers(config):
        per_object = chosen[label]
        grasps = sum(len(g) for g in per_object.values())
        wide: dict[str, Any] = {"chosen_by": label, "grasps": grasps}
        for level in levels:
            outcomes = [[passed(r, level, every_direction=ladder) for r in g]
                        for g in per_object.values()]
            rate, low, high = bootstrap_rate(outcomes, resamples=a.bootstrap,
                                             confidence=a.confidence, rng=rng)
            long_rows.append({"chosen_by": label, "level": level_name(level), "grasps": grasps,
                              "success_rate": rate, "ci_low": low, "ci_high": high})
            key = "success_pickup" if level is None else f"success_shake_{level:g}_m_s2"
            wide[key] = _cell(rate, low, high)
            if level is not None and not ladder:
                strict_outcomes = [[passed(r, level, every_direction=True) for r in g]
                                   for g in per_object.values()]
                s_rate, s_low, s_high = bootstrap_rate(strict_outcomes, resamples=a.bootstrap,
                                                       confidence=a.confidence, rng=rng)
                strict_rows.append({"chosen_by": label, "level": level_name(level),
                                    "grasps": grasps, "success_rate": s_rate, "ci_low": s_low,
                                    "ci_high": s_high})
        everything = [r for g in per_object.values() for r in g]
        for measure, name in DAMAGE_MEANS.items():
            values = [_number(r, measure) for r in everything]
            values = [v for v in values if math.isfinite(v)]
            wide[name] = float(np.mean(values)) if values else math.nan
        wide_rows.append(wide)
    auc_rows, auc_means = [], {}
    for key in config.planning.metrics:
        name = plan_column(key, config.metrics.budget)
        values = []
        for obj, group in by_object.items():
            scored = [r for r in group if math.isfinite(_number(r, name))]
            value = auc([_number(r, name) for r in scored],
                        [passed(r, None) for r in scored])
            values.append(value)
            auc_rows.append({"object": obj, "metric": column(name).label,
                             "grasps": len(scored), "held": sum(passed(r, None) for r in scored),
                             "auc": value})
        defined = [v for v in values if math.isfinite(v)]
        auc_means[name] = (float(np.mean(defined)) if defined else math.nan, len(defined))
    for wide in wide_rows:
        chooser = choosers(config)[wide["chosen_by"]]
        if chooser is not None:
            wide["auc"], wide["auc_objects"] = auc_means[chooser]
    per_object_rows = []
    for label in choosers(config):
        for obj, group in chosen[label].items():
            entry: dict[str, Any] = {"object": obj, "chosen_by": label, "grasps": len(group)}
            for level in levels:
                key = "success_pickup" if level is None else f"success_shake_{level:g}_m_s2"
                entry[key] = (float(np.mean([passed(r, level, every_direction=ladder)
                                             for r in group]))
                              if group else math.nan)
            per_object_rows.append(entry)
    figure_levels = [level_name(level) for level in levels]
    figure = FigureSpec(
        kind=FigureKind.SUCCESS_RATES, stem="planning_success_rates",
        caption=f"Success rate of the top {config.planning.top} grasps per object chosen by each "
                f"metric, of {config.planning.top} chosen at random and of every candidate, at "
                f"pickup and at each shake level ({int(a.confidence * 100)} % bootstrap "
                f"intervals, {len(objects)} objects)",
        args={"levels": figure_levels,
              "rates": {label: [r["success_rate"] for r in long_rows if r["chosen_by"] == label]
                        for label in choosers(config)},
              "lows": {label: [r["ci_low"] for r in long_rows if r["chosen_by"] == label]
                       for label in choosers(config)},
              "highs": {label: [r["ci_high"] for r in long_rows if r["chosen_by"] == label]
                        for label in choosers(config)},
              "title": "grasps chosen by each metric, executed in simulation"})
    failed = len(rows) - len(ok_rows(rows))
    missing = len(ok_rows(rows)) - len(executed)
    counts: dict[str, int] = {}
    for row in rows:
        counts[object_of(row)] = counts.get(object_of(row), 0) + 1
    candidates = ", ".join(f"{k}: {v}" for k, v in counts.items())
    if ladder:
        success = (f"at a shake level a, the pickup held and the grasp held at a in every one of "
                   f"the {DIRECTION_COUNT} directions (the shake asked only the levels "
                   f"{', '.join(f'{v:g}' for v in sorted(config.shake.levels))} m/s^2 and "
                   "stopped at the top one, so the mean failure acceleration is not used)")
    else:
        success = ("at a shake level a, the pickup held and the linear instability (mean "
                   f"failure acceleration over the {DIRECTION_COUNT} directions) is at least a")
    paragraphs = [
        f"{len(objects)} objects, {len(rows)} candidates ({candidates}); {len(executed)} "
        f"executed (pickup and shake), {failed} whose squeeze failed and {missing} without "
        f"a ground truth are left out. Success: the pickup held; {success}. Cells: rate "
        f"[{int(a.confidence * 100)} % bootstrap interval].",
        "The paper's real robot (5 objects, 50 candidates, top 10 executed per metric): "
        "success 68 % epsilon, 74 % volume, 86 % Q. Here every candidate is simulated, so "
        "'every candidate' is the base rate that a random choice expects.",
    ]
    summary = {"objects": objects, "candidates": len(rows), "executed": len(executed),
               "failed": failed, "without_ground_truth": missing,
               "top": config.planning.top, "table": long_rows,
               "auc": {name: {"mean": mean, "objects": count}
                       for name, (mean, count) in auc_means.items()}}
    parameters = {
        "top": config.planning.top, "metrics": [plan_column(k, config.metrics.budget)
                                                for k in config.planning.metrics],
        "random_choice": f"{config.planning.top} per object without replacement, seed "
                         f"(analysis.seed={a.seed}, object index)",
        "success_pickup": "pickup_success", "success_shake": "pickup_success and "
        f"{WORST_DIRECTION if ladder else GROUND_TRUTH} >= level",
        "success_shake_every_direction": "pickup_success and "
        f"{WORST_DIRECTION} >= level", "shake_levels_m_s2": list(config.planning.shake_levels),
        "bootstrap": a.bootstrap, "confidence": a.confidence, "bootstrap_seed": a.seed,
        "bootstrap_resampling": "chosen grasps, with replacement, within each object",
        "success_shake_reading": "every direction" if ladder else "mean over directions",
        "auc": "Mann-Whitney, ties 1/2, per object over every scored candidate; mean over "
               "objects where both pickup outcomes occur",
        "ground_truth": (f"shake ladder {list(config.shake.levels)} m/s^2 per direction" if ladder
                         else f"shake capped at {config.shake.max_acceleration:g} m/s^2, "
                              f"resolution {config.shake.resolution:g} m/s^2"),
    }
    strict_table = () if ladder else (
        (f"Shake success when every one of the {DIRECTION_COUNT} directions must hold",
         strict_rows),)
    return Analysis(
        experiment=ExperimentKind.PLANNING, summary=summary, parameters=parameters,
        tables=(("Success rate of the chosen grasps", wide_rows),
                ("Success rates with their intervals", long_rows),
                *strict_table,
                ("AUC of each metric for pickup success, per object", auc_rows),
                ("Success rate per object", per_object_rows)),
        figures=(figure,), paragraphs=tuple(paragraphs), headline_tables=1)


class Planning(GraspExperiment):
    """The paper's real-world experiment in simulation: do the grasps a metric picks hold?"""

    kind = ExperimentKind.PLANNING

    def build_tasks(self, config: ExperimentConfig, run_dir: str | os.PathLike
                    ) -> list[Task[GraspPayload]]:
        return build_tasks(config, run_dir)

    def analyse(self, rows: Rows, config: ExperimentConfig) -> Analysis:
        return analyse(rows, config)


EXPERIMENT = Planning()
"""The experiment ``softgrasp run`` runs for ``name = "planning"``."""

"""The paper's Table I / Fig. 4 experiment: does each metric rank grasps like the shake test?

Per object, ``grasps_per_object`` antipodal candidates (default 60) are squeezed to DefGraspSim's
target force and shaken (ground truth: linear instability = mean failure acceleration over the 16
directions [m/s^2], higher = better). For every metric this module reports, per object and
averaged over objects:

* protocol P2 (``docs/experiments-protocols.md#protocol-p2``): the metric at the frame where the
  total squeeze force reaches the target, sorted by ascending ground truth (ties:
  ``analysis.gs_ties``), signed monotonicity Mon_s and Mon_CH, and Spearman rho / Kendall tau_b
  over the grasps with percentile bootstrap intervals (``analysis.bootstrap`` resamples,
  ``analysis.seed``);
* protocol P1 (``docs/experiments-protocols.md#protocol-p1``): per grasp, Mon_CH of the metric
  over its squeeze (from the first load step with both fingers in contact to the target step),
  keyed by the total squeeze force (``analysis.p1_key``), averaged over grasps, then over
  objects.

Mon (``docs/experiments-protocols.md#monotonicity-score``) uses the defaults: tie tolerance
tau = 1e-9 max|y|, ties ``"strict"`` (denominator n - 1), moving-mean window
``analysis.window``. Grasps whose squeeze failed (status not ok), whose
ground truth is missing, or whose metric is NaN are left out of that metric's scores (counted).
The means over objects are given twice: over every object with a defined score (the paper's
way) and over the objects with at least :data:`MIN_HELD` grasps whose ground truth is above 0.

A grasp whose shake held at the cap in some direction has a *censored* ground truth: its mean
is only a lower bound. Spearman and Kendall above treat it as observed (at the cap a tie); the
tables add Kendall's tau for censored data (:func:`softgrasp.metrics.monotonicity.
censored_kendall`: a pair whose order the censoring hides counts as a tie) and the number of
censored grasps, so a cap that saturates shows in the tables.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from softgrasp.constants import DIRECTION_COUNT
from softgrasp.experiments.budget_columns import metric_column
from softgrasp.experiments.config import AnalysisConfig, ExperimentConfig, ExperimentKind, P1Key
from softgrasp.experiments.evaluate import candidate_tasks
from softgrasp.experiments.payload import GraspPayload
from softgrasp.experiments.protocol import GraspExperiment, Rows
from softgrasp.experiments.results import (
    Analysis,
    FigureKind,
    FigureSpec,
    finite,
    group_by,
    ok_rows,
)
from softgrasp.experiments.runner import Task
from softgrasp.ground_truth import is_censored


def compared_metrics(budget: str) -> dict[str, tuple[str, str, str]]:
    """Metric key -> (column at the target, per-step curve column, label) of the metrics
    compared: those of the run's budget (BF by default; Q_sec also without the weight cap),
    then the paper's B1 (unless that is the budget), then B3 (``docs/metrics.md#budgets``)."""
    def entry(name: str, b: str, label: str, uncapped: bool = False) -> tuple[str, str, str]:
        return (metric_column(name, b, uncapped=uncapped),
                metric_column(name, b, uncapped=uncapped, curve=True), f"{label} ({b})")

    metrics = {"epsilon": entry("epsilon", budget, "epsilon"),
               "volume": entry("volume", budget, "GWS volume"),
               "q_sec": entry("q_sec", budget, "Q_sec"),
               "q_sec_uncapped": entry("q_sec", budget, "Q_sec uncapped", uncapped=True),
               "q_dir": entry("q_dir", budget, "Q_dir")}
    if budget != "B1":
        metrics.update({f"{key}_b1": entry(key, "B1", label) for key, label in (
            ("epsilon", "epsilon"), ("volume", "GWS volume"), ("q_sec", "Q_sec"),
            ("q_dir", "Q_dir"))})
    metrics.update({"q_sec_b3": ("q_sec_b3_n", "curve_q_sec_b3_n", "Q_sec (B3)"),
                    "q_dir_b3": ("q_dir_b3_n", "curve_q_dir_b3_n", "Q_dir (B3)")})
    return metrics


GROUND_TRUTH = "linear_instability_m_s2"


def ground_truth_censored(row: Mapping[str, Any]) -> bool:
    """Whether a row's ground truth is a lower bound (a direction held at the cap); read from
    ``ground_truth_censored``, or from the statuses in results written before that column."""
    flag = row.get("ground_truth_censored")
    if flag is not None and flag != "":
        return str(flag).lower() in ("true", "1") if isinstance(flag, str) else bool(flag)
    return any(is_censored(status) for status in str(row.get("shake_statuses") or "").split(";"))


MIN_HELD = 5
"""An object enters the second average (``summary["table_supported"]``) only when at least this
many of its scored grasps have a non-zero ground truth. With fewer, its rank correlations rest
on a handful of grasps against a block of ties at 0 (in the 600-grasp run one torus grasp of 60
held the pickup, and every metric got the same Spearman -0.13 there). Both averages are
reported; the first (every object with a defined score) is the paper's."""

PHYSICS_NOTE = (
    "Every metric is reported with the default budget BF (each contact's cone scaled by "
    "sqrt(F_j n_j lambda_i), mesh-converged, docs/metrics.md section 7) and with the paper's "
    "budget B1 (scaled by lambda_i), which shrinks like F/n with the contact count n and so "
    "rarely reaches its m g plateau. The capped Q_sec stops at the weight; its uncapped form "
    "keeps ranking grasps that hold more than their weight. B3 (a limit per contact) is "
    "reported when computed.")


def build_tasks(config: ExperimentConfig, run_dir: str | os.PathLike
                ) -> list[Task[GraspPayload]]:
    """One task per candidate grasp of every object."""
    return candidate_tasks(config, run_dir)


def _p1_curve(row: Mapping[str, Any], curve_column: str, key: str) -> tuple[np.ndarray,
                                                                             np.ndarray | None]:
    """The squeeze part of a grasp's metric curve (both fingers touching, up to the target)."""
    values = finite(row.get(curve_column) or [])
    forces = finite(row.get("curve_force_n") or [])
    fingers = finite(row.get("curve_finger_count") or [])
    if values.size == 0 or values.size != forces.size:
        return np.zeros(0), None
    both = np.flatnonzero(fingers == 2) if fingers.size == values.size else np.arange(values.size)
    if both.size == 0:
        return np.zeros(0), None
    stop = int(row["target_frame"]) + 1 if int(row.get("target_frame", -1)) >= 0 else values.size
    part = slice(int(both[0]), max(int(both[0]), stop))
    y, f = values[part], forces[part]
    keep = np.isfinite(y) & np.isfinite(f)
    return y[keep], (f[keep] if key == P1Key.FORCE else None)


def analyse(rows: Sequence[Mapping[str, Any]], config: ExperimentConfig) -> Analysis:
    """Per-object and mean monotonicity of each metric (P1 and P2); Table I and Fig. 4 data."""
    from softgrasp.metrics.monotonicity import (
        censored_kendall,
        finite_mean,
        protocol_p1,
        protocol_p2,
    )

    a = config.analysis
    good = [r for r in ok_rows(rows)
            if r.get(GROUND_TRUTH) is not None and math.isfinite(float(r[GROUND_TRUTH]))]
    by_object = group_by(good, "object")
    failed = len(rows) - len(ok_rows(rows))
    per_object_rows: list[dict[str, Any]] = []
    summary_rows: list[dict[str, Any]] = []
    supported_rows: list[dict[str, Any]] = []
    held = {name: int(sum(float(r[GROUND_TRUTH]) > 0 for r in group))
            for name, group in by_object.items()}
    supported = {name for name, count in held.items() if count >= MIN_HELD}
    figure_metrics: dict[str, dict[str, list[float]]] = {name: {} for name in by_object}
    mon_for_legend: dict[str, dict[str, float]] = {name: {} for name in by_object}
    censored_per_object = {name: int(sum(ground_truth_censored(r) for r in group))
                           for name, group in by_object.items()}
    metrics = compared_metrics(config.metrics.budget)
    raw: dict[str, dict[str, np.ndarray]] = {metric: {} for metric in metrics}
    truth_of: dict[str, np.ndarray] = {}
    for metric, (column, curve_column, label) in metrics.items():
        values, truths, curves, keys, flags = {}, {}, {}, {}, {}
        for name, group in by_object.items():
            m = finite([r.get(column) for r in group])
            gt = finite([r[GROUND_TRUTH] for r in group])
            raw[metric][name], truth_of[name] = m, gt
            keep = np.isfinite(m)
            if keep.sum() >= 2:
                values[name], truths[name] = m[keep], gt[keep]
                flags[name] = np.array([ground_truth_censored(r) for r in group])[keep]
            figure_metrics[name][metric] = m.tolist()
            pairs = [_p1_curve(r, curve_column, a.p1_key) for r in group]
            pairs = [(y, k) for y, k in pairs if y.size >= 2]
            if pairs:
                curves[name] = [y for y, _ in pairs]
                keys[name] = [k if k is not None else np.arange(y.size, dtype=float)
                              for y, k in pairs]
        if not values:
            continue
        p2 = protocol_p2(values, truths, gs_ties=a.gs_ties, window=a.window,
                         bootstrap=a.bootstrap, seed=a.seed)
        p1 = protocol_p1(curves, keys, window=a.window) if curves else None
        censored_tau = {name: censored_kendall(values[name], truths[name], flags[name],
                                               bootstrap=a.bootstrap, seed=a.seed,
                                               confidence=a.confidence)
                        for name in p2.per_object}
        for name, result in p2.per_object.items():
            c = result.correlations
            mon_for_legend[name][metric] = result.mon_signed
            per_object_rows.append({
                "object": name, "metric": label, "grasps": c.sample_count,
                "held": held[name], "censored": censored_per_object[name],
                "p1_mon_ch": p1.per_object.get(name, math.nan) if p1 else math.nan,
                "p2_mon_signed": result.mon_signed, "p2_mon_ch": result.mon_ch,
                "spearman": c.spearman, "spearman_ci_low": c.spearman_ci[0],
                "spearman_ci_high": c.spearman_ci[1], "kendall": c.kendall,
                "kendall_ci_low": c.kendall_ci[0], "kendall_ci_high": c.kendall_ci[1],
                "kendall_censored": censored_tau[name][0],
                "kendall_censored_ci_low": censored_tau[name][1][0],
                "kendall_censored_ci_high": censored_tau[name][1][1]})
        summary_rows.append({
            "metric": label, "objects": len(p2.per_object),
            "p1_mon_ch": p1.mean if p1 else math.nan, "p2_mon_signed": p2.mean_mon_signed,
            "p2_mon_ch": p2.mean_mon_ch, "spearman": p2.mean_spearman,
            "kendall": p2.mean_kendall,
            "kendall_censored": finite_mean(t for t, _ in censored_tau.values())})
        kept = [name for name in p2.per_object if name in supported]
        kept_p2 = [p2.per_object[name] for name in kept]
        supported_rows.append({
            "metric": label, "objects": len(kept),
            "p1_mon_ch": finite_mean([p1.per_object.get(n, math.nan) for n in kept]
                                     if p1 else []),
            "p2_mon_signed": finite_mean([r.mon_signed for r in kept_p2]),
            "p2_mon_ch": finite_mean([r.mon_ch for r in kept_p2]),
            "spearman": finite_mean([r.correlations.spearman for r in kept_p2]),
            "kendall": finite_mean([r.correlations.kendall for r in kept_p2]),
            "kendall_censored": finite_mean(censored_tau[n][0] for n in kept)})
    paired_rows = _paired_rows(raw, truth_of, metrics, supported, a)
    figures = []
    for name, group in by_object.items():
        shown = {k: figure_metrics[name][k] for k in ("epsilon", "volume", "q_sec", "q_dir")
                 if k in figure_metrics[name]}
        figures.append(FigureSpec(
            kind=FigureKind.METRIC_VS_GROUND_TRUTH, stem=f"monotonicity_{name}",
            caption=f"{name}: normalised metrics (budget {config.metrics.budget}) of "
                    f"{len(group)} grasps sorted by the shake ground truth (Fig. 4); legend: "
                    "P2 signed monotonicity Mon_s",
            args={"ground_truth": [float(r[GROUND_TRUTH]) for r in group], "metrics": shown,
                  "title": name, "monotonicity": {k: v for k, v in mon_for_legend[name].items()
                                                  if k in shown}}))
    parameters = {
        "P1": {"key": "total squeeze force" if a.p1_key == P1Key.FORCE else "load step",
               "frames": "first step with both fingers in contact .. the target step",
               "score": "Mon_CH (|n+ - n-| / (n - 1))", "tau": "1e-9 max|y|",
               "ties": "strict", "window": a.window, "average": "grasps, then objects"},
        "P2": {"value": "metric at the first step whose total squeeze force reaches the target",
               "order": "ascending linear instability", "gs_ties": a.gs_ties,
               "scores": "Mon_s (signed), Mon_CH", "tau": "1e-9 max|y|", "window": a.window,
               "correlations": "Spearman rho, Kendall tau_b",
               "bootstrap": a.bootstrap, "confidence": a.confidence, "bootstrap_seed": a.seed},
        "ground_truth": f"mean failure acceleration over {DIRECTION_COUNT} shake directions "
                        "(m/s^2, capped at "
                        f"{config.shake.max_acceleration:g}, resolution "
                        f"{config.shake.resolution:g}, relative resolution "
                        f"{config.shake.relative_resolution:g}, criterion "
                        f"{config.shake.criterion})",
        "censoring": "a grasp with a direction held at the cap has a censored ground truth "
                     "(a lower bound); Spearman and Kendall treat it as observed, "
                     "kendall_censored counts a pair whose order it hides as a tie",
        "target_force": "DefGraspSim F* = (1 + log10(E)/10) m g / mu" if
                        config.squeeze.target_force is None else
                        f"{config.squeeze.target_force:g} N",
    }
    left_out = sorted(set(by_object) - supported)
    censored_total = sum(censored_per_object.values())
    summary = {"grasps": len(rows), "grasps_scored": len(good), "grasps_failed": failed,
               "grasps_censored": censored_total, "censored_per_object": censored_per_object,
               "objects": list(by_object), "table": summary_rows,
               "held_per_object": held, "min_held": MIN_HELD,
               "objects_left_out_of_supported": left_out, "table_supported": supported_rows}
    paragraphs = [
        f"{len(good)} of {len(rows)} grasps have a squeeze and a ground truth ({failed} failed "
        "and are listed in results.csv with their status).",
        f"The second average leaves out the objects with fewer than {MIN_HELD} grasps whose "
        f"ground truth is above 0 ({', '.join(left_out) if left_out else 'none here'}): their "
        "correlations rest on too few grasps that held.",
        f"{censored_total} of {len(good)} scored grasps have a censored ground truth (a "
        f"direction held at the cap of {config.shake.max_acceleration:g} m/s^2, so the mean is "
        "a lower bound); the Kendall column for censored data counts a pair whose order that "
        "hides as a tie, the other correlations take the lower bound as the value.",
        PHYSICS_NOTE]
    return Analysis(experiment=ExperimentKind.MONOTONICITY, summary=summary, parameters=parameters,
                    tables=(("Average over objects (Table I)", summary_rows),
                            (f"Average over objects with at least {MIN_HELD} grasps that "
                             "held", supported_rows),
                            ("Per object", per_object_rows),
                            ("Paired differences of the mean Spearman rho", paired_rows)),
                    figures=tuple(figures), paragraphs=tuple(paragraphs), headline_tables=2)


PAIRS = (("q_sec", "q_sec_b1"), ("q_sec_uncapped", "q_sec_b1"), ("epsilon", "epsilon_b1"),
         ("q_sec", "epsilon"), ("q_sec", "volume"), ("q_sec", "q_sec_b3"))
"""Metric pairs (a, b) whose difference of mean Spearman rho the analysis gives with an
interval: the default budget against the paper's B1 (the default is meant to rank at least as
well, docs/metrics.md#ranking), the gravity metric against epsilon and volume (the paper's
claim), and against B3. A pair with a
metric that is not in the run (B1 when it is the budget, B3 when not computed) is left out."""


def _paired_rows(raw: Mapping[str, Mapping[str, np.ndarray]],
                 truth_of: Mapping[str, np.ndarray],
                 metrics: Mapping[str, tuple[str, str, str]], supported: set[str],
                 a: AnalysisConfig) -> list[dict[str, Any]]:
    """One row per pair of :data:`PAIRS`: the difference over every object and over the
    supported ones, each with its paired bootstrap interval (:func:`softgrasp.metrics.
    monotonicity.paired_spearman_difference`)."""
    from softgrasp.metrics.monotonicity import paired_spearman_difference

    rows = []
    for first, second in PAIRS:
        if not (raw.get(first) and raw.get(second)):
            continue
        if not any(np.isfinite(v).any() for v in raw[second].values()):
            continue  # not computed in this run (e.g. B3 off)
        groups = {name: (raw[first][name], raw[second][name], truth_of[name])
                  for name in truth_of}
        every = paired_spearman_difference(groups, bootstrap=a.bootstrap, seed=a.seed,
                                           confidence=a.confidence)
        kept = paired_spearman_difference({n: g for n, g in groups.items() if n in supported},
                                          bootstrap=a.bootstrap, seed=a.seed,
                                          confidence=a.confidence)
        rows.append({"comparison": f"{metrics[first][2]} - {metrics[second][2]}",
                     "objects": every.groups, "spearman_difference": every.difference,
                     "spearman_difference_ci_low": every.ci[0],
                     "spearman_difference_ci_high": every.ci[1],
                     "objects_supported": kept.groups,
                     "spearman_difference_supported": kept.difference,
                     "spearman_difference_supported_ci_low": kept.ci[0],
                     "spearman_difference_supported_ci_high": kept.ci[1]})
    return rows


class Monotonicity(GraspExperiment):
    """Table I / Fig. 4: how each metric ranks grasps against the shake ground truth."""

    kind = ExperimentKind.MONOTONICITY

    def build_tasks(self, config: ExperimentConfig, run_dir: str | os.PathLike
                    ) -> list[Task[GraspPayload]]:
        return build_tasks(config, run_dir)

    def analyse(self, rows: Rows, config: ExperimentConfig) -> Analysis:
        return analyse(rows, config)


EXPERIMENT = Monotonicity()
"""The experiment ``softgrasp run`` runs for ``name = "monotonicity"``."""

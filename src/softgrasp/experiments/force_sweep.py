"""The paper's Figs. 5 and 7: grasp quality against squeeze force, and where it plateaus.

Each grasp is squeezed through the force levels ``squeeze.force_levels`` (default 1, 2, ..., 20 N
total squeeze force, one load step each; no shake) and every metric is computed at every level.

* Fig. 5: per grasp, each metric curve is min-max normalised over the levels
  (``docs/metrics.md#normalisation``); the normalised curves are averaged over the grasps of
  an object, then over objects. The plateau onset of a curve
  (``docs/experiments-protocols.md#plateau-onset``) is the first force from which it stays
  within 1 - ``analysis.plateau_fraction`` (default 5 %) of its value at the last level, for at
  least three levels; a curve still rising at the end has no onset (NaN).
* Fig. 7: the raw Q_sec curves (the run's budget, B1 and B3) of three grasps of one object
  (``sweep.object``, ``sweep.grasps``; default the first object and its first three successful
  grasps), each with its plateau onset, beside the object's weight m g (the cap of Q).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from softgrasp.experiments.budget_columns import metric_column
from softgrasp.experiments.config import ExperimentConfig, ExperimentKind
from softgrasp.experiments.evaluate import candidate_tasks
from softgrasp.experiments.monotonicity import PHYSICS_NOTE
from softgrasp.experiments.payload import GraspPayload
from softgrasp.experiments.protocol import GraspExperiment, Rows
from softgrasp.experiments.results import (
    Analysis,
    FigureKind,
    FigureSpec,
    finite,
    group_by,
    min_max,
    ok_rows,
)
from softgrasp.experiments.runner import Task

DEFAULT_LEVELS = tuple(float(f) for f in range(1, 21))
"""Total squeeze force levels [N] when the configuration gives none."""

def sweep_curves(budget: str) -> dict[str, str]:
    """Label -> curve column of the averaged curves: the run's budget, B1 (the paper), B3."""
    curves = {f"{label} ({b})": metric_column(name, b, curve=True)
              for b in dict.fromkeys((budget, "B1"))
              for name, label in (("epsilon", "epsilon"), ("volume", "volume"),
                                  ("q_sec", "Q_sec"), ("q_dir", "Q_dir"))}
    curves["Q_sec (B3)"] = "curve_q_sec_b3_n"
    return curves


def sweep_config(config: ExperimentConfig) -> ExperimentConfig:
    """``config`` with the default levels filled in and the shake off."""
    import dataclasses

    squeeze = config.squeeze
    if not squeeze.force_levels:
        squeeze = dataclasses.replace(squeeze, force_levels=DEFAULT_LEVELS)
    return dataclasses.replace(config, squeeze=squeeze,
                               shake=dataclasses.replace(config.shake, enabled=False))


def build_tasks(config: ExperimentConfig, run_dir: str | os.PathLike
                ) -> list[Task[GraspPayload]]:
    """One sweep task per candidate grasp of every object."""
    return candidate_tasks(sweep_config(config), run_dir)


PLATEAU_MIN_LEVELS = 3
"""A plateau must span at least this many force levels (else the onset is NaN)."""


def plateau_onset(forces: Sequence[float], values: Sequence[float], fraction: float, *,
                  min_levels: int = PLATEAU_MIN_LEVELS) -> float:
    """Plateau onset [N]: the first force from which every later value stays within
    ``1 - fraction`` (relative) of the last value, provided that band spans at least
    ``min_levels`` levels; NaN if there is no such plateau (e.g. a curve still rising)."""
    f, v = finite(forces), finite(values)
    keep = np.isfinite(f) & np.isfinite(v)
    f, v = f[keep], v[keep]
    if v.size < min_levels or v[-1] <= 0:
        return math.nan
    inside = np.abs(v - v[-1]) <= (1 - fraction) * abs(v[-1])
    outside = np.flatnonzero(~inside)
    start = int(outside[-1]) + 1 if outside.size else 0
    return float(f[start]) if v.size - start >= min_levels else math.nan


def _average_normalised(groups: Mapping[Any, Sequence[Mapping[str, Any]]], column: str,
                        size: int) -> np.ndarray:
    per_object = []
    for group in groups.values():
        curves = [min_max(r[column]) for r in group if len(r.get(column) or []) == size]
        if curves:
            per_object.append(np.nanmean(np.array(curves), axis=0))
    if not per_object:
        return np.full(size, np.nan)
    return np.nanmean(np.array(per_object), axis=0)


def analyse(rows: Sequence[Mapping[str, Any]], config: ExperimentConfig) -> Analysis:
    """Average normalised quality vs force (Fig. 5) and three grasps' curves (Fig. 7)."""
    config = sweep_config(config)
    fraction = config.analysis.plateau_fraction
    levels = [float(f) for f in config.squeeze.force_levels]
    good = ok_rows(rows)
    groups = group_by(good, "object")
    budget = config.metrics.budget
    averages = {label: _average_normalised(groups, column, len(levels))
                for label, column in sweep_curves(budget).items()}
    averages = {label: curve for label, curve in averages.items() if np.isfinite(curve).any()}
    onsets = {label: plateau_onset(levels, curve.tolist(), fraction)
              for label, curve in averages.items()}
    table = [{"metric": label, "plateau_onset_n": onsets[label],
              **{f"{f:g}_n": float(v) for f, v in zip(levels, curve, strict=True)}}
             for label, curve in averages.items()]
    figures = [FigureSpec(
        kind=FigureKind.QUALITY_VS_FORCE, stem="quality_vs_force_average",
        caption=f"Average normalised quality against total squeeze force (x axis, both "
                f"fingers) over {len(good)} grasps on {len(groups)} objects (Fig. 5); "
                f"dotted: plateau onset (within {1 - fraction:.0%} of the final value)",
        args={"forces": levels, "curves": {k: v.tolist() for k, v in averages.items()},
              "title": "average over objects", "plateau_onsets": onsets, "normalise": False,
              "xlabel": "total squeeze force [N]"})]
    chosen_rows: list[dict[str, Any]] = []
    if groups:
        name = config.sweep.object or next(iter(groups))
        group = groups.get(name, [])
        by_index = {int(r["grasp_index"]): r for r in group}
        indices = [i for i in config.sweep.grasps if i in by_index] or sorted(by_index)[:3]
        curves, grasp_onsets = {}, {}
        for i in indices:
            row = by_index[i]
            budgets = {b: metric_column("q_sec", b, curve=True)
                       for b in dict.fromkeys((budget, "B1", "B3"))
                       if row.get(metric_column("q_sec", b, curve=True))}
            for b, column in budgets.items():
                label = f"grasp {i} Q_sec {b}"
                curves[label] = finite(row.get(column) or []).tolist()
                grasp_onsets[label] = plateau_onset(levels, row.get(column) or [], fraction)
            chosen = {"object": name, "grasp_index": i, "weight_n": row["weight_n"]}
            for b, column in budgets.items():
                values = finite(row.get(column) or [])
                chosen[f"q_sec_{b.lower()}_at_max_n"] = values[-1] if values.size else math.nan
                chosen[f"plateau_onset_{b.lower()}_n"] = grasp_onsets[f"grasp {i} Q_sec {b}"]
            chosen_rows.append(chosen)
        if curves:
            figures.append(FigureSpec(
                kind=FigureKind.QUALITY_VS_FORCE, stem=f"quality_vs_force_{name}",
                caption=f"Q_sec [N] of three grasps on {name} against total squeeze force (x axis) "
                        f"(Fig. 7); object weight m g = {group[0]['weight_n']:.3f} N",
                args={"forces": levels, "curves": curves, "title": name,
                      "ylabel": "Q_sec [N]", "plateau_onsets": grasp_onsets,
                      "normalise": False, "xlabel": "total squeeze force [N]"}))
    def at_cap(row: Mapping[str, Any], b: str) -> bool:
        capped, uncapped = (row.get(metric_column("q_sec", b, uncapped=u)) for u in (False, True))
        return capped is not None and uncapped is not None and float(uncapped) > float(capped)

    plateau_rows = []
    for b in dict.fromkeys((budget, "B1", "B3")):
        if not any(row.get(metric_column("q_sec", b)) is not None for row in good):
            continue
        reached = sum(at_cap(row, b) for row in good)
        plateau_rows.append({"budget": b, "grasps": len(good),
                             "reach_m_g_plateau_at_max_force": reached,
                             "fraction": reached / len(good) if good else math.nan})
    return Analysis(
        experiment=ExperimentKind.FORCE_SWEEP,
        summary={"grasps": len(rows), "grasps_ok": len(good), "levels_n": levels,
                 "plateau_onsets_n": onsets, "plateau_reached": plateau_rows},
        parameters={"levels_n": levels, "normalisation": "per grasp min-max over the levels",
                    "average": "grasps of an object, then objects",
                    "plateau_onset": f"first force after which the curve stays within "
                                     f"{1 - fraction:.0%} of its final value, for at least "
                                     f"{PLATEAU_MIN_LEVELS} levels (else none)",
                    "force": "total squeeze force (both fingers)"},
        tables=(("Average normalised quality per force level (Fig. 5)", table),
                ("Chosen grasps (Fig. 7)", chosen_rows),
                ("Grasps whose Q_sec reaches the m g plateau at the largest force", plateau_rows)),
        figures=tuple(figures),
        paragraphs=(PHYSICS_NOTE,))


class ForceSweep(GraspExperiment):
    """Figs. 5 and 7: grasp quality against squeeze force, and where it plateaus."""

    kind = ExperimentKind.FORCE_SWEEP

    def build_tasks(self, config: ExperimentConfig, run_dir: str | os.PathLike
                    ) -> list[Task[GraspPayload]]:
        return build_tasks(config, run_dir)

    def analyse(self, rows: Rows, config: ExperimentConfig) -> Analysis:
        return analyse(rows, config)


EXPERIMENT = ForceSweep()
"""The experiment ``softgrasp run`` runs for ``name = "force_sweep"``."""

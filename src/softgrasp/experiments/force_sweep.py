"""The paper's Figs. 5 and 7: grasp quality against squeeze force, and where it plateaus.

Each grasp is squeezed through the force levels ``squeeze.force_levels`` (default 1, 2, ..., 20 N
total squeeze force, one load step each; no shake) and every metric is computed at every level.

* Fig. 5: per grasp, each metric curve is min-max normalised over the levels
  (``docs/experiments-protocols.md#normalisation``); the normalised curves are averaged over the
  grasps of an object, then over objects. The plateau onset of a curve
  (``docs/experiments-protocols.md#plateau-onset``) is the first force from which it stays
  within 1 - ``analysis.plateau_fraction`` (default 5 %) of its value at the last level, for at
  least three levels; a curve still rising at the end has no onset (NaN).
* Fig. 7: the raw Q_sec (B1 and B3) curves of three grasps of one object (``sweep.object``,
  ``sweep.grasps``; default the first object and its first three successful grasps), each with
  its plateau onset, beside the object's weight m g (the cap of Q).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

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

CURVES = {  # label -> curve column
    "epsilon (B1)": "curve_epsilon_n",
    "volume (B1)": "curve_volume_n6",
    "Q_sec (B1)": "curve_q_sec_n",
    "Q_dir (B1)": "curve_q_dir_n",
    "Q_sec (B3)": "curve_q_sec_b3_n",
}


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
    averages = {label: _average_normalised(groups, column, len(levels))
                for label, column in CURVES.items()}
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
            for budget, column in (("B1", "curve_q_sec_n"), ("B3", "curve_q_sec_b3_n")):
                label = f"grasp {i} Q_sec {budget}"
                curves[label] = finite(row[column]).tolist()
                grasp_onsets[label] = plateau_onset(levels, row[column], fraction)
            chosen_rows.append({
                "object": name, "grasp_index": i, "weight_n": row["weight_n"],
                "q_sec_b1_at_max_n": finite(row["curve_q_sec_n"])[-1],
                "q_sec_b3_at_max_n": finite(row["curve_q_sec_b3_n"])[-1],
                "plateau_onset_b1_n": grasp_onsets[f"grasp {i} Q_sec B1"],
                "plateau_onset_b3_n": grasp_onsets[f"grasp {i} Q_sec B3"]})
        if curves:
            figures.append(FigureSpec(
                kind=FigureKind.QUALITY_VS_FORCE, stem=f"quality_vs_force_{name}",
                caption=f"Q_sec [N] of three grasps on {name} against total squeeze force (x axis) "
                        f"(Fig. 7); object weight m g = {group[0]['weight_n']:.3f} N",
                args={"forces": levels, "curves": curves, "title": name,
                      "ylabel": "Q_sec [N]", "plateau_onsets": grasp_onsets,
                      "normalise": False, "xlabel": "total squeeze force [N]"}))
    capped = {budget: [r for r in good if r.get(f"q_sec{suffix}_uncapped_n") is not None
                       and float(r[f"q_sec{suffix}_uncapped_n"]) > float(r[f"q_sec{suffix}_n"])]
              for budget, suffix in (("B1", ""), ("B3", "_b3"))}
    plateau_rows = [{"budget": b, "grasps": len(good),
                     "reach_m_g_plateau_at_max_force": len(capped[b]),
                     "fraction": len(capped[b]) / len(good) if good else math.nan}
                    for b in ("B1", "B3")]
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

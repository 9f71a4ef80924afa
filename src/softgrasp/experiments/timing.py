"""The paper's Table II: wall time per grasp of the metric and of the ground truth vs mesh size.

For each object and each resolution in ``timing.resolutions`` (~400, 1500, 3000, 5500 vertices),
``timing.grasps_per_resolution`` grasps are squeezed, scored and (with ``shake.enabled``) shaken.
"metric" time = squeeze + metrics (what softgrasp needs to score a grasp); "ground truth" time =
the shake after the squeeze. Medians per resolution are tabled beside the paper's numbers.
Timings depend on the machine and on the worker count (run with ``workers = 1`` for Table II).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from softgrasp.experiments.config import ExperimentConfig, ExperimentKind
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

PAPER_VERTICES = (364, 770, 1198, 2395, 3182, 5573)
PAPER_METRIC_S = (5.0, 7.5, 7.9, 15.6, 35.8, 95.4)
PAPER_GROUND_TRUTH_S = (73.0, 98.0, 199.27, 319.2, 380.7, 685.1)


def build_tasks(config: ExperimentConfig, run_dir: str | os.PathLike
                ) -> list[Task[GraspPayload]]:
    """Tasks for every object x resolution (ids ``<object>-<resolution>-g<i>``)."""
    tasks: list[Task[GraspPayload]] = []
    for resolution in config.timing.resolutions:
        tasks += candidate_tasks(config, run_dir, resolution=resolution,
                                 count=config.timing.grasps_per_resolution,
                                 id_suffix=f"-{resolution}")
    return tasks


def _median(values: Sequence[Any]) -> float:
    v = finite(values)
    v = v[np.isfinite(v)]
    return float(np.median(v)) if v.size else float("nan")


def analyse(rows: Sequence[Mapping[str, Any]], config: ExperimentConfig) -> Analysis:
    """Median wall times per resolution, the paper's numbers, and the Table II figure."""
    good = ok_rows(rows)
    table = []
    for resolution, group in group_by(good, "resolution").items():
        # A grasp that fails pickup has no shake to time: its ground-truth time is left out.
        held = [r for r in group if r.get("pickup_success") is True]
        table.append({
            "resolution": resolution, "grasps": len(group),
            "vertex_count_median": _median([r["vertex_count"] for r in group]),
            "squeeze_s": _median([r["squeeze_wall_time_s"] for r in group]),
            "metrics_s": _median([r["metrics_wall_time_s"] for r in group]),
            "metric_total_s": _median([r["metric_wall_time_s"] for r in group]),
            "ground_truth_grasps": len(held),
            "ground_truth_s": _median([r["shake_wall_time_s"] for r in held]),
            "ground_truth_cpu_s": _median([r.get("shake_cpu_time_s") for r in held]),
            "simulate_cpu_s": _median([r.get("simulate_cpu_time_s") for r in group]),
            "metrics_cpu_s": _median([r.get("metrics_cpu_time_s") for r in group]),
            "newton_iterations": _median([r["newton_iterations_total"] for r in group])})
    table.sort(key=lambda r: r["vertex_count_median"])
    paper = [{"vertex_count": v, "metric_s": m, "ground_truth_s": g}
             for v, m, g in zip(PAPER_VERTICES, PAPER_METRIC_S, PAPER_GROUND_TRUTH_S,
                                strict=True)]
    vertices = [r["vertex_count_median"] for r in table]
    series = {"metric (softgrasp: squeeze + metrics)": [r["metric_total_s"] for r in table]}
    if any(np.isfinite(r["ground_truth_s"]) for r in table):
        series["ground truth (softgrasp shake)"] = [r["ground_truth_s"] for r in table]
    figures = (FigureSpec(
        kind=FigureKind.TIMING, stem="timing",
        caption="Median wall time per grasp against vertex count (Table II); dashed: the "
                "paper's numbers (other hardware and simulator)",
        args={"vertices": vertices, "series": series, "title": "wall time per grasp",
              "reference": {"metric (paper)": [list(PAPER_VERTICES), list(PAPER_METRIC_S)],
                            "ground truth (paper)": [list(PAPER_VERTICES),
                                                     list(PAPER_GROUND_TRUTH_S)]}}),)
    return Analysis(
        experiment=ExperimentKind.TIMING,
        summary={"grasps": len(rows), "grasps_ok": len(good), "table": table,
                 "workers": config.worker_count},
        parameters={"statistic": "median over grasps and objects per resolution",
                    "metric_time": "squeeze (FEM + IPC) + metrics (B1 and B3) of every step",
                    "ground_truth_time": "pickup + shake after the squeeze, over the grasps "
                                         "whose pickup held",
                    "steps": config.squeeze.steps, "workers": config.worker_count},
        tables=(("Wall time per grasp (this machine)", table),
                ("The paper's Table II", paper)),
        figures=figures,
        paragraphs=(f"Measured with {config.worker_count} worker process(es); parallel workers "
                    "share the CPU, so per-grasp times grow with the worker count.",))


class Timing(GraspExperiment):
    """Table II: wall time per grasp of the metric and of the ground truth against mesh size."""

    kind = ExperimentKind.TIMING

    def build_tasks(self, config: ExperimentConfig, run_dir: str | os.PathLike
                    ) -> list[Task[GraspPayload]]:
        return build_tasks(config, run_dir)

    def analyse(self, rows: Rows, config: ExperimentConfig) -> Analysis:
        return analyse(rows, config)


EXPERIMENT = Timing()
"""The experiment ``softgrasp run`` runs for ``name = "timing"``."""

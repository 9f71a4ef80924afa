"""Grasp planning: sample candidates, squeeze and score each, rank, export the best.

mesh (built-in object or tet mesh file) -> ``candidates`` antipodal grasps (default 50) ->
squeeze to the target force with metrics at every load step (no shake) -> rank by ``metric``
(``gravity`` = Q_sec with the configured budget, ``gravity_b3``, ``epsilon`` or ``volume``) ->
the top ``top`` (default 10) as a DefGraspSim grasp file (``top_grasps.h5``, dataset ``poses``)
and as JSON (``top_grasps.json`` poses, ``ranking.json`` with scores). For each grasp also the
smallest squeeze force at which the ranking metric reaches ``quality`` (when given), read from
its load-step curve (resolution: one load step), and the plateau onset of that curve.

Surfaces and scans are turned into tet meshes by the CLI (``softgrasp plan``, through the
``softgrasp mesh`` pipeline) before they get here.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from softgrasp._files import write_text_atomic
from softgrasp.experiments.config import (
    PLAN_METRICS,
    ExperimentConfig,
    PlanConfig,
    ShakeConfig,
    SqueezeConfig,
)
from softgrasp.experiments.evaluate import candidate_tasks, grasp_payload, object_sources
from softgrasp.experiments.force_sweep import plateau_onset
from softgrasp.experiments.results import Analysis, FigureSpec, finite, ok_rows
from softgrasp.experiments.runner import Task

CURVE_OF = {"q_sec_n": "curve_q_sec_n", "q_sec_b3_n": "curve_q_sec_b3_n",
            "epsilon_n": "curve_epsilon_n", "volume_n6": "curve_volume_n6"}



def plan_config(source: str, *, candidates: int = 50, top: int = 10, metric: str = "gravity",
                quality: float | None = None, seed: int = 0, workers: int = 0, steps: int = 10,
                resolution: str = "coarse", grasps: str = "", rolls: int = 4,
                base: ExperimentConfig | None = None) -> ExperimentConfig:
    """The configuration of a planning run on a built-in object name or a tet mesh file.

    ``grasps`` is a grasp file to score instead of sampling ``candidates``; ``rolls`` the rolls
    per contact pair of the sampler.
    """
    from softgrasp.objects import list_objects

    base = base or ExperimentConfig()
    builtin = source in list_objects() and not Path(source).exists()
    return dataclasses.replace(
        base, name="plan", objects=(source,) if builtin else (),
        mesh="" if builtin else str(source), resolution=resolution,
        grasps_per_object=candidates, seed=seed, workers=workers,
        squeeze=dataclasses.replace(base.squeeze, steps=steps),
        shake=ShakeConfig(enabled=False, resolution=base.shake.resolution,
                          max_acceleration=base.shake.max_acceleration),
        plan=PlanConfig(metric=metric, top=top, quality=quality, grasps=str(grasps),
                        rolls=rolls))


def build_tasks(config: ExperimentConfig, run_dir: str | os.PathLike) -> list[Task]:
    """One task per candidate (the shake is off whatever the configuration says).

    Candidates are sampled spread over the surface (distinct contact pairs first, then
    ``plan.rolls`` rolls), or read from ``plan.grasps``.
    """
    config = dataclasses.replace(config, shake=dataclasses.replace(config.shake, enabled=False))
    if config.squeeze.force_levels:
        config = dataclasses.replace(config, squeeze=SqueezeConfig(
            target_force=config.squeeze.target_force, steps=config.squeeze.steps))
    if not config.plan.grasps:
        return candidate_tasks(config, run_dir, sampling={"order": "pairs_first",
                                                          "roll_count": config.plan.rolls})
    from softgrasp.io.grasps import read_grasps

    (source, name), = object_sources(config)
    poses = read_grasps(config.plan.grasps)
    tasks = []
    for index, pose in enumerate(poses):
        task_id = f"{name}-g{index:03d}"
        tasks.append(Task(task_id, grasp_payload(
            config, source=source, resolution=config.resolution, grasp_index=index, pose=pose,
            sampler_seed=-1, run_dir=run_dir, task_id=task_id, object_name=name)))
    return tasks


def min_force_for_quality(row: Mapping[str, Any], column: str, quality: float
                          ) -> tuple[float, float]:
    """Smallest (total squeeze force, mean finger grip force) [N] at which ``column``'s curve
    reaches ``quality``; (NaN, NaN) if it never does."""
    values = finite(row.get(CURVE_OF[column]) or [])
    forces = finite(row.get("curve_force_n") or [])
    grips = finite(row.get("curve_grip_force_n") or [])
    reached = np.flatnonzero(np.isfinite(values) & (values >= quality))
    if reached.size == 0 or values.size != forces.size:
        return math.nan, math.nan
    i = int(reached[0])
    return float(forces[i]), float(grips[i]) if grips.size > i else math.nan


def smallest_force_reaching(trajectory: Any, quality: float, *, metric: str = "q_sec",
                            **metric_options: Any) -> tuple[float, float, int | None]:
    """Smallest force of a squeeze (or force sweep) trajectory at which ``metric`` reaches
    ``quality``.

    Args:
        trajectory: A :class:`~softgrasp.contacts.Trajectory` (e.g. from a force sweep).
        quality: Wanted quality in the metric's unit (N for ``q_sec``, ``q_dir``, ``epsilon``).
        metric: A :class:`~softgrasp.metrics.FrameMetrics` field (``q_sec``, ``q_sec_b3`` (needs
            ``include_b3=True``), ``q_dir``, ``epsilon``, ``volume``).
        **metric_options: Options of :func:`~softgrasp.metrics.frame_metrics`.

    Returns:
        (total squeeze force [N] (the ``applied_force_n`` scalar, else twice the grip force),
        mean finger grip force [N], frame index); (NaN, NaN, None) if it is never reached.
    """
    from softgrasp.metrics.frame import trajectory_metrics

    values = trajectory_metrics(trajectory, **metric_options).column(metric).astype(float)
    grips = np.asarray(trajectory.grip_force, dtype=float)
    totals = np.asarray(trajectory.scalars.get("applied_force_n", 2 * grips), dtype=float)
    reached = np.flatnonzero(np.isfinite(values) & (values >= quality))
    if reached.size == 0:
        return math.nan, math.nan, None
    i = int(reached[0])
    return float(totals[i]), float(grips[i]), i


def rank_rows(rows: Sequence[Mapping[str, Any]], column: str) -> list[Mapping[str, Any]]:
    """Successful rows with a finite ``column``, best (largest) first; ties by task id."""
    good = [r for r in ok_rows(rows) if r.get(column) is not None
            and math.isfinite(float(r[column]))]
    return sorted(good, key=lambda r: (-float(r[column]), str(r["task_id"])))


def ranking(rows: Sequence[Mapping[str, Any]], config: ExperimentConfig) -> list[dict[str, Any]]:
    """The ranking table: every scored grasp with its rank, scores and force to quality."""
    column = PLAN_METRICS[config.plan.metric]
    out = []
    for rank, row in enumerate(rank_rows(rows, column), start=1):
        entry = {"rank": rank, "task_id": row["task_id"], "object": row["object"],
                 "grasp_index": row["grasp_index"], column: float(row[column]),
                 "q_sec_n": row["q_sec_n"], "q_sec_b3_n": row["q_sec_b3_n"],
                 "epsilon_n": row["epsilon_n"], "volume_n6": row["volume_n6"],
                 "weight_n": row["weight_n"], "target_force_n": row["target_force_n"],
                 "plateau_onset_n": plateau_onset(row["curve_force_n"], row[CURVE_OF[column]],
                                                  config.analysis.plateau_fraction)}
        if config.plan.quality is not None:
            total, grip = min_force_for_quality(row, column, config.plan.quality)
            entry["min_squeeze_force_n"] = total
            entry["min_grip_force_n"] = grip
        entry["pose"] = [float(v) for v in row["pose"]] if "pose" in row else None
        out.append(entry)
    return out


def analyse(rows: Sequence[Mapping[str, Any]], config: ExperimentConfig) -> Analysis:
    """The ranking (top ``plan.top`` tabled) and the best grasps' quality against force."""
    column = PLAN_METRICS[config.plan.metric]
    table = ranking(rows, config)
    top = table[:config.plan.top]
    by_id = {r["task_id"]: r for r in rows}
    curves = {f"#{e['rank']} {e['task_id']}": finite(by_id[e["task_id"]][CURVE_OF[column]])
              .tolist() for e in top[:3]}
    forces = finite(by_id[top[0]["task_id"]]["curve_force_n"]).tolist() if top else []
    figures = ()
    if top:
        figures = (FigureSpec(
            kind="quality_vs_force", stem="plan_quality_vs_force",
            caption=f"{column} of the three best grasps against total squeeze force (x axis, both "
                    "fingers)",
            args={"forces": forces, "curves": curves, "title": "best grasps",
                  "ylabel": column, "normalise": False, "xlabel": "total squeeze force [N]"}),)
    shown = [{k: v for k, v in e.items() if k != "pose"} for e in top]
    failed = len(rows) - len(ok_rows(rows))
    return Analysis(
        experiment="plan",
        summary={"candidates": len(rows), "scored": len(table), "failed": failed,
                 "metric": config.plan.metric, "column": column,
                 "best": shown[0] if shown else None},
        parameters={"metric": config.plan.metric, "column": column, "top": config.plan.top,
                    "quality": config.plan.quality, "steps": config.squeeze.steps,
                    "target_force": "DefGraspSim F*" if config.squeeze.target_force is None
                    else config.squeeze.target_force,
                    "force_to_quality": "first load step whose value reaches the quality"},
        tables=((f"Top {len(top)} of {len(table)} scored grasps by {column}", shown),),
        figures=figures,
        paragraphs=(f"{len(table)} of {len(rows)} candidates were squeezed and scored "
                    f"({failed} failed; see results.csv).",))


def finish(run_dir: str | os.PathLike, rows: Sequence[Mapping[str, Any]],
           config: ExperimentConfig) -> dict[str, Path]:
    """Export the top grasps: ``top_grasps.h5`` (DefGraspSim), ``top_grasps.json`` and
    ``ranking.json`` (every scored grasp with its scores)."""
    from softgrasp.io.grasps import write_grasps

    run_dir = Path(run_dir)
    table = ranking(rows, config)
    top = table[:config.plan.top]
    written = {"ranking": write_text_atomic(run_dir / "ranking.json", json.dumps(
        {"metric": config.plan.metric, "column": PLAN_METRICS[config.plan.metric],
         "quality": config.plan.quality, "grasps": table}, indent=1, allow_nan=True))}
    if top:
        poses = np.array([e["pose"] for e in top], dtype=float)
        for suffix in (".h5", ".json"):
            path = run_dir / f"top_grasps{suffix}"
            write_grasps(path, poses)
            written[f"top_grasps{suffix}"] = path
    return written

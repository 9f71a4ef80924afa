"""Grasp planning: sample candidates, squeeze and score each, rank, lift the best, export them.

mesh (built-in object or tet mesh file) -> ``candidates`` antipodal grasps (default 50) ->
squeeze to the target force with metrics at every load step (no shake) -> the damage measures
at the target force (:mod:`softgrasp.metrics.damage`) -> grasps over ``plan.max_stress`` or
``plan.max_deformation`` are excluded -> rank the rest by ``metric`` (``gravity`` = Q_sec with
the configured budget (BF by default) without the weight cap, ``gravity_b1`` the paper's B1,
``gravity_b3``, ``epsilon`` or ``volume``) -> with ``plan.pickup`` the top
``top`` grasps are squeezed again and lifted under gravity (the shake test's pickup), which says
whether each holds -> the top ``top`` as a DefGraspSim grasp file (``top_grasps.h5``, dataset
``poses``) and as JSON (``top_grasps.json`` poses, ``ranking.json`` with scores, strict JSON).
For each grasp also the smallest squeeze force at which the ranking metric reaches ``quality``
(when given), read from its load-step curve (resolution: one load step), and the plateau onset
of that curve.

Surfaces and scans are turned into tet meshes by the CLI (``softgrasp plan``, through the
``softgrasp mesh`` pipeline) before they get here.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from softgrasp._files import write_text_atomic
from softgrasp.constants import (
    DIRECTION_COUNT,
    SHAKE_MAX_ACCELERATION,
    SHAKE_RELATIVE_RESOLUTION,
    SHAKE_RESOLUTION,
    SHAKE_TIME_STEP,
)
from softgrasp.experiments.budget_columns import curve_of, metric_column, plan_column
from softgrasp.experiments.columns import column, format_value, is_missing, strict
from softgrasp.experiments.config import (
    ExperimentConfig,
    ExperimentKind,
    PlanConfig,
    SqueezeConfig,
)
from softgrasp.experiments.evaluate import (
    SETTLE_DIR,
    candidate_tasks,
    evaluate_grasp,
    grasp_payload,
    object_sources,
)
from softgrasp.experiments.force_sweep import plateau_onset
from softgrasp.experiments.payload import GraspPayload
from softgrasp.experiments.protocol import GraspExperiment, Rows
from softgrasp.experiments.results import Analysis, FigureKind, FigureSpec, finite, ok_rows
from softgrasp.experiments.runner import Task, TaskStatus, run_tasks
from softgrasp.experiments.table import write_csv
from softgrasp.ground_truth import PickupReason
from softgrasp.sampling.antipodal import PLAN_CLEARANCE


def ranked_columns(budget: str) -> tuple[str, ...]:
    """Columns of the ranked table after the ranking metric (which comes first and once): Q_sec
    of the run's budget (capped, uncapped, over the weight), the paper's Q_sec (B1), Q_sec (B3),
    epsilon and volume of the run's budget, the damage measures, the plateau onset."""
    tag = budget.lower()
    return tuple(dict.fromkeys((
        metric_column("q_sec", budget), metric_column("q_sec", budget, uncapped=True),
        f"q_sec_{tag}_over_weight", metric_column("q_sec", "B1"), "q_sec_b3_n",
        metric_column("epsilon", budget), metric_column("volume", budget),
        "peak_von_mises_pa", "max_deformation_m", "plateau_onset_n")))


def ranking_column(config: ExperimentConfig) -> str:
    """The result column ``config.plan.metric`` ranks by (``budget_columns.plan_column``)."""
    return plan_column(config.plan.metric, config.metrics.budget)

KEPT_COLUMNS = ("object", "grasp_index", "weight_n", "target_force_n", "mean_von_mises_pa",
                "mean_deformation_m", "strain_energy_j", "q_dir_b3_uncapped_n")
"""Further columns kept in ``ranking.json`` (constant per object, or detail)."""

LIMITS = {"max_stress": ("peak_von_mises_pa", "--max-stress"),
          "max_deformation": ("max_deformation_m", "--max-deformation")}
"""PlanConfig limit -> (result column it bounds, CLI flag)."""

PICKUP_DIR = "pickup"
"""Sub-folder of the run directory with the pickup tasks of the top grasps (resumable)."""

PICKUP_COLUMNS = ("pickup_success", "pickup_reason", "pickup_sag_m")

PICKUP_REASONS: dict[str, str] = {PickupReason.LOST_CONTACT: "a finger lost contact",
                                  PickupReason.DIVERGED: "no equilibrium"}
"""How a plan's sentence names the reason a lifted grasp dropped (others: their value)."""


def plan_config(source: str, *, candidates: int = 50, top: int = 10, metric: str = "gravity",
                quality: float | None = None, seed: int = 0, workers: int = 0, steps: int = 10,
                resolution: str = "coarse", max_stress: float | None = None,
                max_deformation: float | None = None, pickup: bool = True, grasps: str = "",
                rolls: int = 4, base: ExperimentConfig | None = None) -> ExperimentConfig:
    """The configuration of a planning run on a built-in object name or a tet mesh file.

    ``grasps`` is a grasp file to score instead of sampling ``candidates``; ``rolls`` the rolls
    per contact pair of the sampler.
    """
    from softgrasp.objects import list_objects

    base = base or ExperimentConfig()
    builtin = source in list_objects() and not Path(source).exists()
    return dataclasses.replace(
        base, name=ExperimentKind.PLAN, objects=(source,) if builtin else (),
        mesh="" if builtin else str(source), resolution=resolution,
        grasps_per_object=candidates, seed=seed, workers=workers,
        squeeze=dataclasses.replace(base.squeeze, steps=steps),
        shake=dataclasses.replace(base.shake, enabled=False),
        plan=PlanConfig(metric=metric, top=top, quality=quality, max_stress=max_stress,
                        max_deformation=max_deformation, pickup=pickup, grasps=str(grasps),
                        rolls=rolls))


def _squeeze_only(config: ExperimentConfig) -> ExperimentConfig:
    config = dataclasses.replace(config, shake=dataclasses.replace(config.shake, enabled=False))
    if config.squeeze.force_levels:
        config = dataclasses.replace(config, squeeze=SqueezeConfig(
            target_force=config.squeeze.target_force, steps=config.squeeze.steps))
    return config


def build_tasks(config: ExperimentConfig, run_dir: str | os.PathLike
                ) -> list[Task[GraspPayload]]:
    """One task per candidate (the shake is off whatever the configuration says).

    Candidates are sampled spread over the surface of the object as it rests on the platform
    (distinct contact pairs first, then ``plan.rolls`` rolls), or read from ``plan.grasps``.
    """
    config = _squeeze_only(config)
    if not config.plan.grasps:
        return candidate_tasks(config, run_dir, sampling={"order": "pairs_first",
                                                          "roll_count": config.plan.rolls,
                                                          "clearance": PLAN_CLEARANCE},
                               on_rest_state=True)
    from softgrasp.io.grasps import read_grasps

    (source, name), = object_sources(config)
    poses = read_grasps(config.plan.grasps)
    tasks: list[Task[GraspPayload]] = []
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
    values = finite(row.get(curve_of(column)) or [])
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


def _number(row: Mapping[str, Any], name: str) -> float:
    value = row.get(name)
    if is_missing(value) or isinstance(value, bool | str):
        return math.nan
    return float(value)


def scored_rows(rows: Sequence[Mapping[str, Any]], column: str) -> list[Mapping[str, Any]]:
    """Successful rows with a finite ``column``."""
    return [r for r in ok_rows(rows) if math.isfinite(_number(r, column))]


def limit_violations(row: Mapping[str, Any], plan: PlanConfig) -> list[str]:
    """The limits of ``plan`` that ``row`` exceeds, e.g. ``["--max-stress 10 kPa"]``. A grasp
    whose measure is unknown (NaN) while a limit is set exceeds it: it cannot be shown to be
    within."""
    out = []
    for name, (measure, flag) in LIMITS.items():
        limit = getattr(plan, name)
        if limit is None:
            continue
        value = _number(row, measure)
        if not value <= limit:  # NaN counts as over
            out.append(f"{flag} {format_value(measure, float(limit))} {column(measure).unit}")
    return out


def rank_rows(rows: Sequence[Mapping[str, Any]], column: str,
              plan: PlanConfig | None = None) -> list[Mapping[str, Any]]:
    """Scored rows within the limits of ``plan``, best (largest ``column``) first; ties by task
    id."""
    good = [r for r in scored_rows(rows, column) if plan is None or not limit_violations(r, plan)]
    return sorted(good, key=lambda r: (-float(r[column]), str(r["task_id"])))


def ranking(rows: Sequence[Mapping[str, Any]], config: ExperimentConfig) -> list[dict[str, Any]]:
    """The ranking table: every scored grasp within the limits with its rank, scores, damage,
    force to quality, the pickup outcome (if lifted) and its pose."""
    column = ranking_column(config)
    out = []
    for rank, row in enumerate(rank_rows(rows, column, config.plan), start=1):
        entry: dict[str, Any] = {"rank": rank, "task_id": row["task_id"],
                                 column: float(row[column])}
        for name in ranked_columns(config.metrics.budget):
            if name != column and name in row:
                entry[name] = row[name]
        entry["plateau_onset_n"] = plateau_onset(row.get("curve_force_n") or [],
                                                 row.get(curve_of(column)) or [],
                                                 config.analysis.plateau_fraction)
        if config.plan.quality is not None:
            total, grip = min_force_for_quality(row, column, config.plan.quality)
            entry["min_squeeze_force_n"] = total
            entry["min_grip_force_n"] = grip
        if row.get("pickup_success") is not None:
            entry["pickup_success"] = bool(row["pickup_success"])
            entry["pickup_reason"] = row.get("pickup_reason", "")
        for name in KEPT_COLUMNS:
            entry.setdefault(name, row.get(name))
        entry["pose"] = [float(v) for v in row["pose"]] if row.get("pose") else None
        out.append(entry)
    return out


def excluded(rows: Sequence[Mapping[str, Any]], config: ExperimentConfig
             ) -> list[dict[str, Any]]:
    """Scored grasps left out of the ranking by a limit, with the limit and their measures."""
    column = ranking_column(config)
    out = []
    for row in scored_rows(rows, column):
        over = limit_violations(row, config.plan)
        if over:
            out.append({"task_id": row["task_id"], "excluded_by": "; ".join(over),
                        column: float(row[column]),
                        "peak_von_mises_pa": row.get("peak_von_mises_pa"),
                        "max_deformation_m": row.get("max_deformation_m")})
    return sorted(out, key=lambda e: (-e[column], e["task_id"]))


def failures(rows: Sequence[Mapping[str, Any]], config: ExperimentConfig
             ) -> list[dict[str, Any]]:
    """Candidates without a score and why: a failed simulation (its message) or a ranking
    metric that is undefined at the target force."""
    column = ranking_column(config)
    out = []
    for row in rows:
        if row.get("status", TaskStatus.OK) != TaskStatus.OK:
            why = str(row.get("message") or row.get("status"))
        elif not math.isfinite(_number(row, column)):
            never = not _number(row, "target_frame") >= 0
            why = (f"{column} undefined: the squeeze never reached the target force" if never
                   else f"{column} undefined at the target force")
        else:
            continue
        entry = {"task_id": row["task_id"], "status": row.get("status", TaskStatus.OK),
                 "message": why}
        for name in ("contact_count", "reached_force_n"):
            if not is_missing(row.get(name)):
                entry[name] = row[name]
        out.append(entry)
    return out


def sentence(entry: Mapping[str, Any], config: ExperimentConfig) -> str:
    """One plain sentence about a ranked grasp (its pickup, quality against the weight, force
    to the asked quality, damage)."""
    column = ranking_column(config)
    weight = _number(entry, "weight_n")
    force = _number(entry, "target_force_n")
    parts = []
    held = entry.get("pickup_success")
    if held is True:
        parts.append("held when lifted in simulation"
                     + (" after it settled into a new position"
                        if entry.get("pickup_reason") == PickupReason.SETTLED else ""))
    elif held is False:
        reason = PICKUP_REASONS.get(str(entry.get("pickup_reason")),
                                    str(entry.get("pickup_reason") or "failed"))
        parts.append(f"dropped when lifted in simulation ({reason})")
    value = float(entry[column])
    label, unit = column_label(column), column_unit(column)
    at = f"at {format_value('target_force_n', force)} N total squeeze force"
    if column.endswith("_n") and math.isfinite(weight) and weight > 0:
        parts.append(f"{label} = {format_value(column, value)} N, {100 * value / weight:.3g} % "
                     f"of its weight ({format_value('weight_n', weight)} N), {at}")
    else:
        parts.append(f"{label} = {format_value(column, value)} {unit} {at}")
    if config.plan.quality is not None:
        total = _number(entry, "min_squeeze_force_n")
        target = f"{config.plan.quality:g} {unit}".strip()
        parts.append(f"reaches {target} at {format_value('min_squeeze_force_n', total)} N"
                     if math.isfinite(total) else f"never reaches {target}")
    stress, deformation = _number(entry, "peak_von_mises_pa"), _number(entry, "max_deformation_m")
    if math.isfinite(stress) and math.isfinite(deformation):
        parts.append(f"peak stress {format_value('peak_von_mises_pa', stress)} kPa, "
                     f"deformation up to {format_value('max_deformation_m', deformation)} mm")
    text = "; ".join(parts)
    return f"#{entry['rank']} {entry['task_id']}: {text[0].upper()}{text[1:]}."


def object_of(row: Mapping[str, Any]) -> str:
    """The object of a row; a failed task's row has only its id (``<object>-g<index>``)."""
    name = row.get("object")
    return str(name) if name else str(row.get("task_id", "")).rsplit("-g", 1)[0]


def column_label(name: str) -> str:
    """The human label of a column."""
    return column(name).label


def column_unit(name: str) -> str:
    """The display unit of a column."""
    return column(name).unit


def _shown(entry: Mapping[str, Any]) -> dict[str, Any]:
    hidden = {"pose", "pickup_reason", *KEPT_COLUMNS}
    return {k: v for k, v in entry.items() if k not in hidden}


def analyse(rows: Sequence[Mapping[str, Any]], config: ExperimentConfig) -> Analysis:
    """The ranking (top ``plan.top`` tabled, one sentence each), exclusions by limit, failed
    candidates, and the best grasps' quality against force."""
    column = ranking_column(config)
    table = ranking(rows, config)
    top = table[:config.plan.top]
    over = excluded(rows, config)
    failed = failures(rows, config)
    by_id = {r["task_id"]: r for r in rows}
    curves = {f"#{e['rank']} {e['task_id']}": finite(by_id[e["task_id"]][curve_of(column)])
              .tolist() for e in top[:3]}
    forces = finite(by_id[top[0]["task_id"]]["curve_force_n"]).tolist() if top else []
    label = column_label(column)
    figures = ()
    if top:
        figures = (FigureSpec(
            kind=FigureKind.QUALITY_VS_FORCE, stem="plan_quality_vs_force",
            caption=f"{label} of the three best grasps against the total squeeze force of both "
                    "fingers", args={"forces": forces, "curves": curves, "title": "best grasps",
                                     "ylabel": f"{label} [{column_unit(column)}]",
                                     "normalise": False, "xlabel": "total squeeze force [N]"}),)
    sentences = [{"task_id": e["task_id"], "rank": e["rank"], "text": sentence(e, config)}
                 for e in top]
    lifted = [e for e in top if "pickup_success" in e]
    held = sum(bool(e["pickup_success"]) for e in lifted)
    objects = sorted({object_of(r) for r in rows})
    paragraphs = []
    if top:
        paragraphs.append(f"Best grasp: {sentences[0]['text']}")
    else:
        paragraphs.append("No grasp could be ranked: every candidate failed or exceeded a "
                          "limit (see below).")
    weight = _number(top[0], "weight_n") if top else math.nan
    counts = (f"{len(rows)} candidates on {', '.join(objects)}: {len(table)} ranked by {label}, "
              f"{len(over)} over a limit, {len(failed)} without a score")
    if math.isfinite(weight):
        force = format_value("target_force_n", _number(top[0], "target_force_n"))
        counts += (f"; the object weighs {format_value('weight_n', weight)} N and every grasp "
                   f"is scored at {force} N total squeeze force")
    paragraphs.append(counts + ".")
    if lifted:
        paragraphs.append(f"{held} of the top {len(lifted)} held when lifted in simulation "
                          "(squeeze, then the platform removed under gravity, as in the shake "
                          "test's pickup).")
    shown = [_shown(e) for e in top]
    if shown and all(is_missing(e.get("plateau_onset_n")) for e in shown):
        shown = [{k: v for k, v in e.items() if k != "plateau_onset_n"} for e in shown]
        paragraphs.append(f"No shown grasp's {label} levels off before the target force (it "
                          "still rises), so the table gives no plateau onset.")
    tables: list[tuple[str, Sequence[Mapping[str, Any]]]] = [
        (f"Top {len(top)} of {len(table)} ranked grasps by {label}", shown)]
    if over:
        tables.append((f"Excluded by a limit ({len(over)})", over))
    if failed:
        tables.append((f"Candidates without a score ({len(failed)})", failed))
    summary = {"candidates": len(rows), "scored": len(table) + len(over),
               "ranked": len(table), "excluded": len(over), "failed": len(failed),
               "metric": config.plan.metric, "column": column,
               "best": shown[0] if shown else None, "sentences": sentences,
               "lifted": len(lifted), "held": held,
               "limits": {name: getattr(config.plan, name) for name in LIMITS}}
    return Analysis(
        experiment=ExperimentKind.PLAN, summary=summary,
        parameters={"metric": config.plan.metric, "column": column, "top": config.plan.top,
                    "quality": config.plan.quality, "steps": config.squeeze.steps,
                    "target_force": "DefGraspSim F*" if config.squeeze.target_force is None
                    else config.squeeze.target_force,
                    "force_to_quality": "first load step whose value reaches the quality",
                    "max_stress_pa": config.plan.max_stress,
                    "max_deformation_m": config.plan.max_deformation,
                    "pickup": "the top grasps squeezed again and lifted under gravity"
                    if config.plan.pickup else "off"},
        tables=tuple(tables), figures=figures, paragraphs=tuple(paragraphs), headline_tables=1)


@dataclasses.dataclass(frozen=True)
class PickupOutcome:
    """The ground truth of a squeeze followed by the pickup alone (no shake directions), in the
    shape :func:`~softgrasp.experiments.evaluate.evaluate_grasp` reads."""

    pickup: Any
    cpu_time_s: float
    failure_accelerations: tuple[float, ...] = (math.nan,) * DIRECTION_COUNT
    mean: float = math.nan
    minimum: float = math.nan
    statuses: tuple[str, ...] = ()

    @property
    def pickup_success(self) -> bool:
        return bool(self.pickup.success)


def squeeze_and_pickup(mesh, material, grasp, *, target_force, steps, levels, settings=None,
                       shake=False, max_acceleration=SHAKE_MAX_ACCELERATION,
                       resolution=SHAKE_RESOLUTION, relative_resolution=SHAKE_RELATIVE_RESOLUTION,
                       criterion="slip-onset", time_step=SHAKE_TIME_STEP, ladder=(),
                       callback=None, settle_cache=None):
    """A ``simulate`` for :func:`evaluate_grasp`: the same squeeze as planning (from the
    object's rest state, settled once per object), then the pickup under gravity with the
    squeeze force held (the shake's options are accepted and not used)."""
    from softgrasp.experiments.evaluate import settled_object
    from softgrasp.sim.protocols import ProtocolSqueeze
    from softgrasp.sim.scene import Gripper, Scene
    from softgrasp.sim.settings import SolverSettings
    from softgrasp.sim.shake import run_pickup
    from softgrasp.sim.simulator import Simulator

    settings = SolverSettings() if settings is None else settings
    settled = settled_object(mesh, material, settings, settle_cache)
    sim = Simulator(Scene(mesh, material, grasp, Gripper()), settings)
    sim.set_state(settled.state(sim.model), sim.control)
    protocol = ProtocolSqueeze(target_force=target_force, steps=steps, levels=levels,
                               settle=False)
    trajectory = protocol.run(sim, callback=callback)
    start = time.process_time()
    held = run_pickup(sim, squeeze_force=protocol.force_levels(sim)[-1])
    return trajectory, PickupOutcome(held, time.process_time() - start)


def evaluate_pickup(task: Task[GraspPayload]) -> dict[str, Any]:
    """The runner's ``evaluate`` of a pickup task (module level, so workers can run it)."""
    row = evaluate_grasp(task, simulate=squeeze_and_pickup)
    return {k: row.get(k) for k in ("object", "grasp_index", "pickup_success", "pickup_reason",
                                    "target_force_n")}


def pickup_tasks(config: ExperimentConfig, rows: Sequence[Mapping[str, Any]], *,
                 settle_cache: str | os.PathLike | None = None) -> list[Task[GraspPayload]]:
    """One pickup task per row (no trajectory saved); ``settle_cache`` is the run's folder of
    settled objects (the candidates' squeezes settled them already)."""
    config = _squeeze_only(config)
    tasks = []
    for r in rows:
        payload = grasp_payload(
            config, source=str(r["source"]), resolution=str(r["resolution"]),
            grasp_index=int(r["grasp_index"]), pose=r["pose"],
            sampler_seed=int(r["sampler_seed"]), run_dir=None, task_id=str(r["task_id"]),
            object_name=str(r["object"]))
        payload = dataclasses.replace(
            payload, settle_cache="" if settle_cache is None else str(settle_cache))
        tasks.append(Task(str(r["task_id"]), payload))
    return tasks


def lift_top(run_dir: str | os.PathLike, rows: Sequence[Mapping[str, Any]],
             config: ExperimentConfig, *, progress: bool | None = None
             ) -> list[dict[str, Any]]:
    """Squeeze the top ``plan.top`` ranked grasps again and lift them; returns ``rows`` with
    ``pickup_success`` / ``pickup_reason`` filled in for those. Results are kept under
    ``run_dir/pickup/tasks`` (a resumed run skips them)."""
    top = ranking(rows, config)[:config.plan.top]
    by_id = {r["task_id"]: r for r in rows}
    tasks = pickup_tasks(config, [by_id[e["task_id"]] for e in top],
                         settle_cache=Path(run_dir) / SETTLE_DIR)
    if not tasks:
        return [dict(r) for r in rows]
    progress = sys.stderr.isatty() if progress is None else progress
    outcomes = run_tasks(tasks, evaluate_pickup, Path(run_dir) / PICKUP_DIR,
                         workers=min(config.worker_count, len(tasks)), progress=progress,
                         description="lifting the top grasps")
    lifted = {o["task_id"]: o for o in outcomes}
    merged = []
    for row in rows:
        row = dict(row)
        outcome = lifted.get(row["task_id"])
        if outcome is not None:
            if outcome.get("status", TaskStatus.OK) == TaskStatus.OK:
                row["pickup_success"] = bool(outcome["pickup_success"])
                row["pickup_reason"] = str(outcome.get("pickup_reason", ""))
            else:  # the second squeeze failed: the outcome is unknown
                row["pickup_success"] = None
                row["pickup_reason"] = f"not lifted: {outcome.get('message', '')}"
        merged.append(row)
    return merged


def finish(run_dir: str | os.PathLike, rows: Sequence[Mapping[str, Any]],
           config: ExperimentConfig) -> dict[str, Path]:
    """Lift the top grasps (``plan.pickup``), then export: ``top_grasps.h5`` (DefGraspSim),
    ``top_grasps.json``, ``ranking.json`` (every ranked grasp with its scores and sentence,
    plus the excluded and failed candidates; strict JSON) and, after a pickup, the updated
    ``results.csv`` and ``analysis.json``."""
    from softgrasp.experiments.table import columns_of
    from softgrasp.io.grasps import write_grasps

    run_dir = Path(run_dir)
    written: dict[str, Path] = {}
    if config.plan.pickup:
        rows = lift_top(run_dir, rows, config)
        columns = list(dict.fromkeys([*columns_of(rows), *PICKUP_COLUMNS[:2]]))
        written["results"] = write_csv(run_dir / "results.csv", rows, columns)
        analysis = analyse(rows, config)
        written["analysis"] = write_text_atomic(run_dir / "analysis.json", analysis.to_json())
    table = ranking(rows, config)
    for entry in table[:config.plan.top]:
        entry["sentence"] = sentence(entry, config)
    top = table[:config.plan.top]
    written["ranking"] = write_text_atomic(run_dir / "ranking.json", json.dumps(strict(
        {"metric": config.plan.metric, "column": ranking_column(config),
         "quality": config.plan.quality,
         "limits": {name: getattr(config.plan, name) for name in LIMITS},
         "grasps": table, "excluded": excluded(rows, config),
         "failed": failures(rows, config)}), indent=1, allow_nan=False))
    if top:
        poses = np.array([e["pose"] for e in top], dtype=float)
        for suffix in (".h5", ".json"):
            path = run_dir / f"top_grasps{suffix}"
            write_grasps(path, poses)
            written[f"top_grasps{suffix}"] = path
    return written


class Plan(GraspExperiment):
    """Rank the candidates of one object, lift the best, export them (``softgrasp plan``)."""

    kind = ExperimentKind.PLAN

    def build_tasks(self, config: ExperimentConfig, run_dir: str | os.PathLike
                    ) -> list[Task[GraspPayload]]:
        return build_tasks(config, run_dir)

    def analyse(self, rows: Rows, config: ExperimentConfig) -> Analysis:
        return analyse(rows, config)

    def finish(self, run_dir: Path, rows: Rows, config: ExperimentConfig) -> Mapping[str, Path]:
        return finish(run_dir, rows, config)


EXPERIMENT = Plan()
"""The experiment ``softgrasp run`` runs for ``name = "plan"``."""

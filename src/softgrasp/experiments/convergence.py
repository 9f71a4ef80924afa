"""Mesh convergence: the same grasps at several resolutions of the built-in objects.

``softgrasp run convergence`` (``configs/convergence.toml``; the CI size ``convergence_ci``).
Per object, ``grasps_per_object`` antipodal candidates are sampled **once**, on the first (the
coarsest) resolution of ``convergence.resolutions``, and every pose is simulated unchanged at
every resolution, squeezed to one target force per object (``squeeze.target_force``, or
DefGraspSim's F* of the coarsest mesh: a finer mesh's volume, hence its F*, differs by up to 5 %).
A pose is "the same grasp" on every mesh when the closing line through its grasp centre meets
every mesh's surface where it meets the sampling mesh's, within :data:`SAME_GRASP_TOLERANCE` of the
sampling mesh's size (:func:`closing_line_contacts`; a candidate that fails is replaced by the
next one and logged); after the squeeze the analysis tables how far each finger's patch centre
lies from the finest mesh's. The ground truth (pickup and shake) runs at the resolutions of
``convergence.shake_resolutions`` only, since it costs minutes per grasp at the finest meshes.

Per grasp, quantity q (:func:`quantities`) and resolution, with the mesh size h = the median tet
edge length (:func:`softgrasp.experiments.patch.mesh_size`):

* the **relative change** between successive resolutions, (q_b - q_a) / |q_a|;
* the **observed order of convergence** p from three successive resolutions (h1 > h2 > h3), the
  root of (h1^p - h2^p) / (h2^p - h3^p) = (q1 - q2) / (q2 - q3) (:func:`observed_order`; the
  refinement ratios differ, so it is solved, not read off a logarithm), with the
  :class:`Behaviour` of the three values;
* the **Richardson-extrapolated limit** from the three finest resolutions at which the quantity
  has values (the ground truth's are the finest of ``shake_resolutions``; the order reported
  beside the limit comes from the same three, named in ``order_from``),
  q0 = q3 + (q3 - q2) / ((h2 / h3)^p - 1), where they converge monotonically (p > 0), and the
  finest value's relative distance to it.

The tables give these per grasp and their median / max over the grasps per quantity; the figures
draw each quantity against h (relative to its value on the finest mesh that has one) and the
relative difference from it against h on log-log axes
(``docs/experiments-protocols.md#convergence``).
"""

from __future__ import annotations

import dataclasses
import enum
import logging
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from softgrasp.errors import InvalidConfigError
from softgrasp.experiments.budget_columns import metric_column
from softgrasp.experiments.config import ExperimentConfig, ExperimentKind
from softgrasp.experiments.evaluate import candidate_tasks, load_mesh
from softgrasp.experiments.payload import GraspPayload
from softgrasp.experiments.protocol import GraspExperiment, Rows
from softgrasp.experiments.results import Analysis, FigureKind, FigureSpec, ok_rows
from softgrasp.experiments.runner import Task
from softgrasp.geometry.mesh import TetMesh
from softgrasp.objects.catalogue import Resolution

logger = logging.getLogger(__name__)

CHANGE_TOLERANCE = 0.05
"""Relative change between successive resolutions under which the tables call a quantity
converged (issue 15's goal for the default-budget metrics from medium to fine)."""

SAME_GRASP_TOLERANCE = 0.25
"""A pose is the same grasp on a finer mesh when both closing-line contacts lie within this
fraction of the sampling mesh's size h of the sampling mesh's contacts (a quarter element: the
finer mesh's surface lies outside the inscribed coarse one by its sag, h^2 / (8 R) on a radius R,
a tenth of h or less on the catalogue's shapes)."""

SPARE_CANDIDATES = 2
"""Candidates sampled per wanted grasp, so that those that are not the same grasp on every mesh
can be replaced (the sampler's first candidates do not change when more are asked for)."""

ORDER_BRACKET = (-20.0, 20.0)
"""The observed order is searched in this interval; outside it, it is reported as NaN."""


class Behaviour(enum.StrEnum):
    """How three successive values q1, q2, q3 (coarse to fine) behave."""

    MONOTONE = "monotone"
    """The differences keep their sign and shrink: p > 0, a Richardson limit exists."""
    DIVERGING = "diverging"
    """The differences keep their sign but do not shrink fast enough: p <= 0."""
    OSCILLATING = "oscillating"
    """The differences change sign: no order (scatter, not a trend)."""
    EXACT = "exact"
    """No change at all (e.g. a metric that is 0 on every mesh)."""
    MISSING = "missing"
    """A value is missing (a failed squeeze, no ground truth at that resolution)."""


def quantities(budget: str, rows: Sequence[Mapping[str, Any]] = ()) -> dict[str, str]:
    """Column -> label of the quantities compared: the squeeze (finger displacement, contact
    area, contact count), every metric with the run's budget (Q_sec also uncapped) and with B1,
    B3's Q_sec and the ground truth where ``rows`` have values for them."""
    out = {"closing_displacement_m": "finger displacement", "contact_area_m2": "contact area",
           "contact_count": "contacts"}
    for b in dict.fromkeys((budget, "B1")):
        out.update({metric_column("epsilon", b): f"epsilon ({b})",
                    metric_column("volume", b): f"GWS volume ({b})",
                    metric_column("q_sec", b): f"Q_sec ({b})",
                    metric_column("q_dir", b): f"Q_dir ({b})"})
        if b == budget:
            out[metric_column("q_sec", b, uncapped=True)] = f"Q_sec uncapped ({b})"
    optional = {"q_sec_b3_n": "Q_sec (B3)", "linear_instability_m_s2": "linear instability"}
    for column, label in optional.items():
        if any(_finite(r.get(column)) for r in rows):
            out[column] = label
    return out


def _finite(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


# ------------------------------------------------------------------------ tasks
def closing_line_contacts(mesh: TetMesh, pose: Sequence[float]) -> NDArray[np.float64]:
    """Where each finger's closing line first meets ``mesh``'s surface [m], shape (2, 3).

    The line runs through the grasp centre along the closing axis; finger 0 comes from the -x
    side of the grasp frame, finger 1 from the +x side, both from the open gripper's pads. A
    row is NaN when that ray misses the surface.
    """
    import trimesh

    from softgrasp.geometry.gripper import GripperGeometry
    from softgrasp.geometry.transforms import pose_to_matrix

    gripper = GripperGeometry()
    X = pose_to_matrix(pose)
    axis = X[:3, 0]
    centre = X[:3, :3] @ np.array([0.0, 0.0, gripper.standoff]) + X[:3, 3]
    half = gripper.max_opening / 2
    origins = np.array([centre - half * axis, centre + half * axis])
    directions = np.array([axis, -axis])
    surface = trimesh.Trimesh(mesh.rest_positions, mesh.surface_faces, process=False)
    points, rays, _ = surface.ray.intersects_location(origins, directions, multiple_hits=True)
    hits = np.full((2, 3), math.nan)
    nearest = np.full(2, math.inf)
    for point, ray in zip(points, rays, strict=True):
        distance = float((point - origins[ray]) @ directions[ray])
        if 0 <= distance < nearest[ray]:
            nearest[ray], hits[ray] = distance, point
    return hits


def _same_grasp(meshes: Mapping[Resolution, TetMesh], base: Resolution,
                pose: Sequence[float]) -> tuple[bool, float]:
    """Whether ``pose`` meets every mesh where it meets ``meshes[base]``, and the largest offset
    of a closing-line contact from the base mesh's [m]."""
    from softgrasp.experiments.patch import mesh_size

    reference = closing_line_contacts(meshes[base], pose)
    if not np.isfinite(reference).all():
        return False, math.nan
    worst = 0.0
    for resolution, mesh in meshes.items():
        if resolution == base:
            continue
        offset = float(np.max(np.linalg.norm(closing_line_contacts(mesh, pose) - reference,
                                             axis=1)))
        if not math.isfinite(offset):
            return False, math.nan
        worst = max(worst, offset)
    return worst <= SAME_GRASP_TOLERANCE * mesh_size(meshes[base]), worst


def build_tasks(config: ExperimentConfig, run_dir: str | os.PathLike
                ) -> list[Task[GraspPayload]]:
    """One task per grasp and resolution (ids ``<object>-g<i>-<resolution>``), coarse ones first.

    The candidates are sampled on the first resolution (``SPARE_CANDIDATES`` per wanted grasp);
    per object the first ``grasps_per_object`` that are the same grasp on every mesh
    (:func:`closing_line_contacts`) are kept, with their candidate index.

    Raises:
        InvalidConfigError: an object without a single candidate that fits every mesh.
    """
    from softgrasp.fem.material import Material
    from softgrasp.sim.protocols import defgraspsim_target_force

    study = config.convergence
    base = study.resolutions[0]
    count = config.grasps_per_object
    candidates = candidate_tasks(config, run_dir, resolution=base,
                                 count=SPARE_CANDIDATES * count)
    by_object: dict[str, list[Task[GraspPayload]]] = {}
    for task in candidates:
        by_object.setdefault(task.payload.object, []).append(task)
    kept: dict[str, list[Task[GraspPayload]]] = {}
    for name, tasks in by_object.items():
        first = tasks[0].payload
        meshes = {r: load_mesh(first.source, r) for r in study.resolutions}
        target: float | None = config.squeeze.target_force  # None with force_levels: their max
        if target is None and not config.squeeze.force_levels:
            target = defgraspsim_target_force(meshes[base], Material(
                **dataclasses.asdict(first.material)), config.metrics.friction)
        kept[name] = []
        for task in tasks:
            same, offset = _same_grasp(meshes, base, task.payload.pose)
            if not same:
                logger.warning("%s: candidate %d is not the same grasp on every mesh (closing-"
                               "line contact offset %.2g m); the next candidate replaces it",
                               name, task.payload.grasp_index, offset)
                continue
            squeeze = dataclasses.replace(task.payload.squeeze, target_force=target)
            kept[name].append(Task(task.task_id, dataclasses.replace(task.payload,
                                                                     squeeze=squeeze)))
            if len(kept[name]) == count:
                break
        if not kept[name]:
            raise InvalidConfigError(f"{name}: none of {len(tasks)} candidates is the same "
                                     f"grasp on every mesh of {list(study.resolutions)}")
        if len(kept[name]) < count:
            logger.warning("%s: only %d of %d grasps are the same grasp on every mesh", name,
                           len(kept[name]), count)
    tasks_out = []
    for resolution in study.resolutions:  # cheap meshes first: a stopped run has whole levels
        for round_ in range(count):
            for name in kept:
                if round_ < len(kept[name]):
                    tasks_out.append(_at_resolution(kept[name][round_], resolution, config,
                                                    run_dir))
    return tasks_out


def _at_resolution(task: Task[GraspPayload], resolution: Resolution, config: ExperimentConfig,
                   run_dir: str | os.PathLike | None) -> Task[GraspPayload]:
    """The task of one sampled grasp at ``resolution`` (the shake where the study asks for it)."""
    p = task.payload
    task_id = f"{task.task_id}-{resolution}"
    shake = p.shake.enabled and resolution in config.convergence.shake_resolutions
    trajectory = ""
    if p.trajectory_path and run_dir is not None:
        trajectory = str(Path(run_dir) / "trajectories" / f"{task_id}.h5")
    return Task(task_id, dataclasses.replace(
        p, resolution=resolution, shake=dataclasses.replace(p.shake, enabled=shake),
        trajectory_path=trajectory))


class Convergence(GraspExperiment):
    """The same grasps at several resolutions: changes, observed orders, Richardson limits."""

    kind = ExperimentKind.CONVERGENCE

    def build_tasks(self, config: ExperimentConfig, run_dir: str | os.PathLike
                    ) -> list[Task[GraspPayload]]:
        return build_tasks(config, run_dir)

    def analyse(self, rows: Rows, config: ExperimentConfig) -> Analysis:
        return analyse(rows, config)


# --------------------------------------------------------------------- analysis
def relative_change(a: float, b: float) -> float:
    """(b - a) / |a|; NaN when a value is missing or a = 0."""
    if not (_finite(a) and _finite(b)) or a == 0:
        return math.nan
    return (b - a) / abs(a)


def _ratio_log(p: float, a: float, b: float) -> float:
    """log((h1^p - h2^p) / (h2^p - h3^p)) with a = ln(h1 / h2), b = ln(h2 / h3) > 0; increasing
    in p, a / b at p = 0."""
    if p == 0:
        return math.log(a / b)
    return p * b + math.log(math.expm1(p * a) / math.expm1(p * b))


def observed_order(sizes: Sequence[float], values: Sequence[float]) -> tuple[float, Behaviour]:
    """Observed order of convergence p of three values on meshes of sizes h1 > h2 > h3.

    p solves (h1^p - h2^p) / (h2^p - h3^p) = (q1 - q2) / (q2 - q3), the ratio of successive
    differences of q = q0 + C h^p. The left side increases with p from 0 (p -> -inf) through
    ln(h1/h2) / ln(h2/h3) (p = 0) to infinity, so every positive ratio has one root; it is
    searched in :data:`ORDER_BRACKET` (NaN outside).

    Returns:
        (p, behaviour): p is NaN unless the behaviour is MONOTONE or DIVERGING.

    Raises:
        InvalidConfigError: sizes that do not decrease.
    """
    from scipy.optimize import brentq

    h1, h2, h3 = (float(v) for v in sizes)
    if not h1 > h2 > h3 > 0:
        raise InvalidConfigError(f"mesh sizes must decrease (coarse to fine), got "
                                 f"{[h1, h2, h3]}")
    q1, q2, q3 = (float(v) if _finite(v) else math.nan for v in values)
    if not all(math.isfinite(q) for q in (q1, q2, q3)):
        return math.nan, Behaviour.MISSING
    d1, d2 = q1 - q2, q2 - q3
    scale = max(abs(q1), abs(q2), abs(q3))
    if abs(d1) <= 1e-12 * scale and abs(d2) <= 1e-12 * scale:
        return math.nan, Behaviour.EXACT
    if d1 * d2 <= 0:
        return math.nan, Behaviour.OSCILLATING
    a, b = math.log(h1 / h2), math.log(h2 / h3)
    target = math.log(d1 / d2)

    def gap(p: float) -> float:
        return _ratio_log(p, a, b) - target

    low, high = ORDER_BRACKET
    if gap(low) * gap(high) > 0:
        p = math.nan
    else:
        p = float(brentq(gap, low, high, xtol=1e-10))
    return p, (Behaviour.MONOTONE if p > 0 else Behaviour.DIVERGING)


def richardson_limit(sizes: Sequence[float], values: Sequence[float], order: float) -> float:
    """The extrapolated value q0 = q3 + (q3 - q2) / ((h2 / h3)^p - 1) of the two finest of three
    values (sizes h1 > h2 > h3) for an order p > 0; NaN otherwise."""
    if not (math.isfinite(order) and order > 0):
        return math.nan
    _, h2, h3 = (float(v) for v in sizes)
    _, q2, q3 = (float(v) for v in values)
    return q3 + (q3 - q2) / ((h2 / h3) ** order - 1)


def _grasps(rows: Sequence[Mapping[str, Any]]) -> dict[tuple[str, int], dict[str, Mapping]]:
    """(object, grasp index) -> resolution -> row, in task order."""
    grasps: dict[tuple[str, int], dict[str, Mapping]] = {}
    for row in rows:
        key = (str(row["object"]), int(row["grasp_index"]))
        grasps.setdefault(key, {})[str(row["resolution"])] = row
    return grasps


def _pairs(resolutions: Sequence[str]) -> list[tuple[str, str]]:
    return list(zip(resolutions[:-1], resolutions[1:], strict=True))


def _triples(resolutions: Sequence[str]) -> list[tuple[str, str, str]]:
    return list(zip(resolutions[:-2], resolutions[1:-1], resolutions[2:], strict=True))


def _value(row: Mapping[str, Any] | None, column: str) -> float:
    value = None if row is None else row.get(column)
    return float(value) if value is not None and _finite(value) else math.nan


def _grasp_rows(grasps: Mapping[tuple[str, int], Mapping[str, Mapping]],
                sizes: Mapping[str, Mapping[str, float]], names: Mapping[str, str],
                resolutions: Sequence[str]) -> list[dict[str, Any]]:
    """One row per grasp and quantity: values, changes, orders, limit."""
    out = []
    triples = _triples(resolutions)
    for (name, index), by_resolution in grasps.items():
        h = sizes[name]
        for column, label in names.items():
            values = {r: _value(by_resolution.get(r), column) for r in resolutions}
            row: dict[str, Any] = {"object": name, "grasp_index": index, "quantity": label,
                                   "column": column}
            row.update({f"at_{r}": values[r] for r in resolutions})
            row.update({f"change_{a}_to_{b}": relative_change(values[a], values[b])
                        for a, b in _pairs(resolutions)})
            fits: dict[tuple[str, str, str], tuple[float, Behaviour]] = {}
            for triple in triples:
                hs = [h.get(r, math.nan) for r in triple]
                fits[triple] = ((math.nan, Behaviour.MISSING)
                                if not all(math.isfinite(v) for v in hs)
                                else observed_order(hs, [values[r] for r in triple]))
                row[f"order_{'_'.join(triple)}"] = fits[triple][0]
            # The finest three resolutions where the quantity has values: the ground truth
            # runs on the coarser meshes only (convergence.shake_resolutions).
            have = [t for t in triples if all(math.isfinite(values[r]) and
                                              math.isfinite(h.get(r, math.nan)) for r in t)]
            used = have[-1] if have else triples[-1]
            order, behaviour = fits[used]
            limit = richardson_limit([h.get(r, math.nan) for r in used],
                                     [values[r] for r in used], order)
            row["order_from"] = "_".join(used) if have else ""
            row["order"] = order
            row["behaviour"] = behaviour.value
            row["limit"] = limit
            row["limit_error"] = (abs(values[used[-1]] / limit - 1)
                                  if math.isfinite(limit) and limit != 0 else math.nan)
            out.append(row)
    return out


def _median(values: Sequence[float]) -> float:
    v = np.array([x for x in values if math.isfinite(x)], dtype=float)
    return float(np.median(v)) if v.size else math.nan


def _max(values: Sequence[float]) -> float:
    v = np.array([x for x in values if math.isfinite(x)], dtype=float)
    return float(np.max(v)) if v.size else math.nan


def _summary_rows(detail: Sequence[Mapping[str, Any]], names: Mapping[str, str],
                  resolutions: Sequence[str]) -> list[dict[str, Any]]:
    """Per quantity: median / max over the grasps of |change| per pair, median order, counts."""
    out = []
    for column, label in names.items():
        mine = [r for r in detail if r["column"] == column]
        row: dict[str, Any] = {"quantity": label, "column": column, "grasps": len(mine)}
        for a, b in _pairs(resolutions):
            changes = [abs(r[f"change_{a}_to_{b}"]) for r in mine]
            row[f"change_{a}_to_{b}_median"] = _median(changes)
            row[f"change_{a}_to_{b}_max"] = _max(changes)
        row["order_median"] = _median([r["order"] for r in mine
                                       if r["behaviour"] == Behaviour.MONOTONE])
        for behaviour in (Behaviour.MONOTONE, Behaviour.OSCILLATING):
            row[behaviour.value] = sum(r["behaviour"] == behaviour for r in mine)
        row["limit_error_median"] = _median([r["limit_error"] for r in mine])
        out.append(row)
    return out


def _mesh_rows(grasps: Mapping[tuple[str, int], Mapping[str, Mapping]],
               resolutions: Sequence[str]) -> tuple[list[dict[str, Any]],
                                                    dict[str, dict[str, float]]]:
    """Per object and resolution: vertices, mesh size, target force; and object -> h."""
    rows, sizes = [], {}
    seen: dict[str, dict[str, Mapping]] = {}
    for (name, _), by_resolution in grasps.items():
        for resolution, row in by_resolution.items():
            seen.setdefault(name, {}).setdefault(resolution, row)
    for name, by_resolution in seen.items():
        sizes[name] = {r: _value(row, "mesh_size_m") for r, row in by_resolution.items()}
        for resolution in resolutions:
            found = by_resolution.get(resolution)
            if found is not None:
                rows.append({"object": name, "resolution": resolution,
                             "vertex_count": found.get("vertex_count"),
                             "mesh_size_m": _value(found, "mesh_size_m"),
                             "target_force_n": _value(found, "target_force_n")})
    return rows, sizes


def _offset_rows(grasps: Mapping[tuple[str, int], Mapping[str, Mapping]],
                 resolutions: Sequence[str]) -> list[dict[str, Any]]:
    """Per grasp: the largest distance of a finger's patch centre from the finest mesh's."""
    finest = resolutions[-1]
    out = []
    for (name, index), by_resolution in grasps.items():
        def centres(row: Mapping[str, Any] | None) -> NDArray[np.float64]:
            return np.array([[_value(row, f"patch_centre_{k}_{axis}_m") for axis in "xyz"]
                             for k in range(2)])

        reference = centres(by_resolution.get(finest))
        row: dict[str, Any] = {"object": name, "grasp_index": index}
        for resolution in resolutions[:-1]:
            offset = np.linalg.norm(centres(by_resolution.get(resolution)) - reference, axis=1)
            row[f"offset_{resolution}_m"] = float(offset.max()) if np.isfinite(offset).all() \
                else math.nan
        out.append(row)
    return out


def _figures(detail: Sequence[Mapping[str, Any]], sizes: Mapping[str, Mapping[str, float]],
             resolutions: Sequence[str]) -> tuple[FigureSpec, ...]:
    """Each quantity against h (relative to the finest mesh that has a value) and
    |q - q_finest| / |q_finest| against h on log-log axes, one panel per quantity, one line per
    grasp."""
    panels: dict[str, dict[str, Any]] = {}
    for row in detail:
        grasp = f"{row['object']}-g{row['grasp_index']:03d}"
        h = [sizes[row["object"]].get(r, math.nan) * 1e3 for r in resolutions]
        panel = panels.setdefault(row["quantity"], {"sizes_mm": {}, "values": {}})
        panel["sizes_mm"][grasp] = h
        panel["values"][grasp] = [row[f"at_{r}"] for r in resolutions]
    caption = ("{what} against the mesh size h (median tet edge length), one line per grasp, "
               "the same grasps on every mesh")
    return (
        FigureSpec(kind=FigureKind.CONVERGENCE, stem="convergence_values",
                   caption=caption.format(what="Each quantity relative to its value on the "
                                               "finest mesh at which it has one"),
                   args={"panels": panels, "mode": "value"}),
        FigureSpec(kind=FigureKind.CONVERGENCE, stem="convergence_errors",
                   caption=caption.format(what="Relative difference from that value, "
                                               "|q(h) - q(h_min)| / |q(h_min)|, log-log, with "
                                               "slopes 1 and 2 dashed,"),
                   args={"panels": panels, "mode": "error"}),
    )


def _pooled(budget: str) -> dict[str, list[str]]:
    """Groups of columns whose changes the report's sentences pool: epsilon, Q_sec and Q_dir of
    each budget (volume, a 6th power, apart), the finger displacement and the contact area."""
    groups = {f"{b} metrics (epsilon, Q_sec, Q_dir)": [metric_column(m, b) for m in
                                                       ("epsilon", "q_sec", "q_dir")]
              for b in dict.fromkeys((budget, "B1"))}
    groups.update({"finger displacement": ["closing_displacement_m"],
                   "contact area": ["contact_area_m2"]})
    return groups


def _headline(detail: Sequence[Mapping[str, Any]], budget: str,
              resolutions: Sequence[str]) -> list[str]:
    """One sentence per pair of successive resolutions: the median / max |relative change| over
    the grasps of each :func:`_pooled` group."""
    sentences = []
    for a, b in _pairs(resolutions):
        parts = []
        for label, columns in _pooled(budget).items():
            changes = [abs(r[f"change_{a}_to_{b}"]) for r in detail if r["column"] in columns]
            if any(math.isfinite(c) for c in changes):
                parts.append(f"{label} {_median(changes):.1%} / {_max(changes):.1%}")
        if parts:
            sentences.append(f"{a} -> {b}, median / max |relative change| over the grasps: "
                             + "; ".join(parts) + ".")
    return sentences


def analyse(rows: Sequence[Mapping[str, Any]], config: ExperimentConfig) -> Analysis:
    """Changes, observed orders and Richardson limits per grasp and quantity, their summary per
    quantity, the meshes, the patch-centre offsets and the two figures."""
    resolutions = list(config.convergence.resolutions)
    budget = config.metrics.budget
    good = [r for r in ok_rows(rows) if r.get("resolution") in resolutions]
    names = quantities(budget, good)
    grasps = _grasps(good)
    mesh_rows, sizes = _mesh_rows(grasps, resolutions)
    detail = _grasp_rows(grasps, sizes, names, resolutions)
    summary = _summary_rows(detail, names, resolutions)
    complete = sum(all(r in by_resolution for r in resolutions)
                   for by_resolution in grasps.values())
    default_columns = next(iter(_pooled(budget).values()))
    within = {f"{a}->{b}": bool(all(
        abs(r[f"change_{a}_to_{b}"]) < CHANGE_TOLERANCE for r in detail
        if r["column"] in default_columns and math.isfinite(r[f"change_{a}_to_{b}"])))
        for a, b in _pairs(resolutions)}
    paragraphs = (
        f"The same {len(grasps)} grasps ({complete} simulated at every resolution) on "
        f"{len({k[0] for k in grasps})} objects at {', '.join(resolutions)}: poses sampled once "
        f"on the {resolutions[0]} mesh and reused, squeezed to one target force per object. "
        "h is the median tet edge length; the observed order p comes from three successive "
        "resolutions and the Richardson limit from the three finest that have values (for the "
        "ground truth the finest of the shake's resolutions), where they converge "
        "monotonically. Contact area: the lumped (nodal) surface area of the vertices that "
        "carry finger force.",
        *_headline(detail, budget, resolutions),
        "Volume is a 6th power of the wrench scale (a 5 % change of the scales is 34 % in "
        "volume), so it is tabled but left out of the pooled sentences.",
    )
    return Analysis(
        experiment=ExperimentKind.CONVERGENCE,
        summary={"grasps": len(grasps), "grasps_complete": complete, "rows": len(rows),
                 "rows_ok": len(good), "resolutions": resolutions,
                 "default_metrics_within_tolerance": within, "table": summary},
        parameters={"mesh_size": "median rest length of the tet edges",
                    "order": "root p of (h1^p - h2^p)/(h2^p - h3^p) = (q1 - q2)/(q2 - q3), "
                             "three successive resolutions",
                    "limit": "Richardson: q3 + (q3 - q2)/((h2/h3)^p - 1), the three finest "
                             "resolutions with values, p > 0",
                    "relative_change": "(q_b - q_a)/|q_a| between successive resolutions",
                    "change_tolerance": CHANGE_TOLERANCE,
                    "contact_area": "sum of the lumped surface areas of the loaded vertices "
                                    "(deformed configuration)",
                    "sampling": f"once, on the {resolutions[0]} mesh",
                    "same_grasp_tolerance": f"{SAME_GRASP_TOLERANCE} x h of the sampling mesh "
                                            "(closing-line contacts)",
                    "shake_resolutions": list(config.convergence.shake_resolutions)
                    if config.shake.enabled else [],
                    "steps": config.squeeze.steps, "budget": budget},
        tables=(("Convergence per quantity: |relative change| between successive resolutions "
                 "(median and max over the grasps), median observed order, grasps converging "
                 "monotonically or oscillating", summary),
                ("Per grasp and quantity", detail),
                ("Meshes", mesh_rows),
                ("Same grasp: largest distance of a finger's patch centre from the finest "
                 "mesh's", _offset_rows(grasps, resolutions))),
        figures=_figures(detail, sizes, resolutions),
        paragraphs=paragraphs,
    )


EXPERIMENT = Convergence()
"""The experiment ``softgrasp run`` runs for ``name = "convergence"``."""

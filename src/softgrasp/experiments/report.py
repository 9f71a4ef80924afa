"""The content of a run's report, answer first: what to show, in which order.

This module decides *what* the report of a run directory shows; drawing it (matplotlib figures,
the HTML page with its offline viewer) is the presentation layer's job
(:func:`softgrasp.cli._report.write_run_report`), because ``experiments`` may not import
``plotting``. Everything here reads the run directory only and never re-simulates; a run
directory without trajectories (e.g. one committed to ``docs/results``) still gets its object
at rest with the grasp poses.

Order: the answer (the analysis' first paragraphs), the object in 3D with the best grasps as
gripper poses, the headline tables (for ``plan``, the ranking with one sentence per grasp) and
figures, the force-space view of the chosen grasp, the other tables, every grasp, the glossary
of the columns shown, then the analysis parameters, configuration and versions (folded).

* The 3D view: the object at rest with each shown grasp drawn as its two pads (placed where the
  object's surface is between them), the bridge between them and the approach direction,
  coloured by the ranking metric; picking a grasp shows the object deformed at its target load
  step (when its trajectory is saved), coloured by deformation (displacement with the best-fit
  rigid motion removed, :func:`softgrasp.metrics.damage.deformation_field`) or von Mises stress,
  with its contacts (white: left finger, pink: right).
* The force-space view: the gravity metric drawn from the *radial loads*: the 16 points
  s*(d_j) d_j (the largest load along each gravity direction d_j the grasp resists) clipped to
  the weight, min(s*(d_j), m g) d_j, approximate P_int = F_sec ∩ m g K16 as their convex hull;
  the vertices m g d_j of m g K16 are the marked points, always inside the view. It is not drawn
  from the exact facets of F_sec. The radial loads are those of the configured budget.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from softgrasp.constants import DIRECTION_COUNT
from softgrasp.errors import InvalidInputError, SoftGraspError
from softgrasp.experiments.budget_columns import metric_column, rows_budget
from softgrasp.experiments.columns import Column, column, format_value, glossary, is_missing
from softgrasp.experiments.config import ExperimentKind
from softgrasp.experiments.evaluate import load_mesh
from softgrasp.experiments.results import Analysis, FigureSpec, load_analysis, ok_rows
from softgrasp.experiments.runner import TaskStatus


def shown_columns(budget: str) -> tuple[str, ...]:
    """Columns of the every-grasp table in the report (those present in the run): the metrics
    of the run's budget, the paper's Q_sec (B1) and Q_sec (B3) beside them."""
    return tuple(dict.fromkeys((
        "task_id", "status", "message", metric_column("q_sec", budget),
        metric_column("q_sec", "B1"), "q_sec_b3_n", metric_column("epsilon", budget),
        metric_column("volume", budget), "peak_von_mises_pa", "max_deformation_m",
        "strain_energy_j", "linear_instability_m_s2", "pickup_success", "contact_count",
        "target_force_n", "squeeze_wall_time_s", "shake_wall_time_s")))


def quality_column(rows: Sequence[Mapping[str, Any]]) -> str:
    """The column that picks and colours grasps outside a plan: Q_sec of the rows' budget,
    without the weight cap (BF by default, B1 in runs from before)."""
    return metric_column("q_sec", rows_budget(rows), uncapped=True)

MAX_RESULT_ROWS = 200
MAX_GLYPHS = 10
"""Grasps drawn in the 3D view (and deformed states embedded, when saved)."""
APPROACH_STEM = 0.04
"""Length of the drawn approach stem behind the pads [m]."""

FIELDS = {
    "deformation": Column("deformation (rigid motion removed)", "mm", "", scale=1e3),
    "stress": Column("von Mises stress", "kPa", "", scale=1e-3),
}
"""Colour fields of the deformed object."""
LENGTH = Column("length", "mm", "", scale=1e3)
FORCE = Column("force", "N", "")
POINTS_CONTACTS = "contacts: white = left finger, pink = right finger"


@dataclass(frozen=True)
class SurfaceState:
    """One shape of the drawn surface.

    Attributes:
        positions: Vertex positions, shape (v, 3) [m, or N in force space].
        fields: Colour field name -> value per vertex (SI), shape (v,); empty: plain grey.
        points: Marked points (contacts), shape (k, 3).
        point_groups: 0 or 1 per point (two colours), shape (k,).
    """

    positions: np.ndarray
    fields: Mapping[str, np.ndarray] = field(default_factory=dict)
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    point_groups: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))


@dataclass(frozen=True)
class GraspGlyph:
    """A grasp pose drawn as a gripper.

    Attributes:
        label: Short label ("#1 box-g038").
        value: Colour value (the ranking metric, SI) or NaN.
        pads: Corners of the two pads in the object frame [m], shape (2, 8, 3); corner i has
            x, y, z at the upper bound where bit 0, 1, 2 of i is set (grasp frame axes).
        segments: Bridge between the pads and the approach stem [m], shape (s, 2, 3).
        center: Grasp centre between the pads [m], shape (3,) (for picking).
        state: Index of its surface state (0: the object at rest).
        text: A sentence about the grasp.
    """

    label: str
    value: float
    pads: np.ndarray
    segments: np.ndarray
    center: np.ndarray
    state: int = 0
    text: str = ""


@dataclass(frozen=True)
class SceneContent:
    """A 3D view: a triangle surface in one or more states, marked points and grasps.

    Attributes:
        faces: Surface triangles, shape (f, 3), indices into each state's positions.
        states: Surface states; 0 is shown when no grasp is selected.
        fields: Colour field name -> how it is shown (label, unit, scale).
        glyphs: Grasps drawn as grippers.
        glyph_legend: How the glyphs' value is shown (label, unit, scale).
        lines: Reference segments drawn thin and grey, shape (s, 2, 3).
        selected: Index of the glyph selected first (-1: none).
        length: Unit of the scale bar (label, unit, scale).
        axis_labels: Labels of the x, y, z axes.
        caption: Text under the view.
        points_label: Legend of the marked points.
    """

    faces: np.ndarray
    states: Sequence[SurfaceState]
    fields: Mapping[str, Column] = field(default_factory=dict)
    glyphs: Sequence[GraspGlyph] = ()
    glyph_legend: Column | None = None
    lines: np.ndarray = field(default_factory=lambda: np.zeros((0, 2, 3)))
    selected: int = -1
    length: Column = LENGTH
    axis_labels: tuple[str, str, str] = ("x", "y", "z")
    caption: str = ""
    points_label: str = POINTS_CONTACTS


@dataclass(frozen=True)
class SectionContent:
    """One report section.

    Attributes:
        heading: Heading.
        paragraphs: Plain-text paragraphs.
        items: A numbered list (e.g. one sentence per ranked grasp).
        tables: (caption, rows) pairs.
        figures: Figures to draw and show.
        scene: An optional 3D scene.
        folded: Shown closed (a click opens it).
    """

    heading: str
    paragraphs: Sequence[str] = ()
    items: Sequence[str] = ()
    tables: Sequence[tuple[str, Sequence[Mapping[str, Any]]]] = ()
    figures: Sequence[FigureSpec] = ()
    scene: SceneContent | None = None
    folded: bool = False


def _finite(row: Mapping[str, Any], name: str) -> float:
    """A numeric cell as a float; NaN when it is missing or not a number."""
    value = row.get(name)
    if value is None or isinstance(value, bool | str):
        return math.nan
    return float(value)


def choose_grasp(rows: Sequence[Mapping[str, Any]], task_id: str | None = None,
                 column: str | None = None) -> Mapping[str, Any] | None:
    """The grasp shown first: ``task_id``, else the successful one with the largest ``column``
    (among those with a saved trajectory, if any).

    Raises:
        InvalidInputError: ``task_id`` is not in the run, or its simulation failed (nothing to
            show); the message lists grasps that can be shown.
    """
    column = column or quality_column(rows)
    good = [r for r in ok_rows(rows) if math.isfinite(_finite(r, column))]
    best = sorted(good, key=lambda r: -float(r[column]))[:3]
    hint = ("; e.g. " + ", ".join(str(r["task_id"]) for r in best)) if best else ""
    if task_id is not None:
        for row in rows:
            if row.get("task_id") == task_id:
                if row.get("status", TaskStatus.OK) != TaskStatus.OK:
                    raise InvalidInputError(
                        f"grasp {task_id} has no result to show: its simulation ended with "
                        f"status {row.get('status')!r} ({row.get('message') or 'no message'}); "
                        f"pick a grasp whose status is ok{hint}")
                return row
        raise InvalidInputError(f"no grasp {task_id!r} in this run{hint}")
    saved = [r for r in good if r.get("trajectory")] or good
    return max(saved, key=lambda r: float(r[column])) if saved else None


def _surface(mesh) -> tuple[np.ndarray, np.ndarray]:
    """(surface vertex ids, faces indexing them)."""
    ids = mesh.surface_vertex_ids
    remap = np.full(mesh.vertex_count, -1, dtype=np.int64)
    remap[ids] = np.arange(len(ids))
    return ids, remap[mesh.surface_faces]


def _trajectory(run_dir: Path, row: Mapping[str, Any]):
    """The grasp's saved trajectory, or None if it was not saved (or is gone)."""
    from softgrasp.contacts import Trajectory

    name = row.get("trajectory")
    if not name or not (run_dir / str(name)).is_file():
        return None
    return Trajectory.load(run_dir / str(name))


def deformed_state(run_dir: str | os.PathLike, row: Mapping[str, Any], mesh
                   ) -> tuple[SurfaceState, np.ndarray, int] | None:
    """The grasp's surface at its target load step: (state, all deformed vertex positions,
    frame index), or None without a trajectory."""
    from softgrasp.metrics.damage import deformation_field, vertex_average

    trajectory = _trajectory(Path(run_dir), row)
    if trajectory is None or "positions" not in trajectory.fields:
        return None
    frame_index = int(_finite(row, "target_frame")) if math.isfinite(
        _finite(row, "target_frame")) else -1
    if not 0 <= frame_index < len(trajectory):
        frame_index = len(trajectory) - 1
    positions = np.asarray(trajectory.fields["positions"][frame_index], dtype=float)
    ids, _ = _surface(mesh)
    fields = {"deformation": np.linalg.norm(deformation_field(
        mesh.rest_positions, positions, mesh.lumped_vertex_volumes), axis=1)[ids]}
    if "von_mises" in trajectory.fields:
        fields["stress"] = vertex_average(mesh.tets, trajectory.fields["von_mises"][frame_index],
                                          mesh.rest_volumes, mesh.vertex_count)[ids]
    frame = trajectory.frames[frame_index]
    state = SurfaceState(positions=positions[ids], fields=fields,
                         points=np.asarray(frame.points), point_groups=np.asarray(frame.finger_ids))
    return state, positions, frame_index


def gripper_glyph(pose: Sequence[float], positions: np.ndarray, *, label: str, value: float,
                  state: int = 0, text: str = "", geometry=None) -> GraspGlyph:
    """A grasp pose as its pads, placed against the object's vertices ``positions`` [m]
    (n, 3) that lie between them (at the full opening if none do)."""
    from softgrasp.geometry.gripper import GripperGeometry
    from softgrasp.geometry.transforms import pose_to_matrix

    g = geometry or GripperGeometry()
    X = pose_to_matrix(pose)
    rotation, origin = X[:3, :3], X[:3, 3]
    local = (np.asarray(positions, dtype=float) - origin) @ rotation  # grasp frame
    between = ((np.abs(local[:, 1]) <= g.pad_width / 2) & (local[:, 2] >= g.finger_base_z)
               & (local[:, 2] <= g.tip_z) & (np.abs(local[:, 0]) <= g.max_opening / 2))
    half = g.max_opening / 2
    left, right = (local[between, 0].min(), local[between, 0].max()) if between.any() \
        else (-half, half)
    pads = []
    for lo_x, hi_x in ((left - g.pad_thickness, left), (right, right + g.pad_thickness)):
        lower = np.array([lo_x, -g.pad_width / 2, g.finger_base_z])
        upper = np.array([hi_x, g.pad_width / 2, g.tip_z])
        pads.append([[upper[k] if i >> k & 1 else lower[k] for k in range(3)]
                     for i in range(8)])
    middle = (left + right) / 2
    base = g.finger_base_z
    segments = np.array([
        [[left - g.pad_thickness / 2, 0, base], [right + g.pad_thickness / 2, 0, base]],
        [[middle, 0, base - APPROACH_STEM], [middle, 0, base]]])

    def to_object(points: Any) -> np.ndarray:
        return np.asarray(points, dtype=float) @ rotation.T + origin

    return GraspGlyph(label=label, value=float(value), pads=to_object(np.array(pads)),
                      segments=to_object(segments),
                      center=to_object([middle, 0.0, g.standoff]), state=state, text=text)


def grasp_scene(run_dir: str | os.PathLike, shown: Sequence[Mapping[str, Any]], *,
                value_column: str, selected: str | None = None,
                texts: Mapping[str, str] | None = None, caption: str = ""
                ) -> SceneContent | None:
    """The object of ``shown[0]`` at rest with each row of ``shown`` (same object, best first)
    as a gripper coloured by ``value_column``, and the deformed states that are saved; None
    when the object's mesh cannot be loaded."""
    if not shown:
        return None
    first = shown[0]
    try:
        mesh = load_mesh(str(first["source"]), str(first.get("resolution") or "coarse"))
    except (SoftGraspError, OSError, ValueError):  # a moved mesh file: no 3D view, a report
        return None
    ids, faces = _surface(mesh)
    states = [SurfaceState(positions=np.asarray(mesh.rest_positions)[ids])]
    glyphs = []
    texts = texts or {}
    chosen = -1
    for index, row in enumerate(shown[:MAX_GLYPHS]):
        found = deformed_state(run_dir, row, mesh)
        positions = mesh.rest_positions if found is None else found[1]
        state = 0
        if found is not None:
            states.append(found[0])
            state = len(states) - 1
        rank = row.get("rank", index + 1)
        label = f"#{rank} {row['task_id']}"
        glyphs.append(gripper_glyph(row["pose"], positions, label=label,
                                    value=_finite(row, value_column), state=state,
                                    text=texts.get(str(row["task_id"]), "")))
        if row["task_id"] == selected:
            chosen = index
    legend = column(value_column)
    return SceneContent(faces=faces, states=states, fields=FIELDS, glyphs=glyphs,
                        glyph_legend=legend, selected=chosen if chosen >= 0 else 0,
                        caption=caption)


def radial_loads(row: Mapping[str, Any]) -> np.ndarray:
    """s*(d_j) [N] of a row, shape (16,)."""
    return np.array([_finite(row, f"radial_load_{j:02d}_n") for j in range(DIRECTION_COUNT)])


def _hull_edges(points: np.ndarray) -> np.ndarray:
    """Edges of the convex hull of ``points`` (k, 3) as segments (s, 2, 3), without the
    diagonals qhull adds to split a flat face into triangles."""
    from scipy.spatial import ConvexHull

    hull = ConvexHull(points)
    sides: dict[tuple[int, int], list[int]] = {}
    for index, face in enumerate(hull.simplices):
        for a, b in ((face[0], face[1]), (face[1], face[2]), (face[2], face[0])):
            sides.setdefault((min(int(a), int(b)), max(int(a), int(b))), []).append(index)
    normals = hull.equations[:, :3]
    kept = [edge for edge, faces in sorted(sides.items()) if len(faces) != 2
            or abs(float(normals[faces[0]] @ normals[faces[1]])) < 1 - 1e-9]
    return np.array([[points[a], points[b]] for a, b in kept]).reshape(-1, 2, 3)


def force_space_scene(row: Mapping[str, Any]) -> tuple[SceneContent | None,
                                                        list[dict[str, Any]]]:
    """The force-space view from the radial loads (see the module docstring) and its table."""
    from scipy.spatial import ConvexHull, QhullError

    from softgrasp.geometry.directions import gravity_directions

    directions = gravity_directions(DIRECTION_COUNT)
    loads = radial_loads(row)
    weight = float(row["weight_n"])
    clipped = np.minimum(np.nan_to_num(loads, nan=0.0), weight)
    table = [{"direction": j, "d_x": d[0], "d_y": d[1], "d_z": d[2], "s_star_n": s,
              "m_g_n": weight, "p_int_radius_n": c}
             for j, (d, s, c) in enumerate(zip(directions, loads, clipped, strict=True))]
    vertices = clipped[:, None] * directions
    try:
        faces = ConvexHull(vertices).simplices
    except (QhullError, ValueError):
        return None, table
    outline = _hull_edges(weight * directions)
    budget = rows_budget([row])
    q_sec_name, q_dir_name = metric_column("q_sec", budget), metric_column("q_dir", budget)
    q_sec, q_dir = _finite(row, q_sec_name), _finite(row, q_dir_name)
    scene = SceneContent(
        faces=faces, states=[SurfaceState(positions=vertices, fields={"radius": clipped},
                                          points=weight * directions,
                                          point_groups=np.ones(DIRECTION_COUNT, dtype=int))],
        fields={"radius": Column("radius", "N", "")}, length=FORCE, lines=outline,
        axis_labels=("f_x", "f_y", "f_z"),
        points_label=f"pink = m g d_j, the weight ({weight:.3g} N) along each gravity "
                     "direction; grey: the edges of m g K16",
        caption=f"{row['task_id']}: force space [N]. Surface: hull of min(s*(d_j), m g) d_j over "
                "the 16 gravity directions, the radial approximation of P_int = F_sec ∩ m g K16 "
                f"(not F_sec's exact facets), budget {budget}; pink points: m g d_j; colour: "
                f"radius; grey: the edges of m g K16. Q_sec = {format_value(q_sec_name, q_sec)} "
                f"N, Q_dir = {format_value(q_dir_name, q_dir)} N. The view always contains the "
                "pink points: "
                "a hull far inside them resists far less than the weight.")
    return scene, table


def _flatten(data: Mapping[str, Any], prefix: str = "") -> list[dict[str, Any]]:
    out = []
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out += _flatten(value, f"{name}.")
        else:
            out.append({"parameter": name, "value": value if not isinstance(value, list)
                        else " ".join(str(v) for v in value)})
    return out


def _results_table(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Every grasp, compact: the shown columns it has; a failed row keeps its known values."""
    present = [c for c in shown_columns(rows_budget(rows))
               if any(not is_missing(r.get(c)) for r in rows)]
    out = []
    for row in rows[:MAX_RESULT_ROWS]:
        entry = {c: row.get(c) for c in present}
        if row.get("status", TaskStatus.OK) == TaskStatus.OK and "message" in entry:
            entry["message"] = ""
        out.append(entry)
    return out


def _texts(analysis: Analysis) -> dict[str, str]:
    return {str(s["task_id"]): str(s["text"]) for s in analysis.summary.get("sentences") or ()}


def _glyph_rows(analysis: Analysis, rows: Sequence[Mapping[str, Any]],
                chosen: Mapping[str, Any] | None) -> tuple[list[dict[str, Any]], str]:
    """The grasps of the 3D view (best first, one object) and the column they are coloured by:
    a plan's ranking, else the chosen grasp's object's best by Q_sec."""
    by_id = {r["task_id"]: r for r in rows}
    if analysis.experiment == ExperimentKind.PLAN and analysis.tables:
        column_name = str(analysis.summary.get("column") or quality_column(rows))
        ranked = [{**by_id[e["task_id"]], "rank": e["rank"]} for e in analysis.tables[0][1]
                  if e.get("task_id") in by_id]
        if chosen is not None and chosen["task_id"] not in {r["task_id"] for r in ranked}:
            ranked = [dict(chosen), *ranked]
        return ranked, column_name
    quality = quality_column(rows)
    if chosen is None:
        return [], quality
    same = [r for r in ok_rows(rows) if r.get("object") == chosen.get("object")
            and r.get("resolution") == chosen.get("resolution")  # one mesh per 3D view
            and math.isfinite(_finite(r, quality))]
    same.sort(key=lambda r: -float(r[quality]))
    shown = same[:MAX_GLYPHS]
    if chosen["task_id"] not in {r["task_id"] for r in shown}:
        shown = [dict(chosen), *shown[:MAX_GLYPHS - 1]]
    return [{**r, "rank": i + 1} for i, r in enumerate(shown)], quality


def _columns_shown(sections: Sequence[SectionContent]) -> list[str]:
    names: dict[str, None] = {}
    for section in sections:
        for _, table in section.tables:
            for row in table:
                names.update(dict.fromkeys(row))
    return [n for n in names if n not in ("parameter", "value")]


def report_sections(run_dir: str | os.PathLike, rows: Sequence[Mapping[str, Any]], *,
                    analysis: Analysis | None = None, grasp: str | None = None
                    ) -> tuple[str, list[SectionContent], str]:
    """(title, sections, footer) of the report of ``run_dir``, answer first."""
    run_dir = Path(run_dir)
    analysis = analysis or load_analysis(run_dir)
    config = json.loads((run_dir / "config.json").read_text())
    env_path = run_dir / "environment.json"
    env = json.loads(env_path.read_text()) if env_path.exists() else {}
    statuses: dict[str, int] = {}
    for row in rows:
        statuses[str(row.get("status"))] = statuses.get(str(row.get("status")), 0) + 1
    counts = (f"{len(rows)} grasps; statuses " + ", ".join(f"{k}: {v}" for k, v in
                                                           sorted(statuses.items())) + ".")
    plan = analysis.experiment == ExperimentKind.PLAN
    chosen_column = (str(analysis.summary.get("column") or quality_column(rows)) if plan
                     else quality_column(rows))
    chosen = choose_grasp(rows, grasp, chosen_column)
    if plan and grasp is None and analysis.tables and analysis.tables[0][1]:
        best_id = analysis.tables[0][1][0].get("task_id")
        chosen = next((r for r in rows if r.get("task_id") == best_id), chosen)
    headline = max(1, int(analysis.headline_tables))
    tables = list(analysis.tables)
    sections = [SectionContent(
        heading="Answer" if plan else f"Results: {analysis.experiment}",
        paragraphs=(*analysis.paragraphs, counts))]
    shown, value_column = _glyph_rows(analysis, rows, chosen)
    scene = grasp_scene(run_dir, shown, value_column=value_column,
                        selected=chosen["task_id"] if chosen is not None else None,
                        texts=_texts(analysis),
                        caption="Drag to rotate, wheel to zoom, click a gripper (or pick it "
                                "in the list) to see that grasp; the colour of the object is "
                                "chosen in the second list.")
    if scene is not None:
        sections.append(SectionContent(
            heading=(f"The best grasps on {shown[0].get('object')}" if plan else
                     f"Grasps on {shown[0].get('object')}"),
            paragraphs=(f"Each gripper is a grasp pose (two pads, the bridge between them and "
                        f"the approach direction), coloured by {column(value_column).heading}. "
                        "A grasp whose trajectory is saved shows the object as deformed at its "
                        "target squeeze force.",), scene=scene))
    items = tuple(str(s["text"]) for s in analysis.summary.get("sentences") or ())
    sections.append(SectionContent(
        heading="Ranking" if plan else "Headline tables", items=items,
        tables=tuple(tables[:headline]), figures=tuple(analysis.figures)))
    if chosen is not None and math.isfinite(_finite(chosen, "weight_n")) and \
            math.isfinite(_finite(chosen, "radial_load_00_n")):
        space, table = force_space_scene(chosen)
        sections.append(SectionContent(
            heading=f"Gravity metric in force space: {chosen['task_id']}",
            paragraphs=("Radial loads s*(d_j): the largest load along gravity direction d_j "
                        "that the grasp's wrench space resists; Q_dir = min_j min(s*(d_j), m g)."
                        ,) + (() if space else ("(degenerate: no 3D hull to draw)",)),
            tables=(("Radial loads", table),), scene=space, folded=False))
    if tables[headline:]:
        sections.append(SectionContent(heading="More tables", tables=tuple(tables[headline:])))
    more = f" (first {MAX_RESULT_ROWS} of {len(rows)})" if len(rows) > MAX_RESULT_ROWS else ""
    sections.append(SectionContent(heading=f"Every grasp{more}", folded=len(rows) > 20,
                                   tables=((f"results.csv{more}", _results_table(rows)),)))
    sections.append(SectionContent(
        heading="Glossary: what each column means", folded=True,
        tables=(("Columns", glossary(_columns_shown(sections))),)))
    sections.append(SectionContent(
        heading="Analysis parameters, configuration and versions", folded=True,
        tables=(("Analysis parameters", _flatten(analysis.parameters)),
                ("Configuration (config.json)", _flatten(config)),
                ("Environment (environment.json)", _flatten(env)))))
    earlier = env.get("earlier_revisions") or []
    resumed = (f" (resumed: grasps from {', '.join(map(str, earlier))} too, see the "
               f"git_revision column)" if earlier else "")
    footer = (f"softgrasp {env.get('packages', {}).get('softgrasp', '?')}, git "
              f"{env.get('git_revision')}{resumed}; run directory {run_dir}")
    return f"softgrasp {config['name']} run", sections, footer

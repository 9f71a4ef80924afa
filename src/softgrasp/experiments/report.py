"""The content of a run's report: sections with tables, figures and two 3D scenes.

This module decides *what* the report of a run directory shows; drawing it (matplotlib figures,
the HTML page with its offline viewer) is the presentation layer's job
(:func:`softgrasp.cli._report.write_run_report`), because ``experiments`` may not import
``plotting``. Everything here reads the run directory only and never re-simulates.

* Fig. 1: the chosen grasp's object, deformed at the target load step, coloured by displacement
  magnitude, with its contact points (white: left finger, pink: right).
* Fig. 2: the gravity metric in force space, drawn from the *radial loads*: the 16 points
  s*(d_j) d_j (the largest load along each gravity direction d_j that the grasp resists) clipped
  to the weight, min(s*(d_j), m g) d_j, approximate P_int = F_sec ∩ m g K16 as their convex
  hull; the vertices m g d_j of m g K16 are the marked points. It is not drawn from the exact
  facets of F_sec (those are internal to :mod:`softgrasp.metrics.gravity`). The radial loads are
  those of the run's budget (BF by default; B1 in runs made before BF was the default).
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

from softgrasp.experiments.columns import metric_column
from softgrasp.experiments.evaluate import DIRECTION_COUNT, load_mesh
from softgrasp.experiments.results import Analysis, FigureSpec, load_analysis, ok_rows


def shown_columns(budget: str) -> tuple[str, ...]:
    """Columns of the results table in the report: the metrics of the run's budget, then B1's
    (``docs/metrics.md`` §2.2), then B3's."""
    metrics = dict.fromkeys(metric_column(name, b) for b in (budget, "B1")
                            for name in ("epsilon", "volume", "q_sec", "q_dir"))
    return ("task_id", "status", "object", "grasp_index", "vertex_count", "target_force_n",
            "contact_count", "budget", *metrics, "q_sec_b3_n", "q_dir_b3_n",
            "linear_instability_m_s2", "squeeze_wall_time_s", "shake_wall_time_s", "message")

MAX_RESULT_ROWS = 200


@dataclass(frozen=True)
class SceneContent:
    """A triangle surface with values and marked points (see plotting's ``Scene3D``).

    Attributes:
        positions: Vertex positions, shape (v, 3) [m or N].
        faces: Triangles, shape (f, 3).
        values: Colour value per vertex, shape (v,).
        points: Marked points, shape (k, 3).
        point_groups: 0 or 1 per marked point (two colours), shape (k,).
        caption: Caption.
        legend: Keyword arguments for the viewer legend (``color_label``, ``color_unit``,
            ``color_scale``, ``points_label``); empty for the displacement default.
    """

    positions: np.ndarray
    faces: np.ndarray
    values: np.ndarray
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    point_groups: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    caption: str = ""
    legend: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class SectionContent:
    """One report section.

    Attributes:
        heading: Heading.
        paragraphs: Plain-text paragraphs.
        tables: (caption, rows) pairs.
        figures: Figures to draw and show.
        scene: An optional 3D scene.
    """

    heading: str
    paragraphs: Sequence[str] = ()
    tables: Sequence[tuple[str, Sequence[Mapping[str, Any]]]] = ()
    figures: Sequence[FigureSpec] = ()
    scene: SceneContent | None = None


def choose_grasp(rows: Sequence[Mapping[str, Any]], task_id: str | None = None,
                 column: str | None = None) -> Mapping[str, Any] | None:
    """The grasp shown in 3D: ``task_id``, else the successful one with the largest ``column``
    (default: Q_sec of the rows' budget, uncapped) among those with a saved trajectory, if
    any."""
    if column is None:
        column = metric_column("q_sec", _budget(rows), uncapped=True)
    if task_id is not None:
        for row in rows:
            if row.get("task_id") == task_id:
                return row
        raise KeyError(f"no task {task_id!r} in this run")
    good = [r for r in ok_rows(rows)
            if r.get(column) is not None and math.isfinite(float(r[column]))]
    saved = [r for r in good if r.get("trajectory")] or good
    return max(saved, key=lambda r: float(r[column])) if saved else None


def _budget(rows: Sequence[Mapping[str, Any]]) -> str:
    """The budget of a run's rows (their ``budget`` column; B1 in files that predate it)."""
    return next((str(r["budget"]) for r in rows if r.get("budget")), "B1")


def deformation_scene(run_dir: str | os.PathLike, row: Mapping[str, Any]) -> SceneContent:
    """Fig. 1: the deformed surface at the target load step with its contacts."""
    from softgrasp.contacts import Trajectory

    trajectory = Trajectory.load(Path(run_dir) / str(row["trajectory"]))
    frame_index = int(row.get("target_frame", -1))
    if not 0 <= frame_index < len(trajectory):
        frame_index = len(trajectory) - 1
    mesh = load_mesh(str(row["source"]), str(row["resolution"]))
    positions = np.asarray(trajectory.fields["positions"][frame_index], dtype=float)
    ids = mesh.surface_vertex_ids
    remap = np.full(mesh.vertex_count, -1, dtype=np.int64)
    remap[ids] = np.arange(len(ids))
    displacement = np.linalg.norm(positions[ids] - mesh.rest_positions[ids], axis=1)
    frame = trajectory.frames[frame_index]
    return SceneContent(
        positions=positions[ids], faces=remap[mesh.surface_faces], values=displacement,
        points=np.asarray(frame.points), point_groups=np.asarray(frame.finger_ids),
        caption=f"{row['task_id']}: deformed at load step {frame_index} (total squeeze force "
                f"{float(row.get('reached_force_n', math.nan)):.3f} N), colour = displacement, "
                f"{len(frame.points)} contacts (Fig. 1)")


def radial_loads(row: Mapping[str, Any]) -> np.ndarray:
    """s*(d_j) [N] of a row, shape (16,)."""
    return np.array([float(row.get(f"radial_load_{j:02d}_n", math.nan))
                     for j in range(DIRECTION_COUNT)])


def force_space_scene(row: Mapping[str, Any]) -> tuple[SceneContent | None,
                                                        list[dict[str, Any]]]:
    """Fig. 2 from the radial loads (see the module docstring) and its table."""
    from scipy.spatial import ConvexHull, QhullError

    from softgrasp.geometry.directions import gravity_directions

    directions = gravity_directions(DIRECTION_COUNT)
    budget = _budget([row])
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
    scene = SceneContent(
        positions=vertices, faces=faces, values=clipped, points=weight * directions,
        point_groups=np.ones(DIRECTION_COUNT, dtype=int),
        legend={"color_label": "radius", "color_unit": "N", "color_scale": 1.0,
                "points_label": "pink = m g d_j"},
        caption=f"{row['task_id']}: force space [N] (drawn in metres as newtons). Surface: "
                "hull of min(s*(d_j), m g) d_j over the 16 gravity directions, the radial "
                "approximation of P_int = F_sec ∩ m g K16 (not F_sec's exact facets); pink "
                f"points: the vertices m g d_j of m g K16 (m g = {weight:.3f} N); colour: "
                f"radius. Q_sec = {float(row[metric_column('q_sec', budget)]):.4g} N, "
                f"Q_dir = {float(row[metric_column('q_dir', budget)]):.4g} N (budget {budget}) "
                "(Fig. 2)")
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


def report_sections(run_dir: str | os.PathLike, rows: Sequence[Mapping[str, Any]], *,
                    analysis: Analysis | None = None, grasp: str | None = None
                    ) -> tuple[str, list[SectionContent], str]:
    """(title, sections, footer) of the report of ``run_dir``."""
    run_dir = Path(run_dir)
    analysis = analysis or load_analysis(run_dir)
    config = json.loads((run_dir / "config.json").read_text())
    env_path = run_dir / "environment.json"
    env = json.loads(env_path.read_text()) if env_path.exists() else {}
    statuses: dict[str, int] = {}
    for row in rows:
        statuses[str(row.get("status"))] = statuses.get(str(row.get("status")), 0) + 1
    sections = [SectionContent(
        heading="Run",
        paragraphs=(f"Experiment {config['name']}: {len(rows)} grasps; statuses "
                    + ", ".join(f"{k}: {v}" for k, v in sorted(statuses.items())) + ".",),
        tables=(("Configuration (config.json)", _flatten(config)),
                ("Environment (environment.json)", _flatten(env))))]
    sections.append(SectionContent(
        heading=f"Results: {analysis.experiment}", paragraphs=tuple(analysis.paragraphs),
        tables=tuple(analysis.tables) + (("Analysis parameters", _flatten(analysis.parameters)),),
        figures=tuple(analysis.figures)))
    columns = shown_columns(_budget(rows))
    shown = [{c: r.get(c) for c in columns if c in r} for r in rows[:MAX_RESULT_ROWS]]
    more = f" (first {MAX_RESULT_ROWS} of {len(rows)})" if len(rows) > MAX_RESULT_ROWS else ""
    sections.append(SectionContent(heading="Grasps", tables=((f"results.csv{more}", shown),)))
    chosen = choose_grasp(rows, grasp)
    if chosen is not None and chosen.get("trajectory"):
        sections.append(SectionContent(
            heading=f"Deformed object and contacts: {chosen['task_id']}",
            scene=deformation_scene(run_dir, chosen)))
    if chosen is not None and math.isfinite(float(chosen.get("weight_n", math.nan))):
        scene, table = force_space_scene(chosen)
        sections.append(SectionContent(
            heading=f"Gravity metric in force space: {chosen['task_id']}",
            paragraphs=("Radial loads s*(d_j): the largest load along gravity direction d_j "
                        "that the grasp's wrench space resists; Q_dir = min_j min(s*(d_j), m g)."
                        ,) + (() if scene else ("(degenerate: no 3D hull to draw)",)),
            tables=(("Radial loads", table),), scene=scene))
    footer = (f"softgrasp {env.get('packages', {}).get('softgrasp', '?')}, git "
              f"{env.get('git_revision')}; run directory {run_dir}")
    return f"softgrasp {config['name']} run", sections, footer

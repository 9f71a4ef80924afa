"""The convergence study: observed orders and Richardson limits against power laws, the patch
measures on hand-built meshes, the configuration's checks, the analysis of known rows, and the
CI-sized run end to end (``configs/convergence_ci.toml``)."""

from __future__ import annotations

import argparse
import math

import numpy as np
import pytest

from softgrasp.contacts import ContactFrame
from softgrasp.errors import InvalidConfigError, InvalidInputError
from softgrasp.experiments.config import ConvergenceConfig, ExperimentConfig, parse_config
from softgrasp.experiments.convergence import (
    SAME_GRASP_TOLERANCE,
    Behaviour,
    analyse,
    closing_line_contacts,
    observed_order,
    relative_change,
    richardson_limit,
)
from softgrasp.experiments.patch import mesh_size, nodal_areas, patch_measures
from softgrasp.geometry.primitives import box_tet_mesh

SIZES = (0.010, 0.0068, 0.0054, 0.0045)  # the catalogue's uneven refinement (tall cylinder) [m]


# ---------------------------------------------------------------- order and limit
@pytest.mark.parametrize("order", [0.5, 1.0, 2.0, 3.0])
@pytest.mark.parametrize("coefficient", [3.0, -40.0])
def test_observed_order_and_limit_of_a_power_law(order, coefficient):
    values = [2.0 + coefficient * h ** order for h in SIZES]
    for start in (0, 1):
        p, behaviour = observed_order(SIZES[start:start + 3], values[start:start + 3])
        assert behaviour is Behaviour.MONOTONE and p == pytest.approx(order, rel=1e-7)
        limit = richardson_limit(SIZES[start:start + 3], values[start:start + 3], p)
        assert limit == pytest.approx(2.0, rel=1e-9)


def test_a_constant_ratio_gives_the_textbook_order():
    # h halves: p = log2((q1 - q2) / (q2 - q3))
    p, _ = observed_order([4.0, 2.0, 1.0], [1.7, 1.3, 1.2])
    assert p == pytest.approx(math.log2(0.4 / 0.1), rel=1e-9)


def test_growing_differences_diverge_and_sign_changes_oscillate():
    p, behaviour = observed_order(SIZES[:3], [2.0 + 1e-3 / h for h in SIZES[:3]])
    assert behaviour is Behaviour.DIVERGING and p == pytest.approx(-1.0, rel=1e-7)
    assert math.isnan(richardson_limit(SIZES[:3], [1, 2, 3], p))
    assert observed_order(SIZES[:3], [1.0, 1.2, 1.1])[1] is Behaviour.OSCILLATING
    assert observed_order(SIZES[:3], [0.0, 0.0, 0.0])[1] is Behaviour.EXACT
    assert observed_order(SIZES[:3], [1.0, math.nan, 1.1])[1] is Behaviour.MISSING
    assert math.isnan(observed_order(SIZES[:3], [1.0, 1.2, 1.1])[0])
    with pytest.raises(InvalidConfigError, match="must decrease"):
        observed_order([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])


def test_relative_change():
    assert relative_change(2.0, 3.0) == pytest.approx(0.5)
    assert relative_change(-2.0, -1.0) == pytest.approx(0.5)  # towards zero from below: up
    assert math.isnan(relative_change(0.0, 1.0)) and math.isnan(relative_change(1.0, math.nan))


# ---------------------------------------------------------------- configuration
@pytest.mark.parametrize(("study", "message"), [
    ({"resolutions": ("coarse", "medium")}, "at least three"),
    ({"resolutions": ("medium", "coarse", "fine")}, "from coarse to fine"),
    ({"resolutions": ("coarse", "coarse", "fine")}, "repeats"),
    ({"resolutions": ("coarse", "medium", "fine"), "shake_resolutions": ("timing",)},
     "not in convergence.resolutions"),
    ({"resolutions": ("coarse", "medium", "huge")}, "'huge'"),
])
def test_bad_study_resolutions_are_refused(study, message):
    with pytest.raises(InvalidConfigError, match=message):
        ConvergenceConfig(**study)


def test_a_mesh_file_and_force_levels_with_a_shake_are_refused():
    with pytest.raises(InvalidConfigError, match="several resolutions"):
        ExperimentConfig(name="convergence", mesh="scan.msh")
    with pytest.raises(InvalidConfigError, match="force_levels"):
        parse_config('name = "convergence"\n[squeeze]\nforce_levels = [1.0, 2.0]\n')
    config = parse_config('name = "convergence"\n[convergence]\nresolutions = ["coarse", '
                          '"fine", "timing"]\nshake_resolutions = ["coarse"]\n')
    assert config.convergence == ConvergenceConfig(("coarse", "fine", "timing"), ("coarse",))


def test_the_shipped_configurations():
    from softgrasp.experiments.run import resolve_config

    full, _ = resolve_config("convergence")
    assert full.objects == ("tall_cylinder", "box", "pear") and full.grasps_per_object == 4
    assert full.convergence.resolutions == ("coarse", "medium", "fine", "timing")
    ci, _ = resolve_config("convergence_ci")
    assert ci.convergence.resolutions == ("coarse", "medium", "fine")
    assert ci.convergence.shake_resolutions == ("coarse",) and ci.shake.enabled


# ---------------------------------------------------------------- patch measures
@pytest.fixture(scope="module")
def cube():
    return box_tet_mesh((0.04, 0.03, 0.02), (4, 3, 2))  # 10 mm cells


def test_nodal_areas_add_up_to_the_surface(cube):
    areas = nodal_areas(cube.rest_positions, cube.surface_faces)
    total = 2 * (0.04 * 0.03 + 0.04 * 0.02 + 0.03 * 0.02)
    assert areas.sum() == pytest.approx(total, rel=1e-12)
    assert np.all(areas[np.setdiff1d(np.arange(cube.vertex_count), cube.surface_vertex_ids)]
                  == 0)
    assert mesh_size(cube) == pytest.approx(0.01)  # axis edges 10 mm are the median


def _frame(points, forces, fingers):
    n = len(points)
    return ContactFrame(time=0.0, points=points, normals=np.tile([0.0, 0.0, -1.0], (n, 1)),
                        normal_forces=forces, finger_ids=np.asarray(fingers, np.int8),
                        object_com=np.zeros(3), object_mass=0.1)


def test_patch_of_a_loaded_face(cube):
    x = cube.rest_positions
    top = np.flatnonzero(np.isclose(x[:, 2], 0.01))          # the whole top face, 5 x 4 nodes
    bottom = np.flatnonzero(np.isclose(x[:, 2], -0.01))
    forces = np.concatenate([np.full(len(top), 0.5), np.linspace(1, 2, len(bottom))])
    fingers = np.r_[np.zeros(len(top)), np.ones(len(bottom))]
    frame = _frame(x[np.r_[top, bottom]], forces, fingers)
    patch = patch_measures(cube, x, frame)
    # the full triangles are the two faces exactly; the nodal areas add a third of every side
    # triangle at the faces' rims
    assert patch.area_faces == pytest.approx(2 * 0.04 * 0.03, rel=1e-12)
    areas = nodal_areas(x, cube.surface_faces)
    assert patch.area == pytest.approx(areas[top].sum() + areas[bottom].sum(), rel=1e-12)
    assert patch.area > patch.area_faces
    assert patch.centres[0] == pytest.approx([0, 0, 0.01], abs=1e-12)
    expected = forces[len(top):] @ x[bottom] / forces[len(top):].sum()
    assert patch.centres[1] == pytest.approx(expected, abs=1e-12)
    one = patch_measures(cube, x, _frame(x[top[:1]], np.ones(1), [0]))  # one loaded corner
    assert one.area == pytest.approx(areas[top[0]]) and one.area_faces == 0
    assert np.isnan(one.centres[1]).all()


def test_points_that_are_not_vertices_have_no_area(cube):
    frame = _frame(np.array([[0.001, 0.002, 0.01]]), np.ones(1), [0])
    patch = patch_measures(cube, cube.rest_positions, frame)
    assert math.isnan(patch.area) and math.isnan(patch.area_faces)
    assert patch.centres[0] == pytest.approx([0.001, 0.002, 0.01])


def test_closing_line_contacts_of_a_box(cube):
    from softgrasp.geometry.gripper import GripperGeometry

    standoff = GripperGeometry().standoff
    pose = [0.0, 0.005, 0.003 - standoff, 1.0, 0.0, 0.0, 0.0]  # grasp centre (0, 5, 3) mm
    hits = closing_line_contacts(cube, pose)
    assert hits == pytest.approx(np.array([[-0.02, 0.005, 0.003], [0.02, 0.005, 0.003]]), abs=1e-12)
    missing = closing_line_contacts(cube, [0.0, 0.05, -standoff, 1.0, 0.0, 0.0, 0.0])
    assert np.isnan(missing).all()


# ---------------------------------------------------------------- analysis
def _rows(resolutions=("coarse", "medium", "fine")):
    """Two grasps whose quantities follow known power laws in h (and one that oscillates)."""
    sizes = dict(zip(resolutions, SIZES, strict=False))
    rows = []
    for index, (q0, order) in enumerate(((1.0, 1.0), (0.5, 2.0))):
        for resolution, h in sizes.items():
            rows.append({
                "task_id": f"box-g{index:03d}-{resolution}", "status": "ok", "object": "box",
                "grasp_index": index, "resolution": resolution, "mesh_size_m": h,
                "vertex_count": int(4e-6 / h ** 3), "target_force_n": 2.0,
                "q_sec_bf_n": q0 + 20 * h ** order, "q_sec_b1_n": q0 * h / 0.01,
                "epsilon_bf_n": {"coarse": 0.3, "medium": 0.32, "fine": 0.31, "timing": 0.315}[
                    resolution],
                "closing_displacement_m": 1e-4 * (1 - 3 * h), "contact_count": 100,
                "contact_area_m2": 1e-3 + 0.1 * h ** 2,
                **{f"patch_centre_{k}_{a}_m": (h if a == "x" else 0.0) for k in (0, 1)
                   for a in "xyz"}})
    return rows


def test_analysis_of_known_power_laws():
    config = ExperimentConfig(name="convergence", objects=("box",), convergence=ConvergenceConfig(
        ("coarse", "medium", "fine"), ("coarse",)))
    analysis = analyse(_rows() + [{"task_id": "failed", "status": "error"}], config)
    summary, detail, meshes, offsets = (rows for _, rows in analysis.tables)
    by = {(r["grasp_index"], r["column"]): r for r in detail}
    for index, order in ((0, 1.0), (1, 2.0)):
        row = by[(index, "q_sec_bf_n")]
        assert row["behaviour"] == "monotone"
        assert row["order_coarse_medium_fine"] == pytest.approx(order, rel=1e-6)
        assert row["limit"] == pytest.approx((1.0, 0.5)[index], rel=1e-6)
        assert row["change_medium_to_fine"] == pytest.approx(
            relative_change(row["at_medium"], row["at_fine"]))
    assert by[(0, "epsilon_bf_n")]["behaviour"] == "oscillating"
    assert math.isnan(by[(0, "epsilon_bf_n")]["limit"])
    assert by[(0, "contact_count")]["behaviour"] == "exact"
    q_sec = next(r for r in summary if r["column"] == "q_sec_bf_n")
    assert q_sec["grasps"] == 2 and q_sec["monotone"] == 2
    assert q_sec["order_median"] == pytest.approx(1.5, rel=1e-6)
    changes = [abs(by[(i, "q_sec_bf_n")]["change_coarse_to_medium"]) for i in (0, 1)]
    assert q_sec["change_coarse_to_medium_max"] == pytest.approx(max(changes))
    assert [r["resolution"] for r in meshes] == ["coarse", "medium", "fine"]
    assert offsets[0]["offset_coarse_m"] == pytest.approx(SIZES[0] - SIZES[2])
    assert analysis.summary["grasps_complete"] == 2 and analysis.summary["rows_ok"] == 6
    # coarse -> medium: Q_sec (BF) of grasp 0 by -5.3 %, epsilon by 6.7 %; then under 5 %
    assert analysis.summary["default_metrics_within_tolerance"] == {
        "coarse->medium": False, "medium->fine": True}
    assert [f.kind for f in analysis.figures] == ["convergence", "convergence"]
    panels = analysis.figures[0].args["panels"]
    assert panels["Q_sec (BF)"]["values"]["box-g000"] == [by[(0, "q_sec_bf_n")][f"at_{r}"]
                                                          for r in ("coarse", "medium", "fine")]


def test_the_ground_truth_takes_its_order_from_the_meshes_it_ran_on():
    """The shake runs on the three coarser of four meshes: its order and limit come from those
    three, the squeeze's from the three finest, and the figures draw both."""
    resolutions = ("coarse", "medium", "fine", "timing")
    config = ExperimentConfig(name="convergence", objects=("box",), convergence=ConvergenceConfig(
        resolutions, resolutions[:3]))
    rows = _rows(resolutions)
    for row in rows:  # a ground truth of order 1.5 with limit 30, missing on the finest mesh
        h = row["mesh_size_m"]
        row["linear_instability_m_s2"] = (30 - 4e4 * h ** 1.5 if row["resolution"] != "timing"
                                          else None)
    analysis = analyse(rows, config)
    summary, detail = analysis.tables[0][1], analysis.tables[1][1]
    by = {(r["grasp_index"], r["column"]): r for r in detail}
    truth = by[(0, "linear_instability_m_s2")]
    assert truth["order_from"] == "coarse_medium_fine" and truth["behaviour"] == "monotone"
    assert truth["order"] == pytest.approx(1.5, rel=1e-6)
    assert truth["limit"] == pytest.approx(30, rel=1e-6)
    assert truth["limit_error"] == pytest.approx(abs(truth["at_fine"] / 30 - 1), rel=1e-6)
    assert math.isnan(truth["order_medium_fine_timing"])
    squeeze = by[(1, "q_sec_bf_n")]
    assert squeeze["order_from"] == "medium_fine_timing"
    assert squeeze["order"] == pytest.approx(2.0, rel=1e-6)
    assert squeeze["order"] == squeeze["order_medium_fine_timing"]
    row = next(r for r in summary if r["column"] == "linear_instability_m_s2")
    assert row["monotone"] == 2 and row["order_median"] == pytest.approx(1.5, rel=1e-6)
    panel = analysis.figures[0].args["panels"]["linear instability"]
    assert math.isnan(panel["values"]["box-g000"][-1])


def test_a_quantity_missing_on_the_finest_mesh_is_drawn(tmp_path, monkeypatch):
    """Relative to its finest value that exists (1.1 at 2 mm), not skipped for the missing one."""
    from matplotlib.axes import Axes

    from softgrasp.plotting.figures import plot_convergence

    drawn = []
    plot = Axes.plot

    def record(self, *args, **kwargs):
        if kwargs.get("label") == "g":
            drawn.append((list(args[0]), list(args[1])))
        return plot(self, *args, **kwargs)

    monkeypatch.setattr(Axes, "plot", record)
    panels = {"q": {"sizes_mm": {"g": [3.0, 2.0, 1.0]}, "values": {"g": [1.32, 1.1, None]}}}
    plot_convergence(panels, tmp_path / "value", mode="value")
    plot_convergence(panels, tmp_path / "error", mode="error")
    (h, ratio), (h_error, error) = drawn
    assert h == [3.0, 2.0] and ratio == pytest.approx([1.2, 1.0])
    assert h_error == [3.0] and error == pytest.approx([0.2])


def test_convergence_figures_draw(tmp_path):
    from softgrasp.plotting.figures import plot_convergence

    config = ExperimentConfig(name="convergence", objects=("box",), convergence=ConvergenceConfig(
        ("coarse", "medium", "fine"), ()))
    for spec in analyse(_rows(), config).figures:
        paths = plot_convergence(out_stem=tmp_path / spec.stem, **spec.args)
        assert {p.suffix for p in paths} == {".png", ".svg"} and all(p.stat().st_size for p in
                                                                     paths)
    with pytest.raises(InvalidInputError, match="mode"):
        plot_convergence({}, tmp_path / "x", mode="both")


def test_a_fake_run_has_the_same_grasps_at_every_resolution(tmp_path):
    """The orchestration without the simulator: registration, typed tasks, resume, analysis."""
    from _fakes import fake_evaluate

    from softgrasp.experiments.config import ShakeConfig, SqueezeConfig
    from softgrasp.experiments.payload import read_task_list
    from softgrasp.experiments.results import load_analysis
    from softgrasp.experiments.run import EXPERIMENT_REGISTRY, run_experiment

    assert EXPERIMENT_REGISTRY["convergence"].kind == "convergence"
    config = ExperimentConfig(
        name="convergence", objects=("box", "tall_cylinder"), grasps_per_object=2, workers=1,
        squeeze=SqueezeConfig(steps=5), shake=ShakeConfig(enabled=True, resolution=25.0),
        convergence=ConvergenceConfig(("coarse", "medium", "fine"), ("coarse",)))
    assert run_experiment(config, tmp_path / "run", evaluate=fake_evaluate,
                          progress=False).tasks_run == 12
    tasks = read_task_list(tmp_path / "run")
    assert [t.task_id for t in tasks[:4]] == ["box-g000-coarse", "tall_cylinder-g000-coarse",
                                              "box-g001-coarse", "tall_cylinder-g001-coarse"]
    assert len(tasks) == 12 and [t.payload.resolution for t in tasks[::4]] == [
        "coarse", "medium", "fine"]
    by_grasp: dict = {}
    for task in tasks:
        by_grasp.setdefault((task.payload.object, task.payload.grasp_index), []).append(task)
    for same in by_grasp.values():
        assert len({t.payload.pose for t in same}) == 1
        assert len({t.payload.squeeze.target_force for t in same}) == 1
        assert same[0].payload.squeeze.target_force > 0  # F* of the coarse mesh
        assert [t.payload.shake.enabled for t in same] == [True, False, False]
    analysis = load_analysis(tmp_path / "run")
    assert analysis.experiment == "convergence" and analysis.summary["grasps"] == 2  # g001 fails
    assert [f.kind for f in analysis.figures] == ["convergence", "convergence"]
    assert run_experiment(config, tmp_path / "run", evaluate=fake_evaluate,  # resumed: done
                          progress=False).tasks_run == 0


# ---------------------------------------------------------------- the CI-sized run
BF_MEDIUM_TO_FINE = 0.10
"""Bound on |relative change| of a default-budget (BF) metric of the CI run's two grasps from
medium to fine: not the 5 % goal, which these grasps miss.

Measured (``softgrasp run convergence_ci``, docs/experiments.md#convergence): the box's grasp
moves by 7.4 % (epsilon), 6.1 % (Q_sec) and 6.4 % (Q_dir), the tall cylinder's by 3.4-3.9 %;
before main's contact-layer rule (d^ = 0.05 h) the largest was 7.3 %, although that change
moved single values by up to 17 %. The change is scatter (the box's Q_sec fell by 7.2 % from
medium to fine before the rule and rises by 6.1 % after it), BF's (1 + e_i)^(1/2) share of the
nodal-area noise on top of the squeeze's own change (the cylinder's finger displacement rises by
9 % from medium to fine). 10 % is the measured 7.4 % with room for such physics changes; the
full configuration's 30 BF values (10 grasps) reach 8.4 % from medium to fine and 15.6 % from
fine to timing, and the budget study's 15.5 %, so it is no bound for every grasp."""


def parse(module, argv):
    parser = argparse.ArgumentParser()
    module.add_args(parser)
    return parser.parse_args(argv)


@pytest.mark.slow
@pytest.mark.sim
def test_convergence_ci_end_to_end(tmp_path, capsys):
    from softgrasp.cli import _run
    from softgrasp.experiments.results import load_analysis, read_results

    run_dir = tmp_path / "run"
    assert _run.run(parse(_run, ["convergence_ci", "--out-dir", str(run_dir),
                                 "--no-progress"])) == 0
    assert "Convergence per quantity" in capsys.readouterr().out
    rows = read_results(run_dir)
    assert len(rows) == 6 and all(r["status"] == "ok" for r in rows), \
        [r["message"] for r in rows]
    grasps: dict[str, dict[str, dict]] = {}
    for row in rows:
        grasps.setdefault(row["object"], {})[row["resolution"]] = row
    assert set(grasps) == {"tall_cylinder", "box"}
    for name, by in grasps.items():
        coarse, medium, fine = by["coarse"], by["medium"], by["fine"]
        # the same grasp: one pose, one target force, the patch where the finest mesh has it
        assert coarse["pose"] == medium["pose"] == fine["pose"]
        assert coarse["target_force_n"] == medium["target_force_n"] == fine["target_force_n"]
        for row in by.values():
            assert row["reached_force_n"] >= row["target_force_n"] * (1 - 1e-9)
            assert row["closing_displacement_m"] > 0
            assert fine["contact_area_faces_m2"] > 0
            assert row["contact_area_m2"] > row["contact_area_faces_m2"]
        for row in (coarse, medium):
            centres = [np.array([row[f"patch_centre_{k}_{a}_m"] - fine[f"patch_centre_{k}_{a}_m"]
                                 for a in "xyz"]) for k in (0, 1)]
            assert max(np.linalg.norm(c) for c in centres) < \
                SAME_GRASP_TOLERANCE * coarse["mesh_size_m"], name
        # the ground truth on the coarse mesh only
        assert coarse["pickup_success"] is not None and math.isfinite(
            coarse["linear_instability_m_s2"])
        assert medium["pickup_success"] is None and math.isnan(fine["linear_instability_m_s2"])
        assert coarse["mesh_size_m"] > medium["mesh_size_m"] > fine["mesh_size_m"]
        assert fine["contact_count"] > medium["contact_count"]
        for metric in ("epsilon", "q_sec", "q_dir"):
            # the paper's B1 shrinks with the contact count (lambda_i ~ F / n) ...
            assert fine[f"{metric}_b1_n"] < medium[f"{metric}_b1_n"], (name, metric)
            # ... the default BF has no such trend, but scatters (see BF_MEDIUM_TO_FINE)
            change = relative_change(medium[f"{metric}_bf_n"], fine[f"{metric}_bf_n"])
            assert abs(change) < BF_MEDIUM_TO_FINE, (name, metric, change)
    analysis = load_analysis(run_dir)
    detail = analysis.tables[1][1]
    bf = [abs(r["change_medium_to_fine"]) for r in detail
          if r["column"] in ("epsilon_bf_n", "q_sec_bf_n", "q_dir_bf_n")]
    b1 = [abs(r["change_medium_to_fine"]) for r in detail
          if r["column"] in ("epsilon_b1_n", "q_sec_b1_n", "q_dir_b1_n")]
    # pooled, BF moves by less than half as much as B1 (measured medians: 5.0 % against
    # 22.8 %; 2.6 % against 26 % before the contact-layer rule; B1's is a trend, ~F / n)
    assert np.median(bf) < 0.5 * np.median(b1), (bf, b1)
    assert {"convergence_values", "convergence_errors"} <= {
        p.stem for p in (run_dir / "figures").glob("*.svg")}
    report = (run_dir / "report.html").read_text()  # figures inlined, found by caption
    assert "Relative difference from that value" in report and "<svg" in report

"""Planning with damage limits and a lift of the best grasps, the planning experiment's
statistics against hand-computed answers, strict JSON, and the answer-first report."""

import json
import math

import numpy as np
import pytest
from _fakes import fake_evaluate
from _report_fakes import STRETCH, damaged_evaluate, fake_pickup, stretched_evaluate

from softgrasp.errors import InvalidConfigError
from softgrasp.experiments import plan as plan_module
from softgrasp.experiments import planning
from softgrasp.experiments.columns import glossary
from softgrasp.experiments.config import (
    ExperimentConfig,
    PlanningConfig,
    ShakeConfig,
    SqueezeConfig,
    config_from_dict,
)
from softgrasp.experiments.plan import plan_config
from softgrasp.experiments.results import load_analysis
from softgrasp.experiments.run import run_experiment


def strict_loads(text):
    def refuse(constant):
        raise AssertionError(f"non-strict JSON constant {constant}")

    return json.loads(text, parse_constant=refuse)


def test_plan_limits_pickup_strict_json_and_report(tmp_path, monkeypatch, capsys):
    from softgrasp.cli import _report, main
    from softgrasp.cli._plan import print_summary

    monkeypatch.setattr(plan_module, "evaluate_pickup", fake_pickup)
    config = plan_config("box", candidates=6, top=3, quality=0.05, workers=1, steps=4,
                         max_stress=4500.0, max_deformation=3.5e-4)
    run_dir = tmp_path / "plan"
    run_experiment(config, run_dir, evaluate=damaged_evaluate, progress=False)
    ranking = strict_loads((run_dir / "ranking.json").read_text())
    ranked = {g["task_id"] for g in ranking["grasps"]}
    # grasp 1 diverged; grasps 3, 4, 5 are over 3.5e-4 m (3 also exactly at no stress limit)
    assert ranked == {"box-g000", "box-g002"}
    excluded = {e["task_id"]: e["excluded_by"] for e in ranking["excluded"]}
    assert excluded["box-g003"] == "--max-deformation 0.35 mm"
    assert excluded["box-g004"] == "--max-stress 4.5 kPa; --max-deformation 0.35 mm"
    assert [f["task_id"] for f in ranking["failed"]] == ["box-g001"]
    assert "no equilibrium" in ranking["failed"][0]["message"]
    lifted = {g["task_id"]: g.get("pickup_success") for g in ranking["grasps"]}
    assert lifted == {"box-g000": False, "box-g002": True}
    sentences = {g["task_id"]: g["sentence"] for g in ranking["grasps"]}
    assert "dropped when lifted in simulation (a finger lost contact)" in \
        sentences["box-g000"].lower()
    assert "held when lifted" in sentences["box-g002"].lower()
    analysis = load_analysis(run_dir)
    strict_loads((run_dir / "analysis.json").read_text())
    assert analysis.summary["excluded"] == 3 and analysis.summary["failed"] == 1
    assert analysis.summary["held"] == 1 and analysis.summary["lifted"] == 2
    assert analysis.paragraphs[0].startswith("Best grasp: #1 ")
    # the terminal: answer first, each quantity once, a legend for the short names
    print_summary(analysis, 1.0)
    out = capsys.readouterr().out
    header = next(line for line in out.splitlines() if line.strip().startswith("rank"))
    assert len(header.split()) == len(set(header.split()))
    assert "legend: " in out and out.index("Best grasp") < out.index("rank")
    # the report: the ranking, the exclusions and why, a glossary of every column shown
    report = _report.write_run_report(run_dir)
    page = report.read_text()
    assert page.index("Answer") < page.index("The best grasps on box") < page.index("Ranking")
    assert "Excluded by a limit (3)" in page and "Candidates without a score (1)" in page
    assert "(no description yet)" not in page
    assert page.index("Glossary") < page.index("Analysis parameters, configuration")
    # a failed grasp asked for by name is a clear error naming it and the way out
    assert main(["report", str(run_dir), "--grasp", "box-g001"]) == 2
    error = capsys.readouterr().err
    assert "box-g001 has no result to show" in error and "status 'diverged'" in error
    assert len(error.strip().splitlines()) == 1
    assert main(["report", str(run_dir), "--grasp", "nosuch"]) == 2
    assert "no grasp 'nosuch'" in capsys.readouterr().err


def test_plan_with_saved_trajectories_shows_deformed_states(tmp_path):
    from softgrasp.cli import _report
    from softgrasp.experiments.evaluate import load_mesh
    from softgrasp.experiments.report import report_sections
    from softgrasp.experiments.results import read_results

    config = plan_config("box", candidates=4, top=2, workers=1, steps=4, pickup=False)
    run_experiment(config, tmp_path / "plan", evaluate=stretched_evaluate, progress=False)
    rows = read_results(tmp_path / "plan")
    _, sections, _ = report_sections(tmp_path / "plan", rows)
    scene = next(s.scene for s in sections if s.scene is not None)
    assert len(scene.glyphs) == 2 and len(scene.states) == 3  # at rest + two deformed
    deformed = scene.states[scene.glyphs[0].state]
    # by hand: a uniform stretch moves a vertex by STRETCH times its distance from the centre
    mesh = load_mesh("box", "coarse")
    ids = mesh.surface_vertex_ids
    distance = np.linalg.norm(mesh.rest_positions[ids] - mesh.rest_center_of_volume, axis=1)
    np.testing.assert_allclose(deformed.fields["deformation"], STRETCH * distance, atol=1e-12)
    np.testing.assert_allclose(deformed.fields["stress"], 1000.0)
    assert len(deformed.points) == 2
    page = _report.write_run_report(tmp_path / "plan").read_text()
    assert "deformation (rigid motion removed)" in page


def test_plan_samples_candidates_on_the_object_as_it_rests(tmp_path, monkeypatch):
    """An object that moves when it settles (here: a fake settle that slides it 7 mm along x and
    lifts it 1 mm) gets candidates that follow it: the same candidates, moved with it."""
    from softgrasp.experiments import evaluate
    from softgrasp.sim.protocols import Settled

    seen = []

    def settle_moving_by(shift):
        def settled(mesh, material, settings=None, cache_dir=None):
            seen.append(cache_dir)
            return Settled(mesh.rest_positions + shift, "fake", 1, 0.0, 0.0)
        return settled

    config = plan_config("box", candidates=5, top=2, workers=1, steps=4)
    shift = np.array([0.007, 0.0, 0.001])
    monkeypatch.setattr(evaluate, "settled_object", settle_moving_by(np.zeros(3)))
    in_place = plan_module.build_tasks(config, tmp_path / "a")
    monkeypatch.setattr(evaluate, "settled_object", settle_moving_by(shift))
    moved = plan_module.build_tasks(config, tmp_path / "b")
    assert seen == [tmp_path / "a" / evaluate.SETTLE_DIR, tmp_path / "b" / evaluate.SETTLE_DIR]
    assert len(moved) == 5
    for a, b in zip(in_place, moved, strict=True):
        np.testing.assert_allclose(np.subtract(b.payload.pose[:3], a.payload.pose[:3]), shift,
                                   atol=1e-9)
        assert abs(np.dot(a.payload.pose[3:], b.payload.pose[3:])) == pytest.approx(1.0)


def test_plan_limits_must_be_positive():
    with pytest.raises(InvalidConfigError, match="plan.max_stress"):
        config_from_dict({"name": "plan", "plan": {"max_stress": -1.0}})
    with pytest.raises(InvalidConfigError, match="planning.metrics"):
        ExperimentConfig(name="planning", planning=PlanningConfig(metrics=("speed",)))


def test_auc_bootstrap_and_random_choice_by_hand():
    # pairs (held, dropped): (.9,.8) (.9,.1) (.3,.8) (.3,.1) -> 3 of 4 ordered right
    assert planning.auc([0.9, 0.8, 0.3, 0.1], [True, False, True, False]) == 0.75
    assert planning.auc([0.5, 0.5], [True, False]) == 0.5  # a tie counts one half
    assert math.isnan(planning.auc([0.1, 0.2], [True, True]))
    rate, low, high = planning.bootstrap_rate([[1, 1, 0, 0], [1, 1]], resamples=2000,
                                              confidence=0.95, rng=np.random.default_rng(0))
    assert rate == pytest.approx(4 / 6) and 0.3 < low < rate < high <= 1.0
    # the second object never varies: a resample keeps its two successes
    assert low >= 2 / 6
    rate, low, high = planning.bootstrap_rate([[1, 0]], resamples=0, confidence=0.95,
                                              rng=np.random.default_rng(0))
    assert rate == 0.5 and math.isnan(low) and math.isnan(high)
    rows = [{"task_id": f"o-g{i}"} for i in range(10)]
    first = planning.random_k(rows, 4, seed=0, object_index=1)
    assert first == planning.random_k(rows, 4, seed=0, object_index=1) and len(first) == 4
    assert first != planning.random_k(rows, 4, seed=0, object_index=2)


def hand_rows():
    """Two objects x 4 candidates: the metric Q_sec (BF, uncapped) orders them, epsilon the
    reverse."""
    rows = []
    truth = {"a": [(True, 12.0), (True, 4.0), (False, 0.0), (True, 1.0)],
             "b": [(True, 6.0), (False, 0.0), (True, 3.0), (False, 0.0)]}
    for obj, outcomes in truth.items():
        for i, (held, accel) in enumerate(outcomes):
            rows.append({"task_id": f"{obj}-g{i:03d}", "status": "ok", "object": obj,
                         "grasp_index": i, "q_sec_bf_uncapped_n": 1.0 - 0.1 * i,
                         "q_sec_b3_n": 1.0, "epsilon_bf_n": 0.1 * i, "volume_bf_n6": math.nan,
                         "pickup_success": held, "linear_instability_m_s2": accel,
                         "min_failure_accel_m_s2": accel / 2})
    rows.append({"task_id": "b-g004", "status": "diverged", "object": "b", "grasp_index": 4})
    return rows


def test_planning_analysis_by_hand():
    config = ExperimentConfig(name="planning", planning=PlanningConfig(
        top=2, metrics=("gravity", "epsilon"), shake_levels=(2.5, 5.0)))
    analysis = planning.analyse(hand_rows(), config)
    wide = {r["chosen_by"]: r for r in analysis.tables[0][1]}
    by_q = wide["top 2 by Q_sec uncapped, BF"]
    by_eps = wide["top 2 by epsilon (Ferrari-Canny), BF"]
    table = {(r["chosen_by"], r["level"]): r["success_rate"] for r in analysis.summary["table"]}
    q, eps = by_q["chosen_by"], by_eps["chosen_by"]
    # Q picks a-g000, a-g001 (held 12, 4) and b-g000, b-g001 (held 6, dropped)
    assert table[(q, "pickup")] == 3 / 4
    assert table[(q, "shake 2.5 m/s^2")] == 3 / 4 and table[(q, "shake 5 m/s^2")] == 2 / 4
    # epsilon picks a-g003, a-g002 (1.0, dropped) and b-g003, b-g002 (dropped, 3.0)
    assert table[(eps, "pickup")] == 2 / 4 and table[(eps, "shake 2.5 m/s^2")] == 1 / 4
    assert table[("every candidate", "pickup")] == 5 / 8  # the diverged grasp is left out
    # every direction at 5 m/s^2: only a-g000 (min 6) for Q
    strict_table = {(r["chosen_by"], r["level"]): r["success_rate"] for r in analysis.tables[2][1]}
    assert strict_table[(q, "shake 5 m/s^2")] == 1 / 4
    # AUC for pickup: a: held scores .9 1.0 .7 vs dropped .8 -> (1 + 1 + 0) / 3; b: (1, .8)
    # vs (.9, .7) -> (1 + 1 + 0 + 1) / 4
    aucs = {(r["object"], r["metric"]): r["auc"] for r in analysis.tables[3][1]}
    assert aucs[("a", "Q_sec uncapped, BF")] == pytest.approx(2 / 3)
    assert aucs[("b", "Q_sec uncapped, BF")] == pytest.approx(3 / 4)
    assert by_q["auc"] == pytest.approx((2 / 3 + 3 / 4) / 2) and by_q["auc_objects"] == 2
    assert analysis.summary["failed"] == 1 and analysis.summary["executed"] == 8
    strict_loads(analysis.to_json())
    assert not [g for g in glossary(k for _, t in analysis.tables for r in t for k in r)
                if g["meaning"] == "(no description yet)"]


def test_planning_analysis_on_a_shake_ladder_counts_every_direction():
    """On a ladder only "held in every direction at a" is known: the headline uses it and the
    mean-based table is not made."""
    config = ExperimentConfig(name="planning", shake=ShakeConfig(levels=(2.5, 5.0)),
                              planning=PlanningConfig(top=2, metrics=("gravity", "epsilon"),
                                                      shake_levels=(2.5, 5.0)))
    analysis = planning.analyse(hand_rows(), config)
    table = {(r["chosen_by"], r["level"]): r["success_rate"] for r in analysis.summary["table"]}
    q = "top 2 by Q_sec uncapped, BF"
    # Q's four: worst directions 6 and 2 on a, 3 and dropped on b: two reach 2.5, one 5
    assert table[(q, "pickup")] == 3 / 4
    assert table[(q, "shake 2.5 m/s^2")] == 2 / 4 and table[(q, "shake 5 m/s^2")] == 1 / 4
    assert [name for name, _ in analysis.tables].count(
        "Shake success when every one of the 16 directions must hold") == 0
    assert analysis.parameters["success_shake_reading"] == "every direction"
    assert "every one of the 16 directions" in analysis.paragraphs[0]


def test_planning_levels_must_be_on_the_shake_ladder():
    with pytest.raises(InvalidConfigError, match=r"planning.shake_levels \[10.0\]"):
        ExperimentConfig(name="planning", shake=ShakeConfig(levels=(2.5, 5.0)),
                         planning=PlanningConfig(shake_levels=(2.5, 5.0, 10.0)))
    with pytest.raises(InvalidConfigError, match="shake.levels"):
        ShakeConfig(levels=(5.0,), criterion="contact-loss")
    with pytest.raises(InvalidConfigError, match="every shake.levels value"):
        ShakeConfig(levels=(5.0, -1.0))


def test_planning_run_with_a_fake_evaluation_and_its_report(tmp_path, capsys):
    from softgrasp.cli import _report

    config = ExperimentConfig(name="planning", objects=("box", "tall_cylinder"),
                              grasps_per_object=5, workers=1, squeeze=SqueezeConfig(steps=3),
                              planning=PlanningConfig(top=2))
    result = run_experiment(config, tmp_path / "run", evaluate=fake_evaluate, progress=False)
    assert result.analysis.experiment == "planning" and len(result.rows) == 10
    page = _report.write_run_report(tmp_path / "run").read_text()
    assert (tmp_path / "run" / "figures" / "planning_success_rates.svg").exists()
    assert page.index("Success rate of the chosen grasps") < page.index("Every grasp")
    assert "(no description yet)" not in page
    with pytest.raises(InvalidConfigError, match="shake.enabled"):
        run_experiment(config.with_overrides(shake=config.shake.__class__(enabled=False)),
                       tmp_path / "noshake", evaluate=fake_evaluate, progress=False)


@pytest.mark.slow
@pytest.mark.sim
def test_planning_ci_end_to_end(tmp_path, capsys):
    """The CI-sized planning experiment with the real simulator (1 object x 3 grasps)."""
    from softgrasp.cli import main

    out = tmp_path / "run"
    assert main(["run", "planning_ci", "--out-dir", str(out), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "Success rate of the chosen grasps" in text and "legend:" in text
    analysis = load_analysis(out)
    assert analysis.summary["candidates"] == 3
    rates = [r["success_rate"] for r in analysis.summary["table"]]
    assert all(r is None or 0 <= r <= 1 for r in rates)
    page = (out / "report.html").read_text()
    assert "planning_success_rates" in page or "<svg" in page

"""Run directories of every experiment with a fake evaluation: resume, statuses, outputs."""

import argparse
import functools
import json
import re

import numpy as np
import pytest
from _fakes import fake_evaluate, read_log

from softgrasp.errors import InvalidConfigError
from softgrasp.experiments.config import (
    ExperimentConfig,
    ShakeConfig,
    SqueezeConfig,
    TimingConfig,
    config_from_dict,
    config_toml,
    load_config,
)
from softgrasp.experiments.results import load_analysis, read_results
from softgrasp.experiments.run import resolve_config, run_experiment

OBJECTS = ("box", "tall_cylinder")


def small_config(name="monotonicity", **changes):
    base = ExperimentConfig(name=name, objects=OBJECTS, grasps_per_object=4, workers=1,
                            squeeze=SqueezeConfig(steps=5))
    return base.with_overrides(**changes)


def render(run_dir):
    from softgrasp.cli._report import write_run_report

    return write_run_report(run_dir)


def test_resume_after_a_crash_skips_finished_grasps(tmp_path):
    config = small_config()
    log = tmp_path / "calls.txt"
    crashing = functools.partial(fake_evaluate, call_log=str(log), crash_on="tall_cylinder-g002")
    with pytest.raises(RuntimeError, match="simulated crash"):
        run_experiment(config, tmp_path / "run", evaluate=crashing, progress=False)
    first = read_log(log)
    assert first[-1] == "tall_cylinder-g002" and len(first) == 6  # objects interleave
    log.unlink()
    result = run_experiment(config, tmp_path / "run", progress=False,
                            evaluate=functools.partial(fake_evaluate, call_log=str(log)))
    assert read_log(log) == ["tall_cylinder-g002", "box-g003", "tall_cylinder-g003"]
    assert result.tasks_run == 3 and len(result.rows) == 8
    again = run_experiment(config, tmp_path / "run", evaluate=crashing, progress=False)
    assert again.tasks_run == 0


def test_a_stopped_run_is_tabled_and_reported_as_partial(tmp_path, capsys):
    from softgrasp.cli import main

    config = small_config()
    crashing = functools.partial(fake_evaluate, crash_on="box-g002")
    with pytest.raises(RuntimeError, match="simulated crash"):
        run_experiment(config, tmp_path / "run", evaluate=crashing, progress=False)
    assert main(["report", str(tmp_path / "run"), "--partial"]) == 0
    assert "4 of 8 grasps finished" in capsys.readouterr().out
    rows = read_results(tmp_path / "run")
    assert [r["task_id"] for r in rows] == ["box-g000", "tall_cylinder-g000", "box-g001",
                                            "tall_cylinder-g001"]
    analysis = load_analysis(tmp_path / "run")
    assert analysis.summary["tasks_finished"] == 4 and analysis.summary["tasks_total"] == 8
    assert analysis.paragraphs[0].startswith("Partial run: 4 of 8")
    assert "Partial run" in (tmp_path / "run" / "report.html").read_text()
    # Finishing the run replaces the partial table and analysis.
    run_experiment(config, tmp_path / "run", evaluate=fake_evaluate, progress=False)
    assert len(read_results(tmp_path / "run")) == 8
    assert "tasks_finished" not in load_analysis(tmp_path / "run").summary


def test_partial_report_of_an_empty_directory_is_a_clear_error(tmp_path, capsys):
    from softgrasp.cli import main

    assert main(["report", str(tmp_path), "--partial"]) == 2
    assert "not a run directory" in capsys.readouterr().err


@pytest.mark.parametrize("workers", [1, 2])
def test_monotonicity_outputs_are_consistent(tmp_path, workers):
    config = small_config(workers=workers)
    run_dir = tmp_path / "run"
    text = config_toml(config)
    result = run_experiment(config, run_dir, config_text=text, evaluate=fake_evaluate,
                            progress=False)
    rows = read_results(run_dir)
    assert len(rows) == len(result.rows) == len(list((run_dir / "tasks").glob("*.json"))) == 8
    statuses = {r["task_id"]: r["status"] for r in rows}
    assert statuses["box-g001"] == "diverged" and statuses["tall_cylinder-g001"] == "diverged"
    assert sum(s == "ok" for s in statuses.values()) == 6
    assert rows[0]["curve_force_n"] and isinstance(rows[0]["curve_force_n"][0], float)
    # config.json round-trips, config.toml is the text given, environment is recorded
    assert config_from_dict(json.loads((run_dir / "config.json").read_text())) == config
    assert (run_dir / "config.toml").read_text() == text
    assert load_config(run_dir / "config.toml") == config
    env = json.loads((run_dir / "environment.json").read_text())
    assert env["packages"]["numpy"] and "git_revision" in env
    analysis = load_analysis(run_dir)
    table = {r["metric"]: r for r in analysis.summary["table"]}
    assert set(table) >= {"epsilon (BF)", "Q_sec (BF)", "Q_sec uncapped (BF)", "GWS volume (BF)",
                          "epsilon (B1)", "Q_sec (B1)", "Q_sec (B3)", "GWS volume (B1)"}
    for entry in table.values():  # the fake metric is a noisy increasing function of the truth
        assert -1 <= entry["p2_mon_signed"] <= 1 and -1 <= entry["spearman"] <= 1
    assert analysis.parameters["P2"]["bootstrap"] == config.analysis.bootstrap
    report = render(run_dir)
    for obj in OBJECTS:
        assert (run_dir / "figures" / f"monotonicity_{obj}.png").exists()
        assert (run_dir / "figures" / f"monotonicity_{obj}.svg").exists()
    page = report.read_text()
    assert "<svg" in page and "softgraspViewer" in page and "Radial loads" in page
    assert not re.search(r"""(src|href)\s*=\s*["']?https?:""", page)  # self-contained


def test_a_different_config_in_the_same_run_dir_is_refused(tmp_path):
    run_experiment(small_config(), tmp_path / "run", evaluate=fake_evaluate, progress=False)
    with pytest.raises(InvalidConfigError, match="different configuration"):
        run_experiment(small_config(seed=3), tmp_path / "run", evaluate=fake_evaluate,
                       progress=False)


def test_force_sweep_and_timing_and_plan(tmp_path):
    sweep = small_config("force_sweep", squeeze=SqueezeConfig(force_levels=(1.0, 2.0, 3.0, 4.0)))
    result = run_experiment(sweep, tmp_path / "sweep", evaluate=fake_evaluate, progress=False)
    onsets = result.analysis.summary["plateau_onsets_n"]
    assert set(onsets) >= {"Q_sec (BF)", "Q_sec (B1)", "Q_sec (B3)"}
    plateau = {r["budget"]: r for r in result.analysis.summary["plateau_reached"]}
    assert plateau["B3"]["reach_m_g_plateau_at_max_force"] >= \
        plateau["B1"]["reach_m_g_plateau_at_max_force"]
    render(tmp_path / "sweep")
    assert (tmp_path / "sweep" / "figures" / "quality_vs_force_average.svg").exists()
    assert (tmp_path / "sweep" / "figures" / "quality_vs_force_box.svg").exists()

    timing = small_config("timing", timing=TimingConfig(resolutions=("coarse",),
                                                        grasps_per_resolution=2))
    result = run_experiment(timing, tmp_path / "timing", evaluate=fake_evaluate, progress=False)
    assert [r["resolution"] for r in result.analysis.summary["table"]] == ["coarse"]
    render(tmp_path / "timing")
    assert (tmp_path / "timing" / "figures" / "timing.svg").exists()

    from softgrasp.experiments.plan import plan_config
    from softgrasp.io.grasps import read_grasps

    config = plan_config("box", candidates=5, top=2, quality=0.05, workers=1, steps=4,
                         pickup=False)
    result = run_experiment(config, tmp_path / "plan", evaluate=fake_evaluate, progress=False)
    top = read_grasps(tmp_path / "plan" / "top_grasps.h5")
    assert top.shape == (2, 7)
    ranking = json.loads((tmp_path / "plan" / "ranking.json").read_text())["grasps"]
    assert [g["rank"] for g in ranking] == list(range(1, len(ranking) + 1))
    assert ranking[0]["q_sec_bf_uncapped_n"] >= ranking[-1]["q_sec_bf_uncapped_n"]
    assert {"q_sec_bf_n", "q_sec_b1_n", "q_sec_b3_n", "epsilon_bf_n"} <= set(ranking[0])
    assert len(ranking) == 4  # grasp 1 diverged and is not ranked
    assert (read_grasps(tmp_path / "plan" / "top_grasps.json") == top).all()
    assert ranking[0]["min_squeeze_force_n"] <= ranking[0]["target_force_n"]


def test_named_experiments_and_cli_overrides(tmp_path, monkeypatch):
    config, text = resolve_config("ci_small")
    assert config.grasps_per_object == 3 and "CI size" in text
    config, _ = resolve_config("force_sweep")
    assert config.squeeze.force_levels[-1] == 20.0
    with pytest.raises(InvalidConfigError):
        resolve_config("no_such_experiment")
    from softgrasp.cli import _run

    parser = argparse.ArgumentParser()
    _run.add_args(parser)
    args = parser.parse_args(["ci_small", "--objects", "box", "--grasps", "2", "--no-shake",
                              "--out-dir", str(tmp_path / "cli"), "--workers", "1",
                              "--no-progress"])
    from softgrasp.experiments.run import run_experiment as real

    monkeypatch.setitem(real.__kwdefaults__, "evaluate", fake_evaluate)
    assert _run.run(args) == 0
    saved = json.loads((tmp_path / "cli" / "config.json").read_text())
    assert saved["objects"] == ["box"] and saved["grasps_per_object"] == 2
    assert saved["shake"]["enabled"] is False
    assert (tmp_path / "cli" / "report.html").exists()


def test_ray_path_without_ray_says_how_to_install(tmp_path, monkeypatch):
    import builtins

    real_import = builtins.__import__

    def no_ray(name, *args, **kwargs):
        if name == "ray":
            raise ImportError("No module named 'ray'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    with pytest.raises(InvalidConfigError, match=r"pip install softgrasp\[ray\]"):
        run_experiment(small_config(), tmp_path / "run", ray_address="local",
                       evaluate=fake_evaluate, progress=False)


def test_unknown_config_keys_and_values_are_rejected():
    with pytest.raises(InvalidConfigError, match="unknown key"):
        config_from_dict({"plan": {"metrik": "gravity"}})
    with pytest.raises(InvalidConfigError, match="plan.metric"):
        config_from_dict({"plan": {"metric": "speed"}})
    with pytest.raises(InvalidConfigError, match="name"):
        config_from_dict({"name": "shake_everything"})
    assert ExperimentConfig(shake=ShakeConfig(enabled=False)).shake.enabled is False


def test_report_command_rebuilds_figures_and_page(tmp_path, capsys):
    from softgrasp.cli import _report

    run_experiment(small_config(), tmp_path / "run", evaluate=fake_evaluate, progress=False)
    args = argparse.Namespace(run_dir=tmp_path / "run", grasp="box-g002", reanalyse=True,
                              partial=False)
    assert _report.run(args) == 0
    assert "report.html" in capsys.readouterr().out
    page = (tmp_path / "run" / "report.html").read_text()
    assert "Gravity metric in force space: box-g002" in page
    missing = argparse.Namespace(run_dir=tmp_path / "nothing", grasp=None, reanalyse=False,
                                 partial=False)
    from softgrasp.errors import InvalidInputError

    with pytest.raises(InvalidInputError, match="no such run directory"):
        _report.run(missing)
    (tmp_path / "nothing").mkdir()
    with pytest.raises(InvalidInputError, match="not a finished run"):
        _report.run(missing)


def test_timing_ground_truth_counts_only_grasps_whose_pickup_held():
    from softgrasp.experiments import timing

    def row(pickup, shake_s):
        return {"status": "ok", "resolution": "coarse", "vertex_count": 400,
                "squeeze_wall_time_s": 1.0, "metrics_wall_time_s": 0.5,
                "metric_wall_time_s": 1.5, "shake_wall_time_s": shake_s,
                "shake_cpu_time_s": shake_s, "simulate_cpu_time_s": 1.0 + shake_s,
                "metrics_cpu_time_s": 0.5, "newton_iterations_total": 10,
                "pickup_success": pickup}

    rows = [row(True, 40.0), row(False, 0.3), row(True, 60.0)]
    (entry,) = timing.analyse(rows, small_config("timing")).summary["table"]
    assert entry["grasps"] == 3 and entry["ground_truth_grasps"] == 2
    assert entry["ground_truth_s"] == 50.0 and entry["ground_truth_cpu_s"] == 50.0
    assert entry["metric_total_s"] == 1.5


def test_monotonicity_second_average_leaves_out_objects_with_too_few_holds():
    from softgrasp.experiments import monotonicity

    rng = np.random.default_rng(4)
    rows = []
    for name, holds in (("box", 12), ("pear", 12), ("torus", 1)):
        for g in range(12):
            quality = float(rng.uniform(0.1, 1.0))
            truth = 40 * quality + float(rng.normal(0, 2)) if g < holds else 0.0
            rows.append({"status": "ok", "object": name, "grasp_index": g,
                         "linear_instability_m_s2": truth, "epsilon_bf_n": quality,
                         "volume_bf_n6": quality, "q_sec_bf_n": quality, "q_dir_bf_n": quality,
                         "q_sec_b3_n": quality, "q_dir_b3_n": quality})
    analysis = monotonicity.analyse(rows, small_config(objects=("box", "pear", "torus")))
    summary = analysis.summary
    assert summary["held_per_object"] == {"box": 12, "pear": 12, "torus": 1}
    assert summary["objects_left_out_of_supported"] == ["torus"]
    per_object = {(r["object"], r["metric"]): r for r in analysis.tables[2][1]}
    everyone = {r["metric"]: r for r in summary["table"]}
    supported = {r["metric"]: r for r in summary["table_supported"]}
    for metric in everyone:
        spearman = [per_object[(n, metric)]["spearman"] for n in ("box", "pear", "torus")]
        assert everyone[metric]["objects"] == 3 and supported[metric]["objects"] == 2
        assert everyone[metric]["spearman"] == pytest.approx(np.mean(spearman))
        assert supported[metric]["spearman"] == pytest.approx(np.mean(spearman[:2]))
        assert supported[metric]["spearman"] > 0.8 and per_object[("torus", metric)]["held"] == 1


def test_a_snapshot_of_a_finished_run_is_its_table_and_a_failed_copy_is_an_error(tmp_path,
                                                                                 monkeypatch):
    import shutil

    from softgrasp.errors import OutputPathError
    from softgrasp.experiments.run import snapshot_run

    run_experiment(small_config(), tmp_path / "run", evaluate=fake_evaluate, progress=False)
    finished, total = snapshot_run(tmp_path / "run", tmp_path / "copy")
    assert finished == total == len(read_results(tmp_path / "run"))
    assert read_results(tmp_path / "copy") == read_results(tmp_path / "run")
    assert load_analysis(tmp_path / "copy").tables == load_analysis(tmp_path / "run").tables

    def full_disk(*_args, **_kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(shutil, "copyfile", full_disk)
    with pytest.raises(OutputPathError, match=r"snapshot of .*run into .*other failed \(.*"
                                              r"[Nn]o space left.*\); free space"):
        snapshot_run(tmp_path / "run", tmp_path / "other")


def test_monotonicity_pairs_metrics_with_the_differences_of_the_table_and_an_interval():
    """The paired table's differences are those of the Table I means (computed apart, by
    protocol P2), its intervals hold them, and a metric that tracks the ground truth beats a
    noisy one clearly; B1 and B3 absent from the rows: their pairs are left out."""
    from softgrasp.experiments import monotonicity

    rng = np.random.default_rng(5)
    rows = []
    for name in ("box", "pear", "capsule"):
        for g in range(20):
            truth = float(rng.uniform(1, 40))
            good, bad = truth + float(rng.normal(0, 2)), truth + float(rng.normal(0, 30))
            rows.append({"status": "ok", "object": name, "grasp_index": g,
                         "linear_instability_m_s2": truth, "q_sec_bf_n": good,
                         "q_sec_bf_uncapped_n": good, "epsilon_bf_n": bad,
                         "volume_bf_n6": bad, "q_dir_bf_n": good})
    analysis = monotonicity.analyse(rows, small_config(objects=("box", "pear", "capsule")))
    title, paired = analysis.tables[3]
    assert title.startswith("Paired differences")
    assert [r["comparison"] for r in paired] == ["Q_sec (BF) - epsilon (BF)",
                                                 "Q_sec (BF) - GWS volume (BF)"]
    means = {r["metric"]: r["spearman"] for r in analysis.summary["table"]}
    for row, other in zip(paired, ("epsilon (BF)", "GWS volume (BF)"), strict=True):
        assert row["objects"] == 3 and row["objects_supported"] == 3
        assert row["spearman_difference"] == pytest.approx(means["Q_sec (BF)"] - means[other])
        assert row["spearman_difference_supported"] == row["spearman_difference"]
        assert 0 < row["spearman_difference_ci_low"] < row["spearman_difference"] \
            < row["spearman_difference_ci_high"]

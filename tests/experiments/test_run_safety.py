"""Run directories that cannot be corrupted (in-process): temporary files, failed starts,
re-analysis without re-simulation, resets of failed runs, atomic figures."""

from __future__ import annotations

import dataclasses
import functools
import json

import pytest
from _fakes import fake_evaluate, read_log

from softgrasp._files import is_temporary, locked_folder, remove_temporaries
from softgrasp.errors import (
    InvalidConfigError,
    RunDirectoryError,
    RunFailedError,
    SolverDivergedError,
)
from softgrasp.experiments.config import ExperimentConfig, ShakeConfig, SqueezeConfig
from softgrasp.experiments.results import load_analysis, read_results
from softgrasp.experiments.run import run_experiment
from softgrasp.experiments.runner import load_results


def small(**changes):
    config = ExperimentConfig(name="monotonicity", objects=("box", "tall_cylinder"),
                              grasps_per_object=3, workers=1, squeeze=SqueezeConfig(steps=3),
                              shake=ShakeConfig(enabled=False))
    return dataclasses.replace(config, **changes)


def logged(log):
    return functools.partial(fake_evaluate, call_log=str(log))


def always_diverges(task):
    raise SolverDivergedError("no equilibrium", step=1, residual=1.0, iterations=3)


def test_temporary_files_are_ignored_and_removed_on_start(tmp_path):
    run_dir = tmp_path / "run"
    run_experiment(small(), run_dir, evaluate=fake_evaluate, progress=False)
    stale = [run_dir / "tasks" / ".box-g000.0123456789ab.tmp.json",   # a killed writer's
             run_dir / "trajectories" / ".x.0123456789ab.tmp.h5",
             run_dir / ".results.0123456789ab.tmp.csv"]
    for path in stale:
        path.parent.mkdir(exist_ok=True)
        path.write_bytes(b"")                                         # 0 bytes: not JSON
    assert all(is_temporary(p) for p in stale)
    assert len(load_results(run_dir)) == 6                            # skipped by the loader
    keep = run_dir / ".hidden.tmpl"                                   # not one of ours
    keep.write_text("x")
    again = run_experiment(small(), run_dir, evaluate=fake_evaluate, progress=False)
    assert again.tasks_run == 0 and not any(p.exists() for p in stale) and keep.exists()
    assert remove_temporaries(run_dir) == 0


def test_a_config_error_creates_nothing(tmp_path):
    with pytest.raises(InvalidConfigError, match="budget"):
        run_experiment(small(metrics=dataclasses.replace(small().metrics, budget="B3")),
                       tmp_path / "run", evaluate=fake_evaluate, progress=False)
    assert not (tmp_path / "run").exists()


def test_a_failed_start_removes_the_directory_it_created(tmp_path, monkeypatch):
    from softgrasp.experiments import monotonicity

    def broken(config, run_dir):
        raise InvalidConfigError("sampling failed")

    monkeypatch.setattr(monotonicity, "build_tasks", broken)
    with pytest.raises(InvalidConfigError, match="sampling failed"):
        run_experiment(small(), tmp_path / "run", evaluate=fake_evaluate, progress=False)
    assert not (tmp_path / "run").exists()
    (tmp_path / "mine").mkdir()          # a folder the user made is never removed
    (tmp_path / "mine" / "notes.txt").write_text("keep")
    with pytest.raises(InvalidConfigError):
        run_experiment(small(), tmp_path / "mine", evaluate=fake_evaluate, progress=False)
    assert (tmp_path / "mine" / "notes.txt").read_text() == "keep"


def test_changing_only_the_analysis_reuses_every_grasp(tmp_path):
    run_dir, log = tmp_path / "run", tmp_path / "calls.txt"
    run_experiment(small(), run_dir, evaluate=logged(log), progress=False)
    assert len(read_log(log)) == 6
    before = (run_dir / "results.csv").read_text()
    analysis = dataclasses.replace(small().analysis, bootstrap=37, window=2)
    result = run_experiment(small(analysis=analysis, workers=2), run_dir,
                            evaluate=logged(log), progress=False)
    assert result.tasks_run == 0 and len(read_log(log)) == 6          # nothing simulated again
    assert (run_dir / "results.csv").read_text() == before
    assert load_analysis(run_dir).parameters["P2"]["bootstrap"] == 37
    saved = json.loads((run_dir / "config.json").read_text())
    assert saved["analysis"]["bootstrap"] == 37 and saved["workers"] == 2
    with pytest.raises(InvalidConfigError, match="4 successful grasps of a different"):
        run_experiment(small(seed=3), run_dir, evaluate=logged(log), progress=False)


def test_a_run_whose_grasps_all_failed_is_an_error_and_can_be_corrected(tmp_path):
    run_dir = tmp_path / "run"
    with pytest.raises(RunFailedError, match=r"every grasp failed \(diverged 6"):
        run_experiment(small(), run_dir, evaluate=always_diverges, progress=False)
    rows = read_results(run_dir)
    assert len(rows) == 6 and {r["status"] for r in rows} == {"diverged"}
    assert not (run_dir / "analysis.json").exists()
    # the corrected configuration replaces the failed run instead of being refused
    fixed = small(material=dataclasses.replace(small().material, youngs_modulus=3e5))
    result = run_experiment(fixed, run_dir, evaluate=fake_evaluate, progress=False)
    assert result.tasks_run == 6 and len(read_results(run_dir)) == 6
    assert json.loads((run_dir / "config.json").read_text())["material"]["youngs_modulus"] == 3e5


def test_damaged_task_results_name_the_file(tmp_path):
    run_dir = tmp_path / "run"
    run_experiment(small(), run_dir, evaluate=fake_evaluate, progress=False)
    damaged = run_dir / "tasks" / "box-g001.json"
    damaged.write_text(damaged.read_text()[:40])
    with pytest.raises(RunDirectoryError, match=r"box-g001\.json.*delete"):
        run_experiment(small(), run_dir, evaluate=fake_evaluate, progress=False)
    damaged.unlink()                     # the documented fix: that grasp runs again
    assert run_experiment(small(), run_dir, evaluate=fake_evaluate,
                          progress=False).tasks_run == 1


def test_the_lock_is_reentrant_in_one_process_and_released(tmp_path):
    with locked_folder(tmp_path / "run") as folder:
        with locked_folder(folder):
            pass
        assert (folder / ".softgrasp-lock").read_text().split()[0].isdigit()
    with locked_folder(tmp_path / "run"):
        pass


def test_figures_are_written_atomically(tmp_path, monkeypatch):
    import matplotlib.figure

    from softgrasp.plotting import figures

    real = matplotlib.figure.Figure.savefig

    def dies_half_way(self, fname, *args, **kwargs):
        with open(fname, "wb") as stream:
            stream.write(b"\x89PNG half")
        raise KeyboardInterrupt

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", dies_half_way)
    with pytest.raises(KeyboardInterrupt):
        figures.plot_timing([400, 1500], {"squeeze": [1.0, 2.0]}, tmp_path / "figures" / "t")
    assert not list((tmp_path / "figures").iterdir())                 # no half-written file
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", real)
    paths = figures.plot_timing([400, 1500], {"squeeze": [1.0, 2.0]}, tmp_path / "figures" / "t")
    assert [p.name for p in paths] == ["t.png", "t.svg"]
    assert paths[0].read_bytes()[:4] == b"\x89PNG" and b"<svg" in paths[1].read_bytes()


def test_a_plans_grasp_file_and_rolls_are_simulation_settings(tmp_path):
    """plan.grasps and plan.rolls pick the candidates: a resume with other values must not reuse
    the grasps; the rest of [plan] (ranking) is analysis and may change."""
    from softgrasp.experiments.plan import plan_config
    from softgrasp.io.grasps import write_grasps

    def plan(**changes):
        config = plan_config("box", candidates=3, steps=3, workers=1, pickup=False)
        return dataclasses.replace(config, plan=dataclasses.replace(config.plan, **changes))

    assert plan(rolls=2).simulation_dict() != plan().simulation_dict()
    assert plan(grasps="g.h5").simulation_dict() != plan().simulation_dict()
    assert plan(top=2, metric="epsilon").simulation_dict() == plan().simulation_dict()
    other = dataclasses.replace(small(), plan=dataclasses.replace(small().plan, rolls=2))
    assert other.simulation_dict() == small().simulation_dict()   # only a plan samples so

    run_dir, log = tmp_path / "run", tmp_path / "calls.txt"
    run_experiment(plan(), run_dir, evaluate=logged(log), progress=False)
    assert run_experiment(plan(top=2), run_dir, evaluate=logged(log),
                          progress=False).tasks_run == 0
    with pytest.raises(InvalidConfigError, match="successful grasps of a different"):
        run_experiment(plan(rolls=2), run_dir, evaluate=logged(log), progress=False)
    grasps = tmp_path / "g.json"
    write_grasps(grasps, [[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]])
    with pytest.raises(InvalidConfigError, match="successful grasps of a different"):
        run_experiment(plan(grasps=str(grasps)), run_dir, evaluate=logged(log),
                       progress=False)


def test_a_plans_grasp_file_is_checked_before_the_run_directory(tmp_path):
    from softgrasp.errors import InvalidInputError
    from softgrasp.experiments.plan import plan_config

    (tmp_path / "g.json").write_text('{"poses": [[0, 0.1')
    config = plan_config("box", candidates=3, steps=3, workers=1, pickup=False,
                         grasps=str(tmp_path / "g.json"))
    with pytest.raises(InvalidInputError, match=r"g\.json.*JSON"):
        run_experiment(config, tmp_path / "run", evaluate=fake_evaluate, progress=False)
    assert not (tmp_path / "run").exists()
    with pytest.raises(InvalidConfigError, match=r"plan\.grasps.*one object"):
        dataclasses.replace(config, objects=("box", "tall_cylinder"))


def test_a_resume_under_another_revision_keeps_the_earlier_one(tmp_path, monkeypatch, caplog):
    from softgrasp.experiments import run as run_module

    run_dir = tmp_path / "run"
    real = run_module.environment

    def at(revision):
        return lambda: {**real(), "git_revision": revision}

    config = small()
    monkeypatch.setattr(run_module, "environment", at("aaaa"))
    run_experiment(config, run_dir, evaluate=fake_evaluate, progress=False)
    first = json.loads((run_dir / "environment.json").read_text())
    assert first["git_revision"] == "aaaa" and "earlier_revisions" not in first
    monkeypatch.setattr(run_module, "environment", at("bbbb"))
    more = dataclasses.replace(config, analysis=dataclasses.replace(config.analysis, window=3))
    with caplog.at_level("WARNING"):
        run_experiment(more, run_dir, evaluate=fake_evaluate, progress=False)
    env = json.loads((run_dir / "environment.json").read_text())
    assert env["git_revision"] == "bbbb" and env["earlier_revisions"] == ["aaaa"]
    assert "revision aaaa with revision bbbb" in caplog.text
    monkeypatch.setattr(run_module, "environment", at("cccc"))
    run_experiment(config, run_dir, evaluate=fake_evaluate, progress=False)
    assert json.loads((run_dir / "environment.json").read_text())["earlier_revisions"] == [
        "aaaa", "bbbb"]
    from softgrasp.experiments.report import report_sections

    footer = report_sections(run_dir, read_results(run_dir))[2]
    assert "git cccc (resumed: grasps from aaaa, bbbb too" in footer
    # The same revision again: the history is kept, nothing added.
    run_experiment(config, run_dir, evaluate=fake_evaluate, progress=False)
    assert json.loads((run_dir / "environment.json").read_text())["earlier_revisions"] == [
        "aaaa", "bbbb"]


def test_a_new_run_directory_has_no_earlier_revisions(tmp_path):
    run_experiment(small(), tmp_path / "run", evaluate=fake_evaluate, progress=False)
    assert "earlier_revisions" not in json.loads((tmp_path / "run" / "environment.json")
                                                 .read_text())

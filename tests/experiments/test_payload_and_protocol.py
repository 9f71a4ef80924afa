"""The typed grasp payload and task list, the experiment protocol and the kinds and statuses as
enums; run directories written before them (the committed docs/results) still load and resume."""

import dataclasses
import json
import shutil
from pathlib import Path

import pytest
from _fakes import fake_evaluate

from softgrasp.errors import InvalidConfigError, RunDirectoryError
from softgrasp.experiments.config import (
    EXPERIMENTS,
    AnalysisConfig,
    ExperimentConfig,
    ExperimentKind,
    GroundTruthTies,
    P1Key,
    SqueezeConfig,
    config_from_dict,
    config_json,
    config_toml,
    parse_config,
)
from softgrasp.experiments.evaluate import candidate_tasks
from softgrasp.experiments.payload import (
    GraspPayload,
    read_task_list,
    task_from_record,
    task_record,
    write_task_list,
)
from softgrasp.experiments.protocol import Experiment
from softgrasp.experiments.results import (
    FigureKind,
    FigureSpec,
    load_analysis,
    read_results,
)
from softgrasp.experiments.run import EXPERIMENT_REGISTRY, experiment_of, run_experiment
from softgrasp.experiments.runner import TaskStatus, write_json_atomic
from softgrasp.objects import Resolution

RESULTS = Path(__file__).resolve().parents[2] / "docs" / "results"
COMMITTED_RUNS = sorted(p for p in RESULTS.iterdir() if (p / "results.csv").is_file()) \
    if RESULTS.is_dir() else []
COMMITTED_TASK_LISTS = [p for p in COMMITTED_RUNS if (p / "tasks.json").is_file()]


def one_task(tmp_path, **changes):
    config = ExperimentConfig(objects=("box",), grasps_per_object=1,
                              squeeze=SqueezeConfig(steps=3), **changes)
    (task,) = candidate_tasks(config, tmp_path)
    return task


# -- the payload ------------------------------------------------------------------------------

def test_payload_is_typed_and_round_trips_through_json(tmp_path):
    task = one_task(tmp_path, resolution="coarse")
    p = task.payload
    assert isinstance(p, GraspPayload) and p.resolution is Resolution.COARSE
    assert len(p.pose) == 7 and p.squeeze.steps == 3 and p.metrics.friction == 0.8
    assert p.trajectory_path == str(tmp_path / "trajectories" / "box-g000.h5")
    record = task_record(task)
    assert json.loads(json.dumps(record)) == record          # plain JSON values
    assert record["resolution"] == "coarse" and isinstance(record["pose"], list)
    assert record["squeeze"] == {"target_force": None, "steps": 3, "force_levels": []}
    assert task_from_record(record) == task


@pytest.mark.parametrize("change, message", [
    ({"extra": 1}, r"unknown key\(s\) \['extra'\]"),
    ({"pose": [0.0] * 6}, "pose must be 7 finite numbers"),
    ({"pose": [0.0, 0, 0, 1, 0, 0, float("nan")]}, "pose must be 7 finite numbers"),
    ({"resolution": "huge"}, "resolution must be one of coarse"),
    ({"grasp_index": -1}, "grasp_index must be an integer >= 0"),
    ({"grasp_index": True}, "grasp_index must be an integer"),
    ({"metrics": {"friction": "x"}}, "metrics.friction must be a number"),
    ({"metrics": {"spin": 1}}, r"unknown key\(s\) \['spin'\] in metrics"),
    ({"material": [1]}, r"\[material\] must be a table"),
    ({"squeeze": {"steps": 0}}, "squeeze.steps must be an integer"),
])
def test_bad_payload_records_are_named(tmp_path, change, message):
    record = {**task_record(one_task(tmp_path)), **change}
    with pytest.raises(InvalidConfigError, match=message):
        task_from_record(record)


def test_a_payload_record_without_a_section_is_refused(tmp_path):
    record = task_record(one_task(tmp_path))
    del record["shake"]
    with pytest.raises(InvalidConfigError, match=r"missing key\(s\) \['shake'\]"):
        task_from_record(record)


def test_task_list_round_trip_and_damage(tmp_path):
    tasks = candidate_tasks(ExperimentConfig(objects=("box", "capsule"), grasps_per_object=2),
                            tmp_path)
    write_task_list(tmp_path, tasks)
    assert read_task_list(tmp_path) == tasks
    entries = json.loads((tmp_path / "tasks.json").read_text())
    entries[1]["pose"] = "up"
    (tmp_path / "tasks.json").write_text(json.dumps(entries))
    with pytest.raises(RunDirectoryError, match=r"tasks\.json: entry 1 is damaged.*pose"):
        read_task_list(tmp_path)
    (tmp_path / "tasks.json").write_text('{"task_id": "x"}')
    with pytest.raises(RunDirectoryError, match="not a list of tasks"):
        read_task_list(tmp_path)
    with pytest.raises(RunDirectoryError, match="not a run directory"):
        read_task_list(tmp_path / "nowhere")


@pytest.mark.parametrize("run", COMMITTED_TASK_LISTS, ids=lambda p: p.name)
def test_committed_task_lists_load_and_keep_their_format(run):
    records = json.loads((run / "tasks.json").read_text())
    tasks = read_task_list(run)
    assert [t.task_id for t in tasks] == [r["task_id"] for r in records]
    for task, record in zip(tasks, records, strict=True):
        written = task_record(task)
        # every key the old file has comes back with the same value (new fields may be added,
        # also inside a section, e.g. shake.criterion)
        assert _known_keys(written, record) == record, task.task_id


def _known_keys(written, record):
    """``written`` restricted to the keys of ``record``, in nested tables too."""
    if not isinstance(record, dict):
        return written
    return {k: _known_keys(written[k], v) for k, v in record.items()}


def test_a_committed_run_directory_resumes_without_simulating(tmp_path):
    """docs/results/monotonicity-10x60 with its grasps' results as task files: a run with the
    committed configuration (a cheaper bootstrap: an analysis setting) rebuilds the same 600
    tasks as the committed tasks.json, simulates none and tables the same rows."""
    source = RESULTS / "monotonicity-10x60"
    if not (source / "tasks.json").is_file():
        pytest.skip("docs/results/monotonicity-10x60 is not in this checkout")
    run = tmp_path / source.name
    shutil.copytree(source, run, ignore=shutil.ignore_patterns("figures", "report.html"))
    committed = read_results(run)
    (run / "tasks").mkdir()
    for row in committed:
        write_json_atomic(run / "tasks" / f"{row['task_id']}.json", row)
    config = config_from_dict(json.loads((run / "config.json").read_text()))
    config = dataclasses.replace(config, analysis=dataclasses.replace(config.analysis,
                                                                      bootstrap=0))

    def never(task):
        raise AssertionError(f"{task.task_id} was simulated again")

    before = json.loads((source / "tasks.json").read_text())
    result = run_experiment(config, run, evaluate=never, progress=False)
    assert result.tasks_run == 0 and len(result.rows) == len(before) == 600
    after = json.loads((run / "tasks.json").read_text())
    assert [r["task_id"] for r in after] == [r["task_id"] for r in before]
    for new, old in zip(after, before, strict=True):
        old = {k: v for k, v in old.items() if k != "trajectory_path"}
        assert _known_keys(new, old) == old, old["task_id"]
    def key(row):  # repr: NaN equals NaN
        return row["task_id"], row["status"], repr(row.get("q_sec_n"))

    assert [key(r) for r in read_results(run)] == [key(r) for r in committed]


# -- the experiment protocol ------------------------------------------------------------------

def test_every_experiment_kind_is_registered_and_implements_the_protocol():
    assert set(EXPERIMENT_REGISTRY) == set(ExperimentKind) == set(EXPERIMENTS)
    for kind, experiment in EXPERIMENT_REGISTRY.items():
        assert isinstance(experiment, Experiment) and experiment.kind is kind
        assert experiment_of(ExperimentConfig(name=kind)) is experiment


def test_only_the_plan_writes_extra_files(tmp_path):
    config = ExperimentConfig(name="monotonicity", objects=("box",), grasps_per_object=3,
                              workers=1, squeeze=SqueezeConfig(steps=4))
    result = run_experiment(config, tmp_path / "run", evaluate=fake_evaluate, progress=False)
    assert EXPERIMENT_REGISTRY[ExperimentKind.MONOTONICITY].finish(
        tmp_path / "run", result.rows, config) == {}
    assert not (tmp_path / "run" / "ranking.json").exists()
    assert read_task_list(tmp_path / "run") == \
        EXPERIMENT_REGISTRY[ExperimentKind.MONOTONICITY].build_tasks(config, tmp_path / "run")


# -- kinds and statuses are str enums; the files keep their strings ---------------------------

def test_config_kinds_are_enums_that_write_their_strings():
    config = parse_config('name = "timing"\nresolution = "medium"\n[analysis]\ngs_ties = "id"\n'
                          'p1_key = "time"\n[timing]\nresolutions = ["fine", "coarse"]\n')
    assert config.name is ExperimentKind.TIMING and config.resolution is Resolution.MEDIUM
    assert config.analysis.gs_ties is GroundTruthTies.ID and config.analysis.p1_key is P1Key.TIME
    assert config.timing.resolutions == (Resolution.FINE, Resolution.COARSE)
    assert all(type(r) is Resolution for r in config.timing.resolutions)
    data = json.loads(config_json(config))
    assert data["name"] == "timing" and data["timing"]["resolutions"] == ["fine", "coarse"]
    assert config_from_dict(data) == config == parse_config(config_toml(config))
    assert ExperimentConfig(name="plan").name is ExperimentKind.PLAN  # strings still work
    assert AnalysisConfig(gs_ties="average").gs_ties is GroundTruthTies.AVERAGE


@pytest.mark.parametrize("text, message", [
    ('name = "montonicity"', "name must be one of 'monotonicity', 'force_sweep'"),
    ('name = "plan"\nresolution = "huge"', "resolution must be one of 'coarse'"),
    ('name = "plan"\nresolution = 3', "resolution must be a string"),
    ('name = "plan"\n[analysis]\np1_key = "step"', "analysis.p1_key must be one of 'force'"),
    ('name = "timing"\n[timing]\nresolutions = ["x"]', "every timing.resolutions entry"),
])
def test_unknown_kinds_are_config_errors(text, message):
    with pytest.raises(InvalidConfigError, match=message):
        parse_config(text)


def test_figure_specs_take_their_kind_as_an_enum():
    spec = FigureSpec(kind="timing", stem="t", caption="")
    assert spec.kind is FigureKind.TIMING
    with pytest.raises(ValueError):
        FigureSpec(kind="pie_chart", stem="t", caption="")


def test_every_figure_kind_has_a_plotting_function():
    from softgrasp.cli._report import FIGURE_FUNCTIONS
    from softgrasp.plotting import figures

    assert set(FIGURE_FUNCTIONS) == {kind.value for kind in FigureKind}
    assert all(callable(getattr(figures, name)) for name in FIGURE_FUNCTIONS.values())


@pytest.mark.parametrize("run", COMMITTED_RUNS, ids=lambda p: p.name)
def test_committed_results_and_analyses_load_with_the_enums(run):
    rows = read_results(run)
    assert rows and {TaskStatus(r["status"]) for r in rows} <= set(TaskStatus)
    analysis = load_analysis(run)
    config = config_from_dict(json.loads((run / "config.json").read_text()))
    assert analysis.experiment is config.name and analysis.experiment in ExperimentKind
    assert all(type(spec.kind) is FigureKind for spec in analysis.figures)
    assert json.loads(analysis.to_json())["experiment"] == str(config.name)


def test_task_statuses_are_written_as_their_strings(tmp_path):
    config = ExperimentConfig(objects=("box",), grasps_per_object=2, workers=1,
                              squeeze=SqueezeConfig(steps=3))
    run_experiment(config, tmp_path / "run", evaluate=fake_evaluate, progress=False)
    statuses = {json.loads(p.read_text())["status"] for p in (tmp_path / "run" / "tasks").iterdir()}
    assert statuses == {"ok", "diverged"}  # fake_evaluate: grasp 1 diverges
    assert TaskStatus.DIVERGED == "diverged" and str(TaskStatus.OK) == "ok"

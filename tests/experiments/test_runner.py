"""The resumable task runner: atomic results, resume after a crash, failures recorded."""

import json
import os
from pathlib import Path

import pytest

from softgrasp.errors import InvalidConfigError, InvalidMeshError, SolverDivergedError
from softgrasp.experiments.runner import Task, load_results, run_tasks, write_json_atomic
from softgrasp.experiments.table import read_csv, write_csv, write_csv_parts


def evaluate_square(task):
    """Module-level so that worker processes can unpickle it."""
    log = Path(task.payload["log"])
    with open(log, "a") as stream:
        stream.write(task.task_id + "\n")
    x = task.payload["x"]
    if x == 3:
        raise SolverDivergedError("no equilibrium", step=4, residual=1e-2, iterations=100)
    if x == 5:
        raise InvalidMeshError("bad mesh")
    if x == 99:
        raise KeyboardInterrupt  # stands in for the process being killed
    return {"x": x, "square": x * x}


def make_tasks(tmp_path, values):
    return [Task(f"t{x:02d}", {"x": x, "log": str(tmp_path / "log.txt")}) for x in values]


@pytest.mark.parametrize("workers", [1, 2])
def test_runner_records_statuses_and_goes_on(tmp_path, workers):
    rows = run_tasks(make_tasks(tmp_path, range(7)), evaluate_square, tmp_path / "run",
                     workers=workers, progress=False)
    assert [r["task_id"] for r in rows] == [f"t{x:02d}" for x in range(7)]
    statuses = {r["task_id"]: r["status"] for r in rows}
    assert statuses["t03"] == "diverged" and statuses["t05"] == "error"
    assert sum(s == "ok" for s in statuses.values()) == 5
    assert rows[2]["square"] == 4
    assert "step 4" in rows[3]["message"] and "InvalidMeshError" in rows[5]["message"]


def test_runner_resumes_without_repeating_work(tmp_path):
    run_dir = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        run_tasks(make_tasks(tmp_path, [0, 1, 99, 2]), evaluate_square, run_dir, progress=False)
    assert [r["task_id"] for r in load_results(run_dir)] == ["t00", "t01"]
    rows = run_tasks(make_tasks(tmp_path, [0, 1, 2]), evaluate_square, run_dir, progress=False)
    assert [r["square"] for r in rows] == [0, 1, 4]
    evaluated = (tmp_path / "log.txt").read_text().split()
    assert evaluated == ["t00", "t01", "t99", "t02"]  # t00 and t01 were not run again
    assert not list((run_dir / "tasks").glob(".*")), "temporary files left behind"


def test_bad_tasks_are_rejected(tmp_path):
    with pytest.raises(InvalidConfigError, match="unique"):
        run_tasks([Task("a", {}), Task("a", {})], evaluate_square, tmp_path, progress=False)
    with pytest.raises(InvalidConfigError, match="safe file name"):
        Task("../escape", {})


def test_atomic_json_and_csv_parts(tmp_path):
    write_json_atomic(tmp_path / "a.json", {"v": 1.5})
    assert json.loads((tmp_path / "a.json").read_text()) == {"v": 1.5}
    rows = [{"grasp": i, "ok": i % 2 == 0, "q_n": i / 3, "dirs": [1.0, 2.0]} for i in range(25)]
    parts = write_csv_parts(tmp_path / "table", rows, rows_per_part=10)
    assert len(parts) == 3
    back = read_csv(tmp_path / "table")
    assert len(back) == 25 and back[4]["ok"] == "true" and back[3]["dirs"] == "1.0 2.0"
    write_csv(tmp_path / "one.csv", rows)
    assert read_csv(tmp_path / "one.csv") == back
    assert os.stat(tmp_path / "one.csv").st_mode & 0o777 == 0o644


def test_config_from_toml_rejects_unknown_keys_and_bad_types(tmp_path):
    from softgrasp.experiments.config import config_from_dict, load_config

    path = tmp_path / "run.toml"
    path.write_text('name = "monotonicity"\nobjects = ["box"]\ngrasps_per_object = 3\n'
                    "[material]\nyoungs_modulus = 200000\n[squeeze]\nforce_levels = [1, 2.5]\n"
                    "[shake]\nenabled = false\n")
    config = load_config(path)
    assert config.material.youngs_modulus == 2e5 and config.squeeze.force_levels == (1.0, 2.5)
    assert config.objects == ("box",) and config.shake.max_acceleration == 50.0
    assert json.loads(json.dumps(config.to_dict()))["squeeze"]["force_levels"] == [1.0, 2.5]
    with pytest.raises(InvalidConfigError, match=r"unknown key.*'youngs'"):
        config_from_dict({"material": {"youngs": 1.0}})
    with pytest.raises(InvalidConfigError, match=r"grasps_per_object must be an integer \(type"):
        config_from_dict({"grasps_per_object": "many"})
    with pytest.raises(InvalidConfigError, match=r"must be an integer in \[1, 10000\], got 0"):
        config_from_dict({"grasps_per_object": 0})
    path.write_text("name = [")
    with pytest.raises(InvalidConfigError, match="not valid TOML"):
        load_config(path)

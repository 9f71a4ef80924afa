"""Run directories under faults: SIGKILL at many points, resume, compare; locks; orphans.

The runs are real processes (``_run_driver.py``: the CI-size configuration with the fake
simulation behind the real per-grasp evaluation), killed with SIGKILL, so nothing of the run's
own clean-up helps it.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from softgrasp.experiments.results import read_results

DRIVER = Path(__file__).with_name("_run_driver.py")
SOURCE = Path(__file__).resolve().parents[2] / "src"
TIMING_SUFFIX = "_time_s"  # wall and CPU times differ between runs; everything else must not


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(SOURCE), env.get("PYTHONPATH", "")])
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


def start(run_dir: Path, *args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, str(DRIVER), str(run_dir), *args], env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish(process: subprocess.Popen, timeout: float = 120) -> tuple[int, str, str]:
    out, err = process.communicate(timeout=timeout)
    return process.returncode, out, err


def wait_for(condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.05)


def kill(process: subprocess.Popen) -> None:
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=30)
    for stream in (process.stdout, process.stderr):
        stream.close()


def alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie waiting for its reaper counts as gone)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state not in ("Z", "X")


def task_files(run_dir: Path) -> list[Path]:
    folder = run_dir / "tasks"
    return sorted(p for p in folder.glob("*.json") if not p.name.startswith(".")) \
        if folder.is_dir() else []


def resume(run_dir: Path, *args: str) -> tuple[int, str, str]:
    """Run to completion, retrying while the killed run's workers still hold the lock."""
    for _ in range(40):
        code, out, err = finish(start(run_dir, *args))
        if "is in use by" not in err:
            return code, out, err
        time.sleep(0.25)
    return code, out, err


def comparable(run_dir: Path) -> dict[str, dict]:
    rows = read_results(run_dir)
    ids = [row["task_id"] for row in rows]
    assert len(ids) == len(set(ids)), f"duplicated rows: {ids}"
    return {row["task_id"]: {k: v for k, v in row.items() if not k.endswith(TIMING_SUFFIX)}
            for row in rows}


@pytest.mark.slow
def test_killed_runs_resume_to_the_same_results(tmp_path):
    """SIGKILL at 7 points (before any grasp, mid-grasp, while a task result is half written,
    between a trajectory's write and its rename, at random moments with two workers, while
    results.csv and analysis.json are renamed), resume each time; the final results.csv equals
    an uninterrupted run's: no row lost, none duplicated, no value changed."""
    reference = tmp_path / "reference"
    code, out, err = finish(start(reference, "--workers", "2"))
    assert code == 0, err
    expected = comparable(reference)
    assert len(expected) == 6

    run_dir, rng = tmp_path / "faulty", random.Random(12)
    marker = tmp_path / "stalled"
    stalls = [("--workers", "1", "--stall", "evaluate:1"),            # before any result
              ("--workers", "1", "--stall", "task:1"),                # a task file half-written
              ("--workers", "1", "--stall", "replace:trajectories:1"),  # trajectory not renamed
              ("--workers", "2", "--sleep", "0.4", "random"),         # random moment, pool
              ("--workers", "2", "--sleep", "0.4", "random"),
              ("--workers", "1", "--stall", "replace:results.csv:1"),  # table not yet renamed
              ("--workers", "1", "--stall", "replace:analysis.json:1")]
    kills = []
    for stall in stalls:
        marker.unlink(missing_ok=True)
        if stall[-1] == "random":
            before = len(task_files(run_dir))
            process = start(run_dir, *stall[:-1])
            wait_for(lambda b=before, p=process: len(task_files(run_dir)) > b or
                     p.poll() is not None, 90, "a task to finish")
            time.sleep(rng.uniform(0.0, 0.5))
        else:
            process = start(run_dir, *stall, "--marker", str(marker))
            wait_for(lambda p=process: marker.exists() or p.poll() is not None, 90,
                     f"the stall {stall[-1]}")
        assert process.poll() is None, f"{stall} ended before the kill: {finish(process)}"
        kill(process)
        kills.append((stall[-1], len(task_files(run_dir))))
        leftovers = [p.name for p in run_dir.rglob(".*.tmp*")]
        if "task:" in stall[-1] or "replace:" in stall[-1]:
            assert leftovers, f"the kill at {stall[-1]} left no temporary file to test with"
    # every kill left the directory resumable; the final resume completes it
    code, out, err = resume(run_dir, "--workers", "2")
    assert code == 0, err
    assert "done: 6 rows" in out
    assert not list(run_dir.rglob(".*.tmp*")), "temporary files survived the resume"
    got = comparable(run_dir)
    assert sorted(got) == sorted(expected), "rows lost or added"
    changed = {task: [k for k in expected[task] if expected[task][k] != got[task].get(k)]
               for task in expected}
    assert not any(changed.values()), f"values changed: {changed}"
    assert len(kills) >= 5 and kills[0][1] == 0, kills
    from softgrasp.contacts import Trajectory

    for row in got.values():  # every trajectory is whole
        if row["status"] == "ok":
            assert len(Trajectory.load(run_dir / row["trajectory"])) > 0
    print(f"kills (point, finished grasps): {kills}; rows {len(got)}, statuses "
          f"{sorted(row['status'] for row in got.values())}")


def test_workers_exit_when_the_parent_is_killed(tmp_path):
    pids = tmp_path / "pids.txt"
    process = start(tmp_path / "run", "--workers", "2", "--sleep", "30", "--pids", str(pids))
    wait_for(lambda: pids.exists() and len(set(pids.read_text().split())) >= 2, 90,
             "two workers to start")
    workers = {int(p) for p in pids.read_text().split()}
    assert process.pid not in workers
    assert all(alive(pid) for pid in workers)
    kill(process)
    wait_for(lambda: not any(alive(pid) for pid in workers), 5, "the workers to exit")


def test_a_second_process_gets_the_holders_pid_and_host(tmp_path, capsys):
    import socket

    from softgrasp.cli import main
    from softgrasp.errors import RunLockedError
    from softgrasp.experiments.run import tabulate_finished

    run_dir = tmp_path / "run"
    marker = tmp_path / "stalled"
    process = start(run_dir, "--stall", "evaluate:1", "--marker", str(marker))
    try:
        wait_for(lambda: marker.exists() or process.poll() is not None, 90, "the run to start")
        with pytest.raises(RunLockedError) as caught:
            tabulate_finished(run_dir)
        assert caught.value.pid == process.pid and caught.value.host == socket.gethostname()
        assert main(["report", str(run_dir), "--partial"]) == 2
        err = capsys.readouterr().err.strip()
        assert f"in use by process {process.pid} on {socket.gethostname()}" in err
        assert len(err.splitlines()) == 1
        code, _, err = finish(start(run_dir, "--seed", "5"))
        assert code == 2 and f"process {process.pid}" in err
    finally:
        kill(process)
    code, out, err = resume(run_dir)
    assert code == 0, err


def test_two_runs_started_together_never_mix(tmp_path):
    """Different seeds on one directory at the same moment: one runs, the other is refused
    (locked, or a different configuration once the first has results); the table holds one
    seed's rows and config.json says that seed."""
    run_dir = tmp_path / "run"
    first = start(run_dir, "--seed", "0", "--sleep", "0.2")
    second = start(run_dir, "--seed", "5", "--sleep", "0.2")
    results = [finish(first), finish(second)]
    codes = sorted(code for code, _, _ in results)
    assert codes == [0, 2], results
    winner = 0 if results[0][0] == 0 else 5
    loser_err = results[1][2] if results[0][0] == 0 else results[0][2]
    assert "is in use by" in loser_err or "different configuration" in loser_err
    config = json.loads((run_dir / "config.json").read_text())
    assert config["seed"] == winner
    from softgrasp.experiments.evaluate import object_seed

    seeds = {row["sampler_seed"] for row in read_results(run_dir) if row["status"] == "ok"}
    assert seeds
    assert seeds <= {object_seed(winner, i) for i in range(2)}


def test_a_snapshot_tables_a_run_in_progress_and_leaves_it_as_it_was(tmp_path, capsys):
    """``report --snapshot DIR`` on a run that holds its lock (stalled while writing its third
    task result, half of it in a temporary file): DIR gets the finished grasps' table, analysis
    and report, the run directory is not changed, and the run then finishes normally."""
    from softgrasp.cli import main

    run_dir = tmp_path / "run"
    marker = tmp_path / "stalled"
    process = start(run_dir, "--stall", "task:3", "--marker", str(marker))
    try:
        wait_for(lambda: marker.exists() or process.poll() is not None, 90, "the run to stall")
        assert process.poll() is None
        before = {p: p.read_bytes() for p in run_dir.rglob("*") if p.is_file()}
        assert any(p.name.endswith(".tmp.json") for p in before), sorted(before)
        finished = [p.stem for p in task_files(run_dir)]
        assert len(finished) == 2
        snapshot = tmp_path / "snapshot"
        assert main(["report", str(run_dir), "--snapshot", str(snapshot)]) == 0
        out = capsys.readouterr().out
        assert f"{run_dir}: 2 of 6 grasps finished; snapshot in {snapshot}" in out
        assert f"report: {snapshot / 'report.html'}" in out
        assert sorted(row["task_id"] for row in read_results(snapshot)) == sorted(finished)
        analysis = json.loads((snapshot / "analysis.json").read_text())
        assert analysis["summary"]["tasks_finished"] == 2
        assert analysis["summary"]["tasks_total"] == 6
        assert analysis["paragraphs"][0].startswith(f"Snapshot of the run directory {run_dir}")
        assert not list((snapshot / "tasks").glob(".*"))  # no temporary copied
        after = {p: p.read_bytes() for p in run_dir.rglob("*") if p.is_file()}
        assert after == before  # only read
        # A second snapshot into the same folder would mix two: refused, naming the folder.
        assert main(["report", str(run_dir), "--snapshot", str(snapshot)]) == 2
        err = capsys.readouterr().err
        assert f"snapshot folder {snapshot} is not empty" in err and len(err.splitlines()) == 1
        assert main(["report", str(run_dir), "--snapshot", str(run_dir / "inside")]) == 2
        assert "lies in the run directory" in capsys.readouterr().err
        assert not (run_dir / "inside").exists()
        assert main(["report", str(tmp_path), "--snapshot", str(tmp_path / "other")]) == 2
        assert "is not a run directory" in capsys.readouterr().err
    finally:
        kill(process)
    code, _, err = resume(run_dir)
    assert code == 0, err
    assert len(read_results(run_dir)) == 6

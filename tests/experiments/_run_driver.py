"""Run a small experiment in its own process, for the kill, lock and orphan tests.

``python _run_driver.py RUN_DIR [options]`` runs the CI-size configuration
(``configs/ci_small.toml``: 2 objects x 3 grasps, their real tasks and sampled poses) with the
fake evaluation of ``_fakes.fake_evaluate`` (a deterministic row from the task; grasp 1 of each
object diverges) that also writes the shipped example trajectory as the grasp's trajectory, so
task results, trajectories, results.csv and analysis.json are written as in a real run; each
grasp takes ``--sleep`` seconds.

``--stall WHAT`` makes the process stop (touch ``--marker``, then sleep) at one point so the
test can SIGKILL it there:

- ``task:K``: while writing the K-th task result (half of the JSON in the temporary file);
- ``replace:TEXT:K``: just before the K-th rename onto a path containing TEXT (the temporary
  file is complete, the final name not yet written: trajectories, results.csv, analysis.json);
- ``evaluate:K``: inside the K-th grasp evaluation.

``--pids FILE`` appends each worker's pid to FILE when it evaluates a grasp.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _fakes import example_trajectory, fake_evaluate  # noqa: E402

STALL_S = 600.0


def _stall(marker: str) -> None:
    Path(marker).touch()
    time.sleep(STALL_S)


def _counter(name: str) -> int:
    """A per-process call counter (forked workers each count their own)."""
    counts = _counter.__dict__.setdefault("counts", {})
    counts[name] = counts.get(name, 0) + 1
    return counts[name]


def slow_evaluate(task):
    """The fake evaluation plus a saved trajectory, taking SG_TEST_SLEEP seconds."""
    if os.environ.get("SG_TEST_PIDS"):
        with open(os.environ["SG_TEST_PIDS"], "a") as stream:
            stream.write(f"{os.getpid()}\n")
    stall = os.environ.get("SG_TEST_STALL", "")
    if stall.startswith("evaluate:") and _counter("evaluate") == int(stall.split(":")[1]):
        _stall(os.environ["SG_TEST_MARKER"])
    time.sleep(float(os.environ.get("SG_TEST_SLEEP", "0")))
    row = fake_evaluate(task)  # raises SolverDivergedError for grasp 1 (a recorded status)
    path = Path(task.payload.trajectory_path)
    example_trajectory().save(path)
    row["trajectory"] = str(Path("trajectories") / path.name)
    return row


def _install_stalls(stall: str, marker: str) -> None:
    import softgrasp.experiments.runner as runner
    from softgrasp._files import atomic_path

    if stall.startswith("task:"):
        target = int(stall.split(":")[1])
        original = runner.write_json_atomic

        def half_written(path, data):
            if _counter("task") == target:
                with atomic_path(path) as temporary:
                    text = json.dumps(data)
                    temporary.write_text(text[:len(text) // 2])
                    _stall(marker)
            return original(path, data)

        runner.write_json_atomic = half_written
    elif stall.startswith("replace:"):
        _, text, count = stall.split(":")
        original_replace = os.replace

        def replace(source, destination, *args, **kwargs):
            if text in str(destination) and _counter("replace") == int(count):
                _stall(marker)
            return original_replace(source, destination, *args, **kwargs)

        os.replace = replace


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sleep", type=float, default=0.0)
    parser.add_argument("--stall", default="")
    parser.add_argument("--marker", default="")
    parser.add_argument("--pids", default="")
    args = parser.parse_args()
    os.environ["SG_TEST_SLEEP"] = str(args.sleep)
    os.environ["SG_TEST_STALL"] = args.stall
    os.environ["SG_TEST_MARKER"] = args.marker
    if args.pids:
        os.environ["SG_TEST_PIDS"] = args.pids
    from softgrasp.errors import SoftGraspError
    from softgrasp.experiments.run import resolve_config, run_experiment

    config, text = resolve_config("ci_small")
    config = dataclasses.replace(config, workers=args.workers, seed=args.seed)
    if args.stall:
        _install_stalls(args.stall, args.marker)
    try:
        result = run_experiment(config, args.run_dir, config_text=text, evaluate=slow_evaluate,
                                progress=False)
    except SoftGraspError as error:
        print(f"error: {type(error).__name__}: {error}", file=sys.stderr)
        return 2
    print(f"done: {len(result.rows)} rows, {result.tasks_run} run now")
    return 0


if __name__ == "__main__":
    sys.exit(main())

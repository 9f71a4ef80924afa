"""The main job on a built-in object: sample 50 grasps, squeeze and score them, rank, report.

Runs ``softgrasp plan builtin:box`` with its defaults (50 antipodal candidates on the coarse box,
each squeezed to DefGraspSim's target force in 10 load steps and scored at every step, with its
damage measures; ranked by the gravity-resistant metric Q_sec; the smallest squeeze force
reaching Q_sec = 0.05 N per grasp; the top 10 lifted in simulation) and writes the run directory
with the top 10 grasps (DefGraspSim ``poses`` file and JSON), the results table, figures and the
HTML report; the terminal shows the best grasp first. About a minute on a 2-core machine: 49.6 s
measured from a fresh clone before the lift of the top 10 was added, which costs about 20 s of
CPU time more (user time 110.7 -> 132.3 s, measured on a loaded machine).

The metrics of a saved trajectory without simulating: ``softgrasp metrics
src/softgrasp/data/example_trajectory.npz`` (an analytic two-pad grasp shipped with the package).
"""

from __future__ import annotations

import argparse
from importlib import resources
from pathlib import Path

from softgrasp.cli import _plan
from softgrasp.cli._types import candidate_count, workers_or_zero
from softgrasp.errors import OutputPathError, RunConfigMismatchError

DEMO_OBJECT = "builtin:box"


def example_trajectory_path() -> str:
    """Path of the example trajectory shipped inside the package."""
    return str(resources.files("softgrasp") / "data" / "example_trajectory.npz")


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=Path("runs/demo"), help="run directory")
    parser.add_argument("--candidates", type=candidate_count, default=50,
                        help="grasp candidates")
    parser.add_argument("--workers", type=workers_or_zero, default=0,
                        help="worker processes (0: per core)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def set_aside(path: Path) -> Path:
    """Rename ``path`` to the first free ``<path>.previous[-N]`` and return the new name."""
    for n in range(1, 10_000):
        target = path.with_name(f"{path.name}.previous" + (f"-{n}" if n > 1 else ""))
        if not target.exists():
            path.rename(target)
            return target
    raise OutputPathError(f"{path}: too many earlier demo folders beside it; remove some of "
                          f"{path}.previous-*")


def run(args: argparse.Namespace) -> int:
    print(f"softgrasp demo: plan grasps on {DEMO_OBJECT} ({args.candidates} candidates) into "
          f"{args.out}")
    parser = argparse.ArgumentParser()
    _plan.add_args(parser)   # plan's own defaults for every option not set here
    plan_args = parser.parse_args([
        DEMO_OBJECT, "--candidates", str(args.candidates), "--top", "10", "--quality", "0.05",
        "--out", str(args.out), "--steps", "10", "--workers", str(args.workers), "--seed", "0",
        *(["--no-progress"] if args.no_progress else [])])
    try:
        return _plan.run(plan_args)
    except RunConfigMismatchError:
        # A demo folder from other settings (an older version, or --candidates): the demo is
        # a fresh run, so the old one is kept beside it rather than resumed or deleted.
        moved = set_aside(args.out)
        print(f"softgrasp demo: {args.out} held a run of other settings; kept it as {moved} "
              "and starting afresh")
        return _plan.run(plan_args)

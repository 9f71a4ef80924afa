"""Benchmark: grasps per hour of the experiment pipeline, per mesh size and worker count.

Run: ``PYTHONPATH=src python benchmarks/throughput.py [--quick | --full] [--repeats 1]``.

Runs grasps of one built-in object through the real runner
(:func:`softgrasp.experiments.runner.run_tasks` with
:func:`softgrasp.experiments.evaluate.evaluate_grasp`) into a temporary run directory and prints
grasps per hour = grasps / wall time of the run, with the per-grasp medians of the squeeze,
metrics (B1 and B3 at every load step) and shake (pickup + 16 directions) wall times and of the
worker's CPU time for the simulation (steadier on a shared machine).

* squeeze + metrics (no shake): ~400 (``coarse``) and ~1500 (``medium``) vertices, 1 and 2
  workers, 2 grasps per worker;
* with the shake ground truth (when :mod:`softgrasp.sim.shake` exists): ~400 vertices, 1 and 2
  workers, 1 grasp per worker (``--full``: ~1500 vertices too).

``--quick``: ~400 vertices, 5 load steps, the shake with one worker only (about 2 minutes).
The default takes a few minutes on 2 cores. The median over ``--repeats`` runs is printed.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import os
import statistics
import tempfile
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

from softgrasp.experiments.config import ExperimentConfig, ShakeConfig, SqueezeConfig  # noqa: E402
from softgrasp.experiments.evaluate import candidate_tasks, evaluate_grasp  # noqa: E402
from softgrasp.experiments.runner import run_tasks  # noqa: E402

TIMES = ("squeeze_wall_time_s", "metrics_wall_time_s", "shake_wall_time_s",
         "simulate_cpu_time_s")


def measure(config: ExperimentConfig, workers: int, grasps: int) -> tuple[float, dict]:
    """(grasps per hour, median per-grasp times) of one run."""
    with tempfile.TemporaryDirectory() as folder:
        tasks = candidate_tasks(dataclasses.replace(config, save_trajectories=False), folder,
                                count=grasps)[:grasps]
        start = time.perf_counter()
        rows = run_tasks(tasks, evaluate_grasp, folder, workers=workers, progress=False)
        wall = time.perf_counter() - start
    ok = [r for r in rows if r["status"] == "ok"]
    times = {k: statistics.median(r[k] for r in ok) if ok else float("nan") for k in TIMES}
    times["vertices"] = ok[0]["vertex_count"] if ok else -1
    times["ok"] = len(ok)
    return len(rows) / wall * 3600.0, times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true", help="~400 vertices, 5 load steps")
    size.add_argument("--full", action="store_true", help="also the shake at ~1500 vertices")
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--steps", type=int, default=10, help="squeeze load steps")
    parser.add_argument("--object", default="box")
    args = parser.parse_args()
    steps = 5 if args.quick else args.steps
    shake_available = importlib.util.find_spec("softgrasp.sim.shake") is not None
    plan = [("squeeze+metrics", False, r, w, 2 * w)
            for r in (("coarse",) if args.quick else ("coarse", "medium")) for w in (1, 2)]
    if shake_available:
        shake_resolutions = ("coarse", "medium") if args.full else ("coarse",)
        plan += [("with ground truth", True, r, w, w) for r in shake_resolutions
                 for w in ((1,) if args.quick else (1, 2))]
    print(f"object {args.object}, {steps} load steps, shake resolution "
          f"{ShakeConfig().resolution} m/s^2, OMP_NUM_THREADS={os.environ['OMP_NUM_THREADS']}, "
          f"{os.cpu_count()} CPUs, repeats {args.repeats}")
    if not shake_available:
        print("(softgrasp.sim.shake not available: ground-truth throughput not measured)")
    print(f"{'mode':<18s} {'res':<7s} {'verts':>5s} {'workers':>7s} {'grasps':>6s} "
          f"{'grasps/h':>9s} {'squeeze s':>9s} {'metrics s':>9s} {'shake s':>8s} "
          f"{'sim cpu s':>9s}")
    for label, shake, resolution, workers, grasps in plan:
        config = ExperimentConfig(objects=(args.object,), resolution=resolution,
                                  squeeze=SqueezeConfig(steps=steps),
                                  shake=ShakeConfig(enabled=shake))
        results = [measure(config, workers, grasps) for _ in range(args.repeats)]
        rate = statistics.median(r[0] for r in results)
        t = sorted(results, key=lambda r: r[0])[len(results) // 2][1]
        print(f"{label:<18s} {resolution:<7s} {t['vertices']:>5d} {workers:>7d} {grasps:>6d} "
              f"{rate:>9.1f} {t['squeeze_wall_time_s']:>9.2f} {t['metrics_wall_time_s']:>9.2f} "
              f"{t['shake_wall_time_s']:>8.2f} {t['simulate_cpu_time_s']:>9.2f}", flush=True)


if __name__ == "__main__":
    main()

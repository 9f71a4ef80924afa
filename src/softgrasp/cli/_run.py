"""Run an experiment (monotonicity, force_sweep, timing, plan, planning, convergence) into a run
directory.

EXPERIMENT is a configuration file (``.toml``) or an experiment name, looked up as
``configs/<name>.toml`` (working directory, then the package's ``softgrasp/configs/``) or else
the defaults. The run directory gets ``config.toml``, ``config.json``, ``environment.json``,
``results.csv`` (one row per grasp), ``trajectories/*.h5``, ``figures/`` and ``report.html``.
Running again with the same configuration resumes: finished grasps are skipped; a changed
analysis section (or worker count) re-analyses the finished grasps without simulating them
again. One run per directory at a time (a lock). Flags override a few configuration fields.
Exit code 2 when the configuration is invalid or every grasp failed.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from softgrasp.cli._types import (
    candidate_count,
    nonnegative_int,
    output_dir,
    positive_float,
    workers_or_zero,
)
from softgrasp.objects.catalogue import RESOLUTIONS


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("experiment", metavar="EXPERIMENT|CONFIG.toml",
                        help="monotonicity, force_sweep, timing, plan, planning, convergence, "
                             "ci_small, planning_ci, convergence_ci or a .toml file")
    parser.add_argument("--out-dir", type=Path, default=None,
                        help="run directory (default: runs/<config name>-<seed>)")
    parser.add_argument("--objects", default=None, metavar="A,B",
                        help="comma-separated built-in objects (overrides the config)")
    parser.add_argument("--grasps", type=candidate_count, default=None, metavar="N",
                        help="grasp candidates per object")
    parser.add_argument("--resolution", choices=RESOLUTIONS,
                        default=None, help="mesh resolution of the built-in objects")
    parser.add_argument("--workers", type=workers_or_zero, default=None, metavar="W",
                        help="worker processes (0: one per core)")
    parser.add_argument("--seed", type=nonnegative_int, default=None, help="grasp sampler seed")
    parser.add_argument("--no-shake", action="store_true", help="skip the shake ground truth")
    parser.add_argument("--shake-resolution", type=positive_float, default=None, metavar="A",
                        help="bisection resolution of the shake [m/s^2] (overrides the config)")
    parser.add_argument("--ray", default=None, metavar="ADDRESS",
                        help="run the tasks on Ray (auto, local or ray://host:port; needs "
                             "pip install softgrasp[ray])")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    import dataclasses

    from softgrasp.cli._report import write_run_report
    from softgrasp.errors import InvalidInputError
    from softgrasp.experiments.run import resolve_config, run_experiment

    config, text = resolve_config(args.experiment)
    objects = None
    if args.objects is not None:
        objects = tuple(o.strip() for o in args.objects.split(",") if o.strip())
        if not objects:
            raise InvalidInputError(f"--objects {args.objects!r} names no object; give "
                                    "comma-separated built-in objects (softgrasp objects), or "
                                    "leave the flag out for the configuration's objects")
    config = config.with_overrides(objects=objects, grasps_per_object=args.grasps,
                                   resolution=args.resolution, workers=args.workers,
                                   seed=args.seed)
    shake = config.shake
    if args.no_shake:
        shake = dataclasses.replace(shake, enabled=False)
    if args.shake_resolution is not None:
        shake = dataclasses.replace(shake, resolution=args.shake_resolution)
    config = dataclasses.replace(config, shake=shake)
    stem = Path(str(args.experiment)).stem
    out_dir = args.out_dir or Path("runs") / f"{stem}-seed{config.seed}"
    output_dir(out_dir, "--out-dir")
    start = time.perf_counter()
    result = run_experiment(config, out_dir, config_text=text, ray_address=args.ray,
                            progress=not args.no_progress)
    report = write_run_report(result.run_dir)
    statuses: dict[str, int] = {}
    for row in result.rows:
        statuses[str(row.get("status"))] = statuses.get(str(row.get("status")), 0) + 1
    counts = ", ".join(f"{k} {v}" for k, v in sorted(statuses.items()))
    print(f"{config.name}: {len(result.rows)} grasps ({counts}), {result.tasks_run} run now, "
          f"in {time.perf_counter() - start:.1f} s")
    from softgrasp.experiments.columns import text_table
    from softgrasp.experiments.results import load_analysis

    analysis = load_analysis(result.run_dir)  # as finished (plan's lift updates it)
    for paragraph in analysis.paragraphs[:1]:
        print(paragraph)
    for caption, rows in analysis.tables[:analysis.headline_tables]:
        print(caption)
        for line in text_table(rows):
            print(line)
    print(f"results: {result.run_dir / 'results.csv'}")
    print(f"report: {report}")
    return 0

"""Ground truth of one grasp: squeeze, pickup, then the 16-direction quasi-static shake.

Prints the failure acceleration along each of the 16 Deserno directions (object frame, capped
at --max-acceleration) and their mean, the "linear instability" (higher is better), by the
chosen --criterion: ``slip-onset`` (the quasi-static onset of gross slip, the default) or
``contact-loss`` (DefGraspSim's rule: a finger has lost all contacts during its dynamic ramp).
A direction that held at the cap is printed as censored. The squeeze trajectory is saved to
--out and the shake result beside it as ``<out>.shake.json``
(:func:`softgrasp.io.ground_truth.read_shake_result` reads it back).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from softgrasp.cli import _squeeze
from softgrasp.cli._types import fraction, int_in, positive_float
from softgrasp.constants import (
    DIRECTION_COUNT,
    SHAKE_MAX_ACCELERATION,
    SHAKE_RELATIVE_RESOLUTION,
    SHAKE_RESOLUTION,
    SHAKE_TIME_STEP,
)
from softgrasp.ground_truth import ShakeCriterion


def add_args(parser: argparse.ArgumentParser) -> None:
    _squeeze.add_args(parser)
    parser.set_defaults(out=Path("grasp.h5"))
    parser.add_argument("--max-acceleration", type=positive_float,
                        default=SHAKE_MAX_ACCELERATION, metavar="A",
                        help="acceleration cap [m/s^2] (DefGraspSim: 50)")
    parser.add_argument("--resolution", type=positive_float, default=SHAKE_RESOLUTION,
                        metavar="DA",
                        help="smallest width of the final bracket of each failure acceleration "
                             "[m/s^2] (slip onset)")
    parser.add_argument("--relative-resolution", type=fraction, default=SHAKE_RELATIVE_RESOLUTION,
                        metavar="R",
                        help="width of the final bracket as a fraction of the level (slip onset)")
    parser.add_argument("--criterion", choices=tuple(str(c) for c in ShakeCriterion),
                        default=str(ShakeCriterion.SLIP_ONSET),
                        help="failure criterion: the quasi-static onset of gross slip, or "
                             "DefGraspSim's dynamic ramp until a finger loses all contacts")
    parser.add_argument("--time-step", type=positive_float, default=SHAKE_TIME_STEP,
                        metavar="DT", help="implicit-Euler step of the contact-loss test [s]")
    parser.add_argument("--workers", type=int_in(1, 64), default=min(2, os.cpu_count() or 1),
                        metavar="W",
                        help="processes for the directions (Linux; same answers for any "
                             "count)")


def shake_result_path(trajectory_path: Path) -> Path:
    """Where the shake result of a trajectory file is stored."""
    return trajectory_path.with_name(trajectory_path.stem + ".shake.json")


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from softgrasp.io.ground_truth import write_shake_result
    from softgrasp.sim import ProtocolSqueeze, Scene, Simulator, SolverSettings
    from softgrasp.sim.shake import run_shake

    out = Path(args.out)
    mesh, material, grasp = _squeeze.check_arguments(args, (out, shake_result_path(out)))
    sim = Simulator(Scene(mesh, material, grasp), SolverSettings(friction=args.friction))
    protocol = ProtocolSqueeze(target_force=args.force, steps=args.steps)
    force = protocol.force_levels(sim)[-1]
    print(f"shake {args.mesh}: {mesh.vertex_count} vertices; squeeze to {force:.3f} N in "
          f"{args.steps} steps, then pickup and {DIRECTION_COUNT} directions up to "
          f"{args.max_acceleration:g} m/s^2 ({args.criterion}, resolution {args.resolution:g} "
          f"m/s^2 or {args.relative_resolution:g} of the level)")
    start = time.perf_counter()
    with tqdm(total=args.steps, desc="squeeze", unit="step", disable=args.no_progress,
              file=sys.stderr) as bar:
        trajectory = protocol.run(sim, callback=lambda *_: bar.update(1))
    with tqdm(total=DIRECTION_COUNT, desc="shake", unit="dir", disable=args.no_progress,
              file=sys.stderr) as bar:
        def progress(index: int, value: float) -> None:
            bar.set_postfix_str(f"d{index:02d}: {value:.2f} m/s^2", refresh=False)
            bar.update(1)

        result = run_shake(sim, squeeze_force=force, max_acceleration=args.max_acceleration,
                           resolution=args.resolution,
                           relative_resolution=args.relative_resolution,
                           criterion=args.criterion, time_step=args.time_step,
                           progress=progress, workers=args.workers)
    pickup = result.pickup
    print(f"pickup: {'held' if pickup.success else 'FAILED'} ({pickup.reason}), "
          f"contacts {pickup.contact_counts[0]} | {pickup.contact_counts[1]}")
    print(" dir      d_x     d_y     d_z   a_fail [m/s^2]  status    how")
    for j, (d, a, status, mode) in enumerate(zip(
            result.directions, result.failure_accelerations, result.statuses,
            result.failure_modes or ("",) * len(result.statuses), strict=True)):
        print(f"  {j:2d}  {d[0]:+.3f}  {d[1]:+.3f}  {d[2]:+.3f}  {a:14.2f}  {status:<8}  "
              f"{mode}")
    bound = (f" (a lower bound: {int(result.censored.sum())} directions held at the cap)"
             if result.mean_censored else "")
    print(f"linear instability (mean): {result.mean:.2f} m/s^2{bound}, minimum "
          f"{result.minimum:.2f} m/s^2")
    trajectory_path = trajectory.save(args.out)
    result_path = write_shake_result(shake_result_path(trajectory_path), result)
    print(f"saved {trajectory_path} and {result_path} ({time.perf_counter() - start:.1f} s)")
    return 0

"""Grasp quality metrics of a saved trajectory: epsilon, volume, Q_sec, Q_dir, force closure.

The metrics use the default budget BF unless ``--budget`` names another; the paper's Q_sec (B1)
is always shown beside them (``docs/metrics.md``).

Reads a trajectory written by ``softgrasp squeeze`` (or any ``Trajectory.save``) and prints one row
per frame, or only the first frame whose squeeze force reaches ``--target-force`` (the total of
both fingers, as everywhere in softgrasp) or whose grip force reaches ``--grip-force`` (the mean
per finger). Columns: ``F[N]`` the squeeze force, ``grip[N]`` the grip force. Trajectories
without the recorded squeeze force (older files) use twice the grip force.
"""

from __future__ import annotations

import argparse
import json
import sys

from softgrasp.cli._types import int_in, positive_float
from softgrasp.constants import CONE_EDGE_COUNT, FRICTION
from softgrasp.errors import InvalidInputError
from softgrasp.experiments.config import METRIC_BUDGETS, MetricsConfig

COLUMNS = (
    ("step", "{:>4d}"), ("time_s", "{:>7.3f}"), ("squeeze_force_n", "{:>8.3f}"),
    ("grip_force_n", "{:>8.3f}"),
    ("contacts_l", "{:>4d}"), ("contacts_r", "{:>4d}"), ("epsilon", "{:>10.4g}"),
    ("volume", "{:>10.4g}"), ("q_sec", "{:>8.4g}"), ("q_sec_uncapped", "{:>8.4g}"),
    ("q_dir", "{:>8.4g}"), ("q_sec_b1", "{:>8.4g}"), ("force_closure", "{!s:>5}"),
    ("hull_status", "{:<}"),
)


def headers(budget: str) -> dict[str, str]:
    """Column headers; the metrics of ``budget`` say so, and B1's (the paper's) too."""
    return {"step": "step", "time_s": "t[s]", "squeeze_force_n": "F[N]",
            "grip_force_n": "grip[N]", "contacts_l": "nL", "contacts_r": "nR",
            "epsilon": f"eps_{budget}[N]", "volume": f"vol_{budget}[N^6]",
            "q_sec": f"Qsec_{budget}[N]", "q_sec_uncapped": f"Qsec_{budget}_uncapped[N]",
            "q_dir": f"Qdir_{budget}[N]", "q_sec_b1": "Qsec_B1[N]", "force_closure": "fc",
            "hull_status": "hull status"}


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("trajectory", help="trajectory file (.h5 or .npz)")
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--target-force", type=positive_float, default=None, metavar="N",
                       help="only the first frame whose squeeze force (both fingers) reaches N "
                            "newtons")
    which.add_argument("--grip-force", type=positive_float, default=None, metavar="N",
                       help="only the first frame whose grip force (mean per finger) reaches N "
                            "newtons")
    parser.add_argument("--friction", type=positive_float, default=FRICTION,
                        help="friction coefficient mu")
    parser.add_argument("--edges", type=int_in(3, 1024), default=CONE_EDGE_COUNT,
                        help="friction-cone edges K")
    parser.add_argument("--budget", choices=METRIC_BUDGETS, default=MetricsConfig().budget,
                        help="cone scaling (docs/metrics.md#budgets): BF (default, "
                             "mesh-converged), B1 (the paper's, measured forces; always shown as "
                             "Qsec_B1), B0, B2 (total force) or BN (n x B1)")
    parser.add_argument("--reference", choices=("contacts", "com"), default="contacts",
                        help="torque reference point: contact centroid (paper) or centre of mass")
    parser.add_argument("--b3", action="store_true",
                        help="also compute Q_sec and Q_dir with per-contact force limits (B3, LP)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from softgrasp.contacts import Trajectory
    from softgrasp.metrics import frame_metrics

    for flag, value in (("--target-force", args.target_force), ("--grip-force", args.grip_force)):
        if value is not None and not value > 0:
            raise InvalidInputError(f"{flag} must be > 0 N, got {value}")
    trajectory = Trajectory.load(args.trajectory)
    grips = np.asarray(trajectory.grip_force, dtype=float)
    squeeze = np.asarray(trajectory.scalars.get("applied_force_n", 2 * grips), dtype=float)
    options = dict(torque_scale=trajectory.torque_scale, friction=args.friction,
                   edge_count=args.edges, budget=args.budget, reference=args.reference,
                   include_b3=args.b3)
    if args.target_force is None and args.grip_force is None:
        steps = list(range(len(trajectory)))
    else:
        flag, series, kind = (("--target-force", squeeze, "squeeze")
                              if args.target_force is not None
                              else ("--grip-force", grips, "grip"))
        wanted = args.target_force if args.target_force is not None else args.grip_force
        reached = np.flatnonzero(series >= wanted * (1 - 1e-9))
        if reached.size == 0:
            raise InvalidInputError(
                f"no frame of {args.trajectory} reaches a {kind} force of {wanted} N (largest "
                f"{series.max(initial=0.0):.3f} N); lower {flag}")
        steps = [int(reached[0])]
    rows = []
    for step in steps:
        frame = trajectory.frames[step]
        left, right = frame.contact_counts()
        result = frame_metrics(frame, **options).as_dict()
        rows.append({"step": step, "time_s": frame.time,
                     "squeeze_force_n": float(squeeze[step]), "grip_force_n": frame.grip_force,
                     "contacts_l": left, "contacts_r": right, **result})
    if args.json:
        json.dump({"trajectory": str(args.trajectory), "options": {
            k: v for k, v in options.items()}, "frames": rows}, sys.stdout, indent=2)
        print()
        return 0
    names = headers(args.budget)
    shown = [(name, fmt) for name, fmt in COLUMNS if not (name == "q_sec_b1"
                                                          and args.budget == "B1")]
    widths = {name: max(len(names[name]), *(len(fmt.format(row[name])) for row in rows))
              for name, fmt in shown}
    print("  ".join(names[name].rjust(widths[name]) for name, _ in shown))
    for row in rows:
        print("  ".join(fmt.format(row[name]).rjust(widths[name]) for name, fmt in shown))
    return 0

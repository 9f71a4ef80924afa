"""Grasp quality metrics of a saved trajectory: epsilon, volume, Q_sec, Q_dir, force closure.

Reads a trajectory written by ``softgrasp squeeze`` (or any ``Trajectory.save``) and prints one row
per frame, or only the frame where the grip force first reaches ``--target-force``.
"""

from __future__ import annotations

import argparse
import json
import sys

from softgrasp.cli._types import int_in, positive_float
from softgrasp.errors import InvalidInputError

COLUMNS = (
    ("step", "{:>4d}"), ("time_s", "{:>7.3f}"), ("grip_force_n", "{:>8.3f}"),
    ("contacts_l", "{:>4d}"), ("contacts_r", "{:>4d}"), ("epsilon", "{:>10.4g}"),
    ("volume", "{:>10.4g}"), ("q_sec", "{:>8.4g}"), ("q_dir", "{:>8.4g}"),
    ("force_closure", "{!s:>5}"), ("hull_status", "{:<}"),
)
HEADERS = {"step": "step", "time_s": "t[s]", "grip_force_n": "F[N]", "contacts_l": "nL",
           "contacts_r": "nR", "epsilon": "eps[N]", "volume": "vol[N^6]", "q_sec": "Qsec[N]",
           "q_dir": "Qdir[N]", "force_closure": "fc", "hull_status": "hull status"}


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("trajectory", help="trajectory file (.h5 or .npz)")
    parser.add_argument("--target-force", type=positive_float, default=None, metavar="N",
                        help="only the first frame whose grip force reaches N newtons")
    parser.add_argument("--friction", type=positive_float, default=0.8,
                        help="friction coefficient mu")
    parser.add_argument("--edges", type=int_in(3, 1024), default=8,
                        help="friction-cone edges K")
    parser.add_argument("--budget", choices=("B1", "B2"), default="B1",
                        help="cone scaling: B1 per-contact measured forces (paper), B2 total force")
    parser.add_argument("--reference", choices=("contacts", "com"), default="contacts",
                        help="torque reference point: contact centroid (paper) or centre of mass")
    parser.add_argument("--b3", action="store_true",
                        help="also compute Q_sec and Q_dir with per-contact force limits (B3, LP)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")


def run(args: argparse.Namespace) -> int:
    from softgrasp.contacts import Trajectory
    from softgrasp.metrics import frame_metrics

    if args.target_force is not None and not args.target_force > 0:
        raise InvalidInputError(f"--target-force must be > 0 N, got {args.target_force}")
    trajectory = Trajectory.load(args.trajectory)
    options = dict(torque_scale=trajectory.torque_scale, friction=args.friction,
                   edge_count=args.edges, budget=args.budget, reference=args.reference,
                   include_b3=args.b3)
    if args.target_force is None:
        steps = range(len(trajectory))
    else:
        index = trajectory.frame_at_force(args.target_force)
        if index is None:
            raise InvalidInputError(
                f"no frame of {args.trajectory} reaches {args.target_force} N (largest grip force "
                f"{max(trajectory.grip_force, default=0.0):.3f} N); lower --target-force"
            )
        steps = [index]
    rows = []
    for step in steps:
        frame = trajectory.frames[step]
        left, right = frame.contact_counts()
        result = frame_metrics(frame, **options).as_dict()
        rows.append({"step": step, "time_s": frame.time, "grip_force_n": frame.grip_force,
                     "contacts_l": left, "contacts_r": right, **result})
    if args.json:
        json.dump({"trajectory": str(args.trajectory), "options": {
            k: v for k, v in options.items()}, "frames": rows}, sys.stdout, indent=2)
        print()
        return 0
    widths = {name: max(len(HEADERS[name]), *(len(fmt.format(row[name])) for row in rows))
              for name, fmt in COLUMNS}
    print("  ".join(HEADERS[name].rjust(widths[name]) for name, _ in COLUMNS))
    for row in rows:
        print("  ".join(fmt.format(row[name]).rjust(widths[name]) for name, fmt in COLUMNS))
    return 0

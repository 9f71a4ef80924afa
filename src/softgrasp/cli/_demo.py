"""The main job on a built-in example: metrics of the shipped example grasp trajectory.

Loads ``example_trajectory.npz`` (an analytic two-pad grasp on a soft cylinder, made by
``scripts/make_example_trajectory.py``), computes epsilon, volume and the gravity-resistant
metric for every frame and prints them, then the values where the grip force reaches 5 N.
"""

from __future__ import annotations

import argparse
from importlib import resources

from softgrasp.cli import _metrics


def example_trajectory_path() -> str:
    """Path of the example trajectory shipped inside the package."""
    return str(resources.files("softgrasp") / "data" / "example_trajectory.npz")


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--target-force", type=float, default=5.0, metavar="N",
                        help="also report the frame where the grip force first reaches N newtons")


def run(args: argparse.Namespace) -> int:
    path = example_trajectory_path()
    print(f"softgrasp demo: metrics of the example trajectory {path}")
    print("(analytic two-pad grasp on a 0.28 kg soft cylinder, grip force 0.5..10 N)\n")
    common = dict(trajectory=path, friction=0.8, edges=8, budget="B1", reference="contacts",
                  b3=False, json=False)
    _metrics.run(argparse.Namespace(target_force=None, **common))
    print(f"\nat the first frame with grip force >= {args.target_force} N:")
    return _metrics.run(argparse.Namespace(target_force=args.target_force, **common))

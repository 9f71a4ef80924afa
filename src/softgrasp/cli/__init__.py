"""The ``softgrasp`` command line: a thin shell over the library.

Each sub-command lives in its own module ``_<name>.py`` with ``add_args(parser)`` and
``run(args) -> int``; heavy imports happen inside ``run``, so ``softgrasp --help`` stays fast.
Errors that softgrasp raises on purpose (:class:`~softgrasp.errors.SoftGraspError`) become a
one-line message and exit code 2; anything else is a bug and shows its traceback.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from softgrasp._version import __version__
from softgrasp.errors import SoftGraspError

# (sub-command, module, one-line help)
COMMANDS = (
    ("demo", "_demo", "the main job on a built-in example"),
    ("objects", "_objects", "list the built-in test objects"),
    ("mesh", "_mesh", "make a tet mesh from a tet mesh, surface, point cloud or built-in object"),
    ("sample", "_sample", "sample antipodal grasp candidates into a DefGraspSim grasp file"),
    ("squeeze", "_squeeze", "squeeze an object at one grasp pose and save the trajectory"),
    ("metrics", "_metrics", "grasp quality metrics of a saved trajectory, per frame"),
    ("shake", "_shake", "ground truth: pickup and the 16-direction shake test of one grasp"),
    ("plan", "_plan", "rank grasp candidates on a mesh or scan and export the best"),
    ("run", "_run", "run an experiment (monotonicity, force_sweep, timing, plan, planning) into "
     "a folder"),
    ("report", "_report", "figures and the self-contained HTML report of a run directory"),
)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command."""
    parser = argparse.ArgumentParser(
        prog="softgrasp",
        description="Grasp quality of parallel-jaw grasps on soft 3D objects.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"softgrasp {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0,
                        help="log progress (-v) or debug details (-vv) to stderr")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, module_name, help_text in COMMANDS:
        module = importlib.import_module(f"softgrasp.cli.{module_name}")
        sub = commands.add_parser(name, help=help_text, description=module.__doc__,
                                  formatter_class=argparse.ArgumentDefaultsHelpFormatter)
        module.add_args(sub)
        sub.set_defaults(func=module.run)
    return parser


SIMULATING = ("demo", "squeeze", "shake", "plan", "run")
"""Sub-commands that run the simulator: they get its reproducible thread counts."""


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    args = build_parser().parse_args(argv)
    level = {0: logging.WARNING, 1: logging.INFO}.get(args.verbose, logging.DEBUG)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    if args.command in SIMULATING:
        from softgrasp.sim.threads import configure_threads

        configure_threads()  # one ipctk and one MKL thread (docs/engine.md#threads)
    try:
        return int(args.func(args))
    except SoftGraspError as error:
        print(f"softgrasp {args.command}: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"softgrasp {args.command}: interrupted", file=sys.stderr)
        return 130

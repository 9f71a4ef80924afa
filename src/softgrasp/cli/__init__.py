"""The ``softgrasp`` command line: a thin shell over the library.

Each sub-command lives in its own module ``_<name>.py`` with ``add_args(parser)`` and
``run(args) -> int``; heavy imports happen inside ``run``, so ``softgrasp --help`` stays fast.

Every failure a user can cause is one line on stderr, ``softgrasp COMMAND: error: ...``, naming
the file or value and the fix, and exit code 2: bad arguments (argparse, one line instead of the
usage block), errors softgrasp raises on purpose (:class:`~softgrasp.errors.SoftGraspError`),
and, as the last line of defence, operating-system errors (permissions, full disk, a folder
where a file was expected), undecodable files and libraries that exit the process (meshio 5.3.5
calls ``sys.exit(1)`` on some malformed files). Warnings are one line each too. Anything else is
a bug and shows its traceback.

Negative numbers are read as values (``--youngs-modulus -2e5`` is the number -2e5, rejected by
its range check); ``--youngs-modulus=-2e5`` works as well.
"""

from __future__ import annotations

import argparse
import importlib
import json
import logging
import re
import sys
import tomllib
import warnings

from softgrasp._version import __version__
from softgrasp.errors import SoftGraspError, SoftGraspWarning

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


# argparse takes "-2e5" for an option (its pattern only knows -2 and -2.5); any number is a value
_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$",
                              re.IGNORECASE)


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors and negative numbers in any notation as values."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {_one_line(message)} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command."""
    parser = Parser(
        prog="softgrasp",
        description="Grasp quality of parallel-jaw grasps on soft 3D objects.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"softgrasp {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0,
                        help="log progress (-v) or debug details (-vv) to stderr")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                     parser_class=Parser)
    for name, module_name, help_text in COMMANDS:
        module = importlib.import_module(f"softgrasp.cli.{module_name}")
        sub = commands.add_parser(name, help=help_text, description=module.__doc__,
                                  formatter_class=argparse.ArgumentDefaultsHelpFormatter)
        module.add_args(sub)
        sub.set_defaults(func=module.run)
    return parser


SIMULATING = ("demo", "squeeze", "shake", "plan", "run")
"""Sub-commands that run the simulator: they get its reproducible thread counts."""


def _one_line(text: object) -> str:
    """A message on one line (libraries put newlines in theirs)."""
    return "; ".join(line.strip() for line in str(text).splitlines() if line.strip())


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    command = _show_warning.command  # type: ignore[attr-defined]
    kind = "warning" if issubclass(category, SoftGraspWarning) else category.__name__
    print(f"softgrasp {command}: {kind}: {_one_line(message)}", file=sys.stderr)


def failure_message(error: BaseException) -> str | None:
    """The one-line message of a failure a user can cause, or None for a bug.

    Args:
        error: The exception that ended a command.
    """
    from softgrasp._files import describe_os_error

    if isinstance(error, SoftGraspError):
        return _one_line(error)
    if isinstance(error, SoftGraspWarning):  # a warning turned into an error (unit check)
        return _one_line(error)
    if isinstance(error, OSError):
        return _one_line(describe_os_error(error))
    if isinstance(error, UnicodeError):
        return _one_line(f"a file is not UTF-8 text ({error}); save it as UTF-8")
    if isinstance(error, tomllib.TOMLDecodeError):
        return _one_line(f"a file is not valid TOML: {error}")
    if isinstance(error, json.JSONDecodeError):
        return _one_line(f"a file is not valid JSON: {error}")
    if isinstance(error, SystemExit) and error.code not in (0, None):
        return (f"a library stopped on malformed input (exit code {error.code}); check the "
                f"input files")
    return None


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code (2 for bad arguments, as argparse's)."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exit_:  # --help, --version, or a one-line argument error
        return exit_.code if isinstance(exit_.code, int) else 2
    level = {0: logging.WARNING, 1: logging.INFO}.get(args.verbose, logging.DEBUG)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    if args.command in SIMULATING:
        from softgrasp.sim.threads import configure_threads

        configure_threads()  # one ipctk and one MKL thread (docs/engine.md#threads)
    with warnings.catch_warnings():
        _show_warning.command = args.command  # type: ignore[attr-defined]
        warnings.showwarning = _show_warning
        try:
            return int(args.func(args))
        except KeyboardInterrupt:
            print(f"softgrasp {args.command}: interrupted", file=sys.stderr)
            return 130
        except (Exception, SystemExit) as error:
            message = failure_message(error)
            if message is None:
                raise
            print(f"softgrasp {args.command}: error: {message}", file=sys.stderr)
            return 2

"""Argument types and checks shared by the sub-commands.

The types turn a bad value into argparse's one-line usage error (exit code 2) before anything
runs: ``--workers 0`` where a count is needed, ``--quality nan``, ``--steps 1e19``. Output paths
are checked here before any simulation, so a typo in ``--out`` costs a second, not a squeeze.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
from pathlib import Path

from softgrasp._files import check_output_dir, check_output_file
from softgrasp.experiments.config import MAX_GRASPS_PER_OBJECT, MAX_LOAD_STEPS, MAX_WORKERS

MAX_COUNT = 1_000_000
"""Upper bound of the count options (anything larger is a typo)."""


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def finite_float(text: str) -> float:
    """Any finite number."""
    return _number(text)


def positive_float(text: str) -> float:
    """A finite number > 0."""
    value = _number(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def fraction(text: str) -> float:
    """A finite number in [0, 1)."""
    value = _number(text)
    if not 0 <= value < 1:
        raise argparse.ArgumentTypeError(f"must be in [0, 1), got {text!r}")
    return value


def int_in(low: int, high: int = MAX_COUNT, *, meaning: str = ""):
    """An integer in [low, high]; ``meaning`` explains a special value in the message."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(
                f"must be an integer in [{low}, {high}]{meaning}, got {text!r}")
        return value

    parse.__name__ = f"integer in [{low}, {high}]"
    return parse


positive_int = int_in(1)
nonnegative_int = int_in(0)
workers_or_zero = int_in(0, MAX_WORKERS, meaning=" (0: one per core)")
load_steps = int_in(1, MAX_LOAD_STEPS)
candidate_count = int_in(1, MAX_GRASPS_PER_OBJECT)


def output_file(path: Path, option: str, suffixes: tuple[str, ...] | None = None) -> Path:
    """Check an output file option before any work (suffix, folder, permissions)."""
    from softgrasp.errors import OutputPathError

    if suffixes is not None and path.suffix.lower() not in suffixes:
        raise OutputPathError(f"{option} {path}: unknown suffix {path.suffix!r}; use one of "
                              f"{', '.join(suffixes)}")
    return check_output_file(path, option=option)


def output_dir(path: Path, option: str) -> Path:
    """Check an output folder option before any work."""
    return check_output_dir(path, option=option)


def remove_if_created(folder: Path, created: bool) -> None:
    """After a failure: remove ``folder`` if this command created it and it holds no result
    (nothing is left under the output name of a command that failed to start)."""
    if not created or not folder.is_dir():
        return
    tasks = folder / "tasks"
    if tasks.is_dir() and any(p.suffix == ".json" and not p.name.startswith(".")
                              for p in tasks.iterdir()):
        return
    shutil.rmtree(folder, ignore_errors=True)


def exists(path: str | os.PathLike) -> bool:
    """Whether ``path`` exists (a broken link counts)."""
    return os.path.lexists(path)

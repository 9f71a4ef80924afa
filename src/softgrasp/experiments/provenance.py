"""What produced a result: library versions, platform and git revision (recorded with every run)."""

from __future__ import annotations

import functools
import os
import platform
import subprocess
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

TRACKED_PACKAGES = ("softgrasp", "numpy", "scipy", "numba", "ipctk", "cholespy", "h5py", "meshio",
                    "trimesh", "gmsh", "matplotlib", "tqdm")


def package_versions(names: tuple[str, ...] = TRACKED_PACKAGES) -> dict[str, str | None]:
    """Installed version of each package (None if it is not installed)."""
    versions: dict[str, str | None] = {}
    for name in names:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def git_revision(start: Path | None = None) -> str | None:
    """The git commit of the source tree softgrasp runs from (with ``-dirty``), or None."""
    folder = Path(start or Path(__file__).resolve().parent)
    try:
        revision = subprocess.run(["git", "describe", "--always", "--dirty", "--abbrev=12"],
                                  cwd=folder, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return revision.stdout.strip() or None if revision.returncode == 0 else None


@functools.lru_cache(maxsize=1)
def source_revision() -> str | None:
    """:func:`git_revision` of this process's softgrasp source tree (asked once per process:
    every result row records it)."""
    return git_revision()


def environment() -> dict[str, Any]:
    """A JSON-serialisable description of the software environment."""
    return {
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "machine": platform.machine(),
        "processor_count": os.cpu_count(),
        "packages": package_versions(),
        "git_revision": git_revision(),
    }

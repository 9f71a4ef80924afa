"""The package's layers: imports point downward only, and heavy libraries stay at the edges."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import softgrasp

PACKAGE = Path(softgrasp.__file__).parent
BASE = {"errors", "tolerances", "constants", "_files", "_version", "_arrays", "_process"}

# What each top-level part of softgrasp may import (besides itself and BASE); the table in
# CONTRIBUTING.md "Layering" says the same.
ALLOWED = {
    "errors": set(),
    "_files": set(),
    "_version": set(),
    "_arrays": set(),
    "_process": set(),
    "tolerances": set(),
    "constants": set(),
    "geometry": set(),
    "contacts": set(),
    "ground_truth": set(),
    "fem": {"geometry"},
    "wrench": {"geometry", "contacts"},
    "sim": {"fem", "geometry", "contacts", "ground_truth"},
    "metrics": {"wrench", "geometry", "contacts"},
    "sampling": {"geometry"},
    "io": {"geometry", "contacts", "ground_truth"},
    "objects": {"geometry", "io"},
    "experiments": {"sim", "metrics", "sampling", "io", "objects", "fem", "wrench", "geometry",
                    "contacts", "ground_truth"},
    "plotting": {"experiments", "metrics", "io", "contacts", "geometry", "wrench"},
    "cli": None,  # the top: anything
    "__init__": {"contacts", "errors", "geometry"},
    "__main__": {"cli"},
}
IPCTK_ONLY_IN = {"sim/_ipc.py"}


def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        relative = path.relative_to(PACKAGE)
        part = relative.parts[0].removesuffix(".py")
        yield relative, part, ast.parse(path.read_text(), filename=str(path))


def _imported(tree):
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.module
        elif isinstance(node, ast.ImportFrom) and node.level > 0:
            yield "softgrasp.<relative>"


def test_every_part_is_known():
    parts = {part for _, part, _ in _modules()}
    assert parts <= set(ALLOWED), f"add a layering rule for {parts - set(ALLOWED)}"


def test_imports_point_downward():
    problems = []
    for relative, part, tree in _modules():
        allowed = ALLOWED[part]
        for name in _imported(tree):
            if name == "softgrasp.<relative>":
                problems.append(f"{relative}: relative import (use absolute softgrasp.* imports)")
                continue
            if not name.startswith("softgrasp"):
                continue
            pieces = name.split(".")
            target = pieces[1] if len(pieces) > 1 else "__init__"
            if allowed is None or target == part or target in BASE:
                continue
            if target == "__init__" and part != "__init__":
                problems.append(f"{relative}: imports the package root (import the module itself)")
            elif target not in allowed:
                problems.append(f"{relative}: {part} must not import {name}")
    assert not problems, "\n".join(problems)


def test_ipctk_is_imported_only_by_the_adapter():
    offenders = [str(relative) for relative, _, tree in _modules()
                 if any(n.split(".")[0] == "ipctk" for n in _imported(tree))
                 and str(relative) not in IPCTK_ONLY_IN]
    assert not offenders


@pytest.mark.parametrize("module", ["softgrasp", "softgrasp.metrics", "softgrasp.contacts"])
def test_importing_light_modules_loads_no_simulator(module):
    code = (
        f"import sys, {module}\n"
        "heavy = [m for m in ('ipctk', 'matplotlib', 'numba', 'gmsh', 'trimesh', 'meshio') "
        "if m in sys.modules]\n"
        "sim = [m for m in sys.modules if m.startswith('softgrasp.sim') or "
        "m.startswith('softgrasp.fem')]\n"
        "print(heavy + sim)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout

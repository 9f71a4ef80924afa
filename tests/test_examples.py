"""Every script in examples/ runs and passes its own closing check (in a fresh interpreter)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"

RUNS = {  # script -> (arguments that keep it small, marks)
    "metrics_on_contacts.py": ([], []),
    "custom_experiment.py": ([], [pytest.mark.sim]),
    "quickstart.py": (["--quick"], [pytest.mark.sim, pytest.mark.slow]),
}
TESTED_ELSEWHERE = {"plan_on_scan.py"}  # the scan pipeline's end-to-end test runs it


def run_example(name: str, arguments: list[str], tmp_path: Path) -> str:
    env = dict(os.environ)
    # This tree's package first, whatever the environment has installed.
    env["PYTHONPATH"] = os.pathsep.join(
        [str(ROOT / "src"), *filter(None, [env.get("PYTHONPATH")])])
    done = subprocess.run([sys.executable, str(EXAMPLES / name), *arguments], cwd=tmp_path,
                          env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, f"{name} failed:\n{done.stdout}\n{done.stderr}"
    return done.stdout


@pytest.mark.parametrize("name", [pytest.param(name, marks=marks)
                                  for name, (_, marks) in RUNS.items()])
def test_example_runs_and_checks_itself(name, tmp_path):
    out = run_example(name, RUNS[name][0], tmp_path)
    assert out.rstrip().splitlines()[-1] == f"{name.removesuffix('.py')}: ok", out
    assert not any(tmp_path.iterdir()), "examples leave nothing in the working directory"


def test_every_example_is_run_by_the_suite():
    scripts = {path.name for path in EXAMPLES.glob("*.py")}
    assert scripts - RUNS.keys() - TESTED_ELSEWHERE == set()

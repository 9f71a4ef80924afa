"""Real scans end to end: the Stanford bunny scan -> mesh -> sample -> plan, and a range scan.

Both scans ship inside pymeshlab (``pymeshlab/tests/sample_meshes``; the bunny is the Stanford
Bunny of the Stanford 3D Scanning Repository, research use with credit; pymeshlab is GPL-3.0).
The pipeline is ``examples/plan_on_scan.py --quick`` (CI size, under a minute on one core).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pymeshlab = pytest.importorskip("pymeshlab", reason="the scan pipeline needs the [scan] extra")

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = Path(pymeshlab.__file__).parent / "tests" / "sample_meshes"


@pytest.mark.sim
@pytest.mark.slow
def test_bunny_scan_to_ranked_grasps(tmp_path):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT / "src"), *filter(None, [os.environ.get("PYTHONPATH")])])}
    out = tmp_path / "bunny"
    done = subprocess.run([sys.executable, str(ROOT / "examples" / "plan_on_scan.py"),
                           "--quick", "--out", str(out)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stdout + done.stderr
    lines = done.stdout.rstrip().splitlines()
    assert lines[-1] == "plan_on_scan: ok", done.stdout
    assert "pose: input y axis up" in done.stdout and "(scale 0.25)" in done.stdout
    ranking = json.loads((out / "plan" / "ranking.json").read_text())
    assert 1 <= len(ranking["grasps"]) <= 3
    assert (out / "plan" / "report.html").is_file()


def test_single_view_range_scan_is_a_clear_error(tmp_path, capsys):
    from softgrasp.cli import main

    scan = SAMPLES / "rangemaps" / "face000.ply"
    assert main(["mesh", str(scan), "-o", str(tmp_path / "face.msh"), "--scale", "0.001",
                 "--no-progress"]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and "single-view range scan" in error[0]
    assert not list(tmp_path.iterdir())


def test_the_bunny_in_its_file_units_asks_for_the_scale(tmp_path, capsys):
    from softgrasp.cli import main

    assert main(["mesh", str(SAMPLES / "bunny.obj"), "-o", str(tmp_path / "b.msh"),
                 "--no-progress"]) == 2
    error = capsys.readouterr().err
    assert "over 0.5 m" in error and "--scale" in error and "--assume-metres" in error
    assert not list(tmp_path.iterdir())

"""The committed results (docs/results/<run>: tables, figures, analysis, configuration) are the
source of their reports: ``softgrasp report`` on a copy regenerates report.html without
trajectories, and the figures it redraws from analysis.json are the committed ones."""

import shutil
from pathlib import Path

import pytest

RESULTS = Path(__file__).resolve().parents[2] / "docs" / "results"
RUNS = sorted(p.name for p in RESULTS.iterdir() if (p / "analysis.json").is_file()) \
    if RESULTS.is_dir() else []


def test_generated_reports_are_not_committed():
    import subprocess

    tracked = subprocess.run(["git", "ls-files", "docs/results"], cwd=RESULTS.parents[1],
                             capture_output=True, text=True, check=False).stdout.split()
    if not tracked:
        pytest.skip("not a git checkout")
    assert not [name for name in tracked if name.endswith("report.html")]


@pytest.mark.parametrize("run", RUNS)
def test_report_regenerates_from_the_committed_directory(run, tmp_path, capsys):
    from softgrasp.cli import main

    copy = tmp_path / run
    shutil.copytree(RESULTS / run, copy, ignore=shutil.ignore_patterns("report.html"))
    assert not (copy / "trajectories").exists()
    assert main(["report", str(copy)]) == 0
    assert f"report: {copy / 'report.html'}" in capsys.readouterr().out
    page = (copy / "report.html").read_text()
    assert "data-errors" in page and "(no description yet)" not in page
    for svg in sorted((RESULTS / run / "figures").glob("*.svg")):
        assert (copy / "figures" / svg.name).read_text() == svg.read_text(), svg.name

"""``softgrasp metrics``: the default budget BF, named in the headers, and the paper's B1 too."""

from __future__ import annotations

import json
from importlib import resources

import pytest

from softgrasp.cli import main
from softgrasp.contacts import Trajectory
from softgrasp.metrics import frame_metrics

EXAMPLE = str(resources.files("softgrasp") / "data" / "example_trajectory.npz")


def test_table_names_the_budget_and_shows_b1(capsys):
    assert main(["metrics", EXAMPLE, "--target-force", "5"]) == 0
    header, row = capsys.readouterr().out.strip().splitlines()
    assert "Qsec_BF[N]" in header and "Qsec_BF_uncapped[N]" in header and "Qsec_B1[N]" in header
    assert main(["metrics", EXAMPLE, "--target-force", "5", "--budget", "B1"]) == 0
    header = capsys.readouterr().out.splitlines()[0]
    assert "Qsec_B1[N]" in header and "BF" not in header and header.count("Qsec_B1[N]") == 1


def test_json_values_are_frame_metrics_of_the_default_budget(capsys):
    assert main(["metrics", EXAMPLE, "--target-force", "5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    (frame,) = out["frames"]
    trajectory = Trajectory.load(EXAMPLE)
    expected = frame_metrics(trajectory.frames[frame["step"]],
                             torque_scale=trajectory.torque_scale)
    assert out["options"]["budget"] == frame["budget"] == "BF"
    assert frame["q_sec"] == pytest.approx(expected.q_sec, rel=1e-12)
    assert frame["q_sec_b1"] == pytest.approx(expected.q_sec_b1, rel=1e-12)
    assert frame["q_sec"] > frame["q_sec_b1"] > 0

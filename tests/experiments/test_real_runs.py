"""Small real runs (simulator): the CI-size experiment end to end and the plan command."""

import argparse
import importlib.util
import json

import pytest

from softgrasp.experiments.results import read_results

pytestmark = [pytest.mark.slow, pytest.mark.sim]

HAVE_SHAKE = importlib.util.find_spec("softgrasp.sim.shake") is not None


def parse(module, argv):
    parser = argparse.ArgumentParser()
    module.add_args(parser)
    return parser.parse_args(argv)


def test_ci_small_end_to_end(tmp_path, capsys):
    from softgrasp.cli import _run

    argv = ["ci_small", "--grasps", "2", "--out-dir", str(tmp_path / "run"), "--workers", "2",
            "--shake-resolution", "25", "--no-progress"]
    if not HAVE_SHAKE:  # until softgrasp.sim.shake lands
        argv.append("--no-shake")
    assert _run.run(parse(_run, argv)) == 0
    out = capsys.readouterr().out
    assert "Average over objects (Table I)" in out and "Per object" not in out
    assert "Average over objects with at least 5 grasps that held" in out
    run_dir = tmp_path / "run"
    rows = read_results(run_dir)
    assert len(rows) == 4 and {r["object"] for r in rows} == {"box", "tall_cylinder"}
    ok = [r for r in rows if r["status"] == "ok"]
    assert ok, [r["message"] for r in rows]
    for row in ok:
        assert row["q_sec_bf_n"] > 0 and row["q_sec_b1_n"] > 0
        assert row["reached_force_n"] >= row["target_force_n"] * 0.999
        assert (run_dir / row["trajectory"]).exists()
        if HAVE_SHAKE:
            assert 0 <= row["linear_instability_m_s2"] <= 50
    assert json.loads((run_dir / "config.json").read_text())["squeeze"]["steps"] == 3
    page = (run_dir / "report.html").read_text()
    assert "<h2>Grasps on " in page and "<canvas" in page
    assert '"fields":{"deformation":' in page  # a saved grasp shown deformed
    if HAVE_SHAKE:
        assert list((run_dir / "figures").glob("monotonicity_*.svg"))


def test_plan_command_on_a_builtin_object(tmp_path, capsys):
    from softgrasp.cli import _plan
    from softgrasp.io.grasps import read_grasps

    argv = ["builtin:box", "--candidates", "2", "--top", "1", "--steps", "2",
            "--quality", "0.01", "--out", str(tmp_path / "plan"), "--workers", "2",
            "--no-progress"]
    assert _plan.run(parse(_plan, argv)) == 0
    out = capsys.readouterr().out
    assert out.startswith("Best grasp: #1 ") and "when lifted in simulation" in out
    assert "F(Q) = squeeze force to reach the quality [N]" in out  # the legend line
    assert read_grasps(tmp_path / "plan" / "top_grasps.h5").shape == (1, 7)
    assert (tmp_path / "plan" / "report.html").exists()
    ranked = json.loads((tmp_path / "plan" / "ranking.json").read_text())["grasps"]
    assert ranked[0]["peak_von_mises_pa"] > 0 and ranked[0]["max_deformation_m"] > 0
    assert isinstance(ranked[0]["pickup_success"], bool)

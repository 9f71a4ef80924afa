"""Table I against both shake criteria (``benchmarks/criteria_comparison.py --table-i``), on the
committed 50-grasp comparison: the joined rank correlations equal scipy's on the same data."""

from __future__ import annotations

import importlib.util
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import spearmanr

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "docs" / "results" / "criteria-comparison"


def _benchmark():
    spec = importlib.util.spec_from_file_location(
        "criteria_comparison", ROOT / "benchmarks" / "criteria_comparison.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("criteria-metrics")
    for name in ("results.csv", "config.toml"):
        shutil.copy(RESULTS / "metrics" / name, run_dir / name)
    rows = [json.loads(line) for line in (RESULTS / "criteria.jsonl").read_text().splitlines()]
    rows = {r["task_id"]: r for r in rows}
    _benchmark().table_i(run_dir, rows)
    return run_dir, rows


@pytest.mark.parametrize("criterion", ["slip-onset", "contact-loss"])
def test_per_object_spearman_matches_scipy(tables, criterion):
    from softgrasp.experiments.results import read_results

    run_dir, rows = tables
    table = json.loads((run_dir / f"table_i_{criterion}.json").read_text())
    metrics = {r["task_id"]: r for r in read_results(run_dir)}
    for row in table["per_object"]:
        if row["metric"] != "epsilon (BF)":
            continue
        ids = sorted(t for t in metrics if metrics[t]["object"] == row["object"])
        truth = [rows[t][criterion]["mean"] if rows[t][criterion]["pickup"] else 0.0
                 for t in ids]
        value = [float(metrics[t]["epsilon_bf_n"]) for t in ids]
        expected = spearmanr(value, truth).statistic
        if np.isnan(expected):  # the torus: no grasp held, every ground truth a tie at 0
            assert np.isnan(row["spearman"]), row["object"]
        else:
            assert row["spearman"] == pytest.approx(expected, abs=1e-12), row["object"]
        assert row["censored"] == sum("censored" in rows[t][criterion]["statuses"]
                                      and rows[t][criterion]["pickup"] for t in ids)
    assert table["summary"]["grasps_scored"] == 50


def test_the_criteria_give_different_tables(tables):
    run_dir, _ = tables
    spearman = {c: {r["metric"]: r["spearman"] for r in json.loads(
        (run_dir / f"table_i_{c}.json").read_text())["summary"]["table"]}
        for c in ("slip-onset", "contact-loss")}
    assert np.isfinite(spearman["contact-loss"]["epsilon (BF)"])
    assert spearman["contact-loss"]["epsilon (BF)"] != spearman["slip-onset"]["epsilon (BF)"]


def test_grasps_missing_from_the_criteria_file_are_an_error(tmp_path):
    for name in ("results.csv", "config.toml"):
        shutil.copy(RESULTS / "metrics" / name, tmp_path / name)
    with pytest.raises(SystemExit, match="not in the criteria file"):
        _benchmark().table_i(tmp_path, {})


def test_another_slip_onset_replaces_only_that_half(capsys):
    """``--slip-onset RUN_DIR``: the committed v2.1 run's per-direction answers take the slip
    onset's place, the contact loss is kept, and the summary's rank correlation is scipy's."""
    from softgrasp.experiments.results import read_results

    run_dir = ROOT / "docs" / "results" / "monotonicity-10x10-v2.1"
    rows = [json.loads(line) for line in (RESULTS / "criteria.jsonl").read_text().splitlines()]
    module = _benchmark()
    joined = module.with_slip_onset_of(run_dir, rows)
    theirs = {r["task_id"]: r for r in read_results(run_dir)}
    assert len(joined) == len(rows) == 50
    for old, new in zip(rows, joined, strict=True):
        other = theirs[new["task_id"]]
        assert new["contact-loss"] == old["contact-loss"]
        assert new["slip-onset"]["failure"] == [other[f"failure_accel_{i:02d}_m_s2"]
                                                for i in range(16)]
        assert new["slip-onset"]["pickup"] is bool(other["pickup_success"])
        assert len(new["slip-onset"]["statuses"]) == 16
    capsys.readouterr()
    module.summary(joined)
    out = capsys.readouterr().out
    held = [r for r in joined if r["slip-onset"]["pickup"] and r["contact-loss"]["pickup"]]
    rho = spearmanr([r["slip-onset"]["mean"] for r in held],
                    [r["contact-loss"]["mean"] for r in held]).statistic
    assert f"{len(held)} with a pickup that held under both criteria" in out
    assert f"slip onset vs contact loss): {rho:.3f}" in out
    # two tall-cylinder grasps hold under v2.1's settle but failed the comparison's pickup
    assert sum(r["slip-onset"]["pickup"] for r in joined) == len(held) + 2

"""Metric column names carry their budget; result files written before that still load and report
(``docs/metrics.md#budgets``, ``softgrasp.experiments.columns``)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from softgrasp.experiments.budget_columns import (
    curve_columns,
    metric_column,
    metric_columns,
    upgrade_row,
)
from softgrasp.experiments.config import config_from_dict
from softgrasp.experiments.results import load_analysis, read_results
from softgrasp.experiments.run import EXPERIMENT_REGISTRY
from softgrasp.experiments.table import read_csv

RESULTS = Path(__file__).resolve().parents[2] / "docs" / "results"
COMMITTED = sorted(p.parent for p in RESULTS.glob("*/results.csv"))


def test_names():
    assert metric_column("q_sec", "BF") == "q_sec_bf_n"
    assert metric_column("q_sec", "B1", uncapped=True) == "q_sec_b1_uncapped_n"
    assert metric_column("volume", "B1", curve=True) == "curve_volume_b1_n6"
    assert metric_column("q_sec", "B3") == "q_sec_b3_n"        # the names B3 always had
    columns = metric_columns("BF")
    assert columns["q_sec_bf_n"] == "q_sec" and columns["q_sec_b1_n"] == "q_sec_b1"
    assert columns["q_sec_b1_uncapped_n"] == "q_sec_b1_uncapped"
    assert "q_sec_n" not in columns and "curve_q_sec_bf_uncapped_n" in curve_columns("BF")
    # with the paper's budget configured, B1's columns are written once
    paper = metric_columns("B1")
    assert paper["q_sec_b1_n"] == "q_sec" and "q_sec_b1" not in paper.values()


def test_a_legacy_row_is_renamed_by_its_budget_and_a_new_row_is_left_alone():
    legacy = {"budget": "B1", "q_sec_n": 0.3, "epsilon_n": 0.1, "volume_n6": 1e-6,
              "curve_q_sec_n": [0.1, 0.3], "q_sec_over_weight": 0.2, "q_sec_b3_n": 0.9}
    row = upgrade_row(dict(legacy))
    assert row == {"budget": "B1", "q_sec_b1_n": 0.3, "epsilon_b1_n": 0.1,
                   "volume_b1_n6": 1e-6, "curve_q_sec_b1_n": [0.1, 0.3],
                   "q_sec_b1_over_weight": 0.2, "q_sec_b3_n": 0.9}
    current = {"budget": "BF", "q_sec_bf_n": 2.0, "q_sec_b1_n": 0.3}
    assert upgrade_row(dict(current)) == current


@pytest.mark.parametrize("run_dir", COMMITTED, ids=lambda p: p.name)
def test_committed_results_load_under_the_budget_names(run_dir):
    raw = read_csv(run_dir / "results.csv")
    rows = read_results(run_dir)
    assert len(rows) == len(raw) and rows
    for before, after in zip(raw, rows, strict=True):
        assert "q_sec_n" not in after and "curve_q_sec_n" not in after
        if before.get("q_sec_n"):
            assert after["budget"] == "B1"
            assert after["q_sec_b1_n"] == pytest.approx(float(before["q_sec_n"]), rel=1e-15)


@pytest.mark.parametrize("name", ["monotonicity-10x5", "force_sweep-10x3", "timing-box"])
def test_committed_runs_still_analyse_to_their_committed_tables(name, tmp_path):
    """The committed analyses were made with the old names; re-analysing the committed
    results.csv under the new ones gives the same headline table."""
    run_dir = RESULTS / name
    config = config_from_dict(json.loads((run_dir / "config.json").read_text()))
    analysis = EXPERIMENT_REGISTRY[config.name].analyse(read_results(run_dir), config)
    committed = load_analysis(run_dir)
    caption, table = committed.tables[0]
    again = dict(analysis.tables)[caption]
    key = "metric" if "metric" in table[0] else next(iter(table[0]))
    old = {str(r[key]): r for r in table}
    new = {str(r[key]): r for r in again}
    assert set(old) <= set(new), sorted(set(old) - set(new))
    for label, row in old.items():
        for column, value in row.items():
            if isinstance(value, float) and math.isfinite(value):
                assert new[label][column] == pytest.approx(value, rel=1e-9, abs=1e-12), \
                    (label, column)


def test_report_tables_of_a_committed_run_use_the_budget_names():
    """The report's grasp table, chosen grasp and force-space figure read the renamed columns
    (rendering the whole page needs the trajectories, which are not committed)."""
    from softgrasp.experiments.report import choose_grasp, force_space_scene, shown_columns

    rows = read_results(RESULTS / "monotonicity-10x5")
    columns = shown_columns(rows[0]["budget"])
    assert "q_sec_b1_n" in columns and all(not c.startswith("q_sec_n") for c in columns)
    chosen = choose_grasp(rows)
    best = max((r for r in rows if r["status"] == "ok"), key=lambda r: r["q_sec_b1_uncapped_n"])
    assert chosen["task_id"] == best["task_id"]
    scene, table = force_space_scene(chosen)
    assert scene is not None and "budget B1" in scene.caption and len(table) == 16

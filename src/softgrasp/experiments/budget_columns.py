"""Result-table column names of the metrics: the budget is part of every name.

``q_sec_bf_n`` is Q_sec with the default budget BF, ``q_sec_b1_n`` the paper's (B1),
``curve_q_sec_b1_n`` its value per load step (``docs/metrics.md#budgets`` defines the budgets).
Result files written before the budget was in the names (``q_sec_n``, ``curve_epsilon_n``, ...,
with a ``budget`` column, B1 in every committed run) load under today's names through
:func:`upgrade_row`, which :func:`softgrasp.experiments.results.read_results` applies.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from softgrasp.metrics.frame import B1_FIELDS
from softgrasp.wrench.gws import check_budget

UNITS = {"epsilon": "n", "volume": "n6", "q_sec": "n", "q_dir": "n", "q_proj": "n"}
"""Unit suffix of each metric's columns."""


def metric_column(metric: str, budget: str, *, uncapped: bool = False,
                  curve: bool = False) -> str:
    """The result column of ``metric`` (epsilon, volume, q_sec, q_dir, q_proj) with ``budget``.

    The budget is part of every name, so a table never leaves the reader guessing: e.g.
    ``q_sec_bf_n`` (the default budget BF), ``q_sec_b1_n`` (the paper's B1),
    ``q_sec_bf_uncapped_n``, ``curve_q_sec_b1_n`` (one value per load step), ``volume_b1_n6``.
    Files written before the budget was in the names load through :func:`upgrade_row`.
    """
    name = f"{metric}_{check_budget(budget).value.lower()}"
    name += f"_uncapped_{UNITS[metric]}" if uncapped else f"_{UNITS[metric]}"
    return f"curve_{name}" if curve else name


def metric_columns(budget: str) -> dict[str, str]:
    """Row column -> :class:`~softgrasp.metrics.FrameMetrics` field at the target frame: the
    metrics of ``budget`` and of B1 (once if they are the same), the B3 ones (NaN unless
    ``include_b3``), force closure and the hull status of ``budget``, and the contact counts."""
    columns = {}
    for field in ("epsilon", "volume", "q_sec", "q_dir"):
        columns[metric_column(field, budget)] = field
    for field in ("q_sec", "q_dir"):
        columns[metric_column(field, budget, uncapped=True)] = f"{field}_uncapped"
    columns[metric_column("q_proj", budget)] = "q_proj"
    if budget != "B1":
        for field in ("epsilon", "volume", "q_sec", "q_dir"):
            columns[metric_column(field, "B1")] = B1_FIELDS[field]
        for field in ("q_sec", "q_dir"):
            columns[metric_column(field, "B1", uncapped=True)] = B1_FIELDS[f"{field}_uncapped"]
    columns.update({"q_sec_b3_n": "q_sec_b3", "q_dir_b3_n": "q_dir_b3",
                    "q_sec_b3_uncapped_n": "q_sec_b3_uncapped",
                    "q_dir_b3_uncapped_n": "q_dir_b3_uncapped",
                    "force_closure": "force_closure", "hull_status": "hull_status",
                    "contact_count": "contact_count", "finger_count": "finger_count",
                    "metric_flags": "flags"})
    return columns


def curve_columns(budget: str) -> dict[str, str]:
    """Per-load-step columns (lists, one value per load step) -> FrameMetrics field."""
    columns = {metric_column(field, budget, curve=True): field
               for field in ("epsilon", "volume", "q_sec", "q_dir")}
    columns[metric_column("q_sec", budget, uncapped=True, curve=True)] = "q_sec_uncapped"
    if budget != "B1":
        columns.update({metric_column(field, "B1", curve=True): B1_FIELDS[field]
                        for field in ("epsilon", "volume", "q_sec", "q_dir")})
    columns.update({"curve_q_sec_b3_n": "q_sec_b3", "curve_q_dir_b3_n": "q_dir_b3",
                    "curve_finger_count": "finger_count"})
    return columns


LEGACY_COLUMNS = {  # column without the budget -> (metric, uncapped, curve)
    "epsilon_n": ("epsilon", False, False), "volume_n6": ("volume", False, False),
    "q_sec_n": ("q_sec", False, False), "q_dir_n": ("q_dir", False, False),
    "q_sec_uncapped_n": ("q_sec", True, False), "q_dir_uncapped_n": ("q_dir", True, False),
    "q_proj_n": ("q_proj", False, False), "curve_epsilon_n": ("epsilon", False, True),
    "curve_volume_n6": ("volume", False, True), "curve_q_sec_n": ("q_sec", False, True),
    "curve_q_dir_n": ("q_dir", False, True)}
"""Columns of result files written before the budget was in the names (their ``budget``
column, B1 in every committed run, says which budget they hold)."""


def upgrade_row(row: dict[str, Any]) -> dict[str, Any]:
    """``row`` with its pre-budget-name columns renamed (:data:`LEGACY_COLUMNS`; e.g.
    ``q_sec_n`` of a B1 row -> ``q_sec_b1_n``, ``q_sec_over_weight`` -> ``q_sec_b1_over_weight``);
    rows with the current names come back unchanged. Changes ``row`` in place and returns it."""
    if row.get("q_sec_n") is None and row.get("epsilon_n") is None:
        return row
    budget = row.get("budget") or "B1"
    for old, (metric, uncapped, curve) in LEGACY_COLUMNS.items():
        value = row.pop(old, None)
        new = metric_column(metric, budget, uncapped=uncapped, curve=curve)
        if value is not None and row.get(new) is None:
            row[new] = value
    ratio = row.pop("q_sec_over_weight", None)
    if ratio is not None:
        row.setdefault(f"q_sec_{budget.lower()}_over_weight", ratio)
    return row


def rows_budget(rows: Iterable[Mapping[str, Any]]) -> str:
    """The budget of a run's rows: their ``budget`` column (B1 in files that predate it)."""
    return next((str(r["budget"]) for r in rows if r.get("budget")), "B1")


def plan_column(key: str, budget: str) -> str:
    """The result column a ranking metric of ``plan`` (a key of ``PLAN_METRICS``) reads, with the
    run's ``budget`` where the metric does not name its own."""
    from softgrasp.experiments.config import PLAN_METRICS

    metric, own, uncapped = PLAN_METRICS[key]
    return metric_column(metric, own or budget, uncapped=uncapped)


def curve_of(column: str) -> str:
    """The per-load-step column of a metric column (``q_sec_bf_n`` -> ``curve_q_sec_bf_n``)."""
    return f"curve_{column}"

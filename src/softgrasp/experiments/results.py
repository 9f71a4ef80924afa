"""Typed result tables and the analysis record an experiment leaves in its run directory.

``results.csv`` holds strings; :func:`read_results` turns them back into numbers, booleans and
lists (the ``curve_*`` and ``pose`` columns). :class:`Analysis` is what an experiment's
``analyse`` returns: tables, declarative figure specifications (drawn by the presentation layer,
:mod:`softgrasp.cli._report`, because ``experiments`` must not import ``plotting``) and the
stated parameters; it is saved as ``analysis.json``.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any

import numpy as np

from softgrasp.errors import RunDirectoryError
from softgrasp.experiments.budget_columns import upgrade_row
from softgrasp.experiments.config import ExperimentKind
from softgrasp.experiments.runner import TaskStatus
from softgrasp.experiments.table import read_csv

LIST_COLUMN_PREFIXES = ("curve_", "pose")
_INT = re.compile(r"-?\d+")


def parse_cell(column: str, text: str) -> Any:
    """One CSV cell back to its value (see :func:`softgrasp.experiments.table.write_csv`)."""
    if column.startswith(LIST_COLUMN_PREFIXES):
        return [parse_cell("", t) for t in text.split()]
    if text == "":
        return None
    if text in ("true", "false"):
        return text == "true"
    if _INT.fullmatch(text):
        return int(text)
    try:
        return float(text)
    except ValueError:
        return text


def read_results(path_or_run_dir: str | os.PathLike) -> list[dict[str, Any]]:
    """Typed rows of ``results.csv`` (a file, a run directory, or a folder of parts).

    Raises:
        RunDirectoryError: no such table, or a damaged one (empty file, a cut row).
    """
    path = Path(path_or_run_dir)
    if path.is_dir() and (path / "results.csv").exists():
        path = path / "results.csv"
    elif path.is_dir() and not any(path.glob("part-*.csv")):
        raise RunDirectoryError(f"{path}: no results.csv; finish the run with `softgrasp run`, "
                                f"or table a stopped one with `softgrasp report --partial`")
    # files from before the budget was in the column names load under today's names
    return [upgrade_row({k: parse_cell(k, v) for k, v in row.items()}) for row in read_csv(path)]


def finite(values: Sequence[Any]) -> np.ndarray:
    """Values as floats with None -> NaN, shape (n,)."""
    return np.array([math.nan if v is None else float(v) for v in values], dtype=float)


def min_max(values: Sequence[float]) -> np.ndarray:
    """Min-max normalisation to [0, 1] (``docs/metrics.md#normalisation``); constant -> 0, NaN
    kept."""
    v = finite(values)
    good = v[np.isfinite(v)]
    if good.size == 0 or good.max() == good.min():
        return np.where(np.isfinite(v), 0.0, np.nan)
    return (v - good.min()) / (good.max() - good.min())


class FigureKind(StrEnum):
    """The figures an analysis can ask for; each is drawn by one
    :mod:`softgrasp.plotting.figures` function (``softgrasp.cli._report.FIGURE_FUNCTIONS``)."""

    METRIC_VS_GROUND_TRUTH = "metric_vs_ground_truth"  # Fig. 4
    QUALITY_VS_FORCE = "quality_vs_force"              # Figs. 5 and 7, plan
    TIMING = "timing"                                  # Table II
    SUCCESS_RATES = "success_rates"                    # planning
    CONVERGENCE = "convergence"                        # the convergence study


@dataclass(frozen=True)
class FigureSpec:
    """A figure to draw: ``kind`` names a :mod:`softgrasp.plotting.figures` function.

    Attributes:
        kind: Which figure (a :class:`FigureKind`, or its value).
        stem: Output path under ``figures/`` without suffix.
        caption: Caption in the report.
        args: Keyword arguments of the plotting function (JSON values; no ``out_stem``).

    Raises:
        ValueError: an unknown kind.
    """

    kind: FigureKind
    stem: str
    caption: str
    args: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", FigureKind(self.kind))


@dataclass(frozen=True)
class Analysis:
    """An experiment's results after the runs.

    Attributes:
        experiment: Experiment kind (a :class:`~softgrasp.experiments.config.ExperimentKind`,
            or its value).
        summary: Headline numbers (JSON values).
        parameters: The stated analysis parameters (protocols, tolerances, seeds).
        tables: (caption, rows) pairs.
        figures: Figures to draw.
        paragraphs: Report text (HTML-safe plain text).
        headline_tables: How many of the leading tables are headlines (``softgrasp run``
            prints them; the report shows every table).
    """

    experiment: ExperimentKind
    summary: Mapping[str, Any] = field(default_factory=dict)
    parameters: Mapping[str, Any] = field(default_factory=dict)
    tables: Sequence[tuple[str, Sequence[Mapping[str, Any]]]] = ()
    figures: Sequence[FigureSpec] = ()
    paragraphs: Sequence[str] = ()
    headline_tables: int = 1

    def __post_init__(self) -> None:
        object.__setattr__(self, "experiment", ExperimentKind(self.experiment))

    def to_json(self) -> str:
        """Strict JSON text: a NaN or infinite number is written as null."""
        from softgrasp.experiments.columns import strict

        return json.dumps(strict(_plain(asdict(self))), indent=1, allow_nan=False)

    @classmethod
    def from_json(cls, text: str) -> Analysis:
        data = json.loads(text)
        data["tables"] = tuple((caption, rows) for caption, rows in data["tables"])
        data["figures"] = tuple(FigureSpec(**f) for f in data["figures"])
        return cls(**data)


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    return value


def load_analysis(run_dir: str | os.PathLike) -> Analysis:
    """The ``analysis.json`` of a run.

    Raises:
        RunDirectoryError: missing or damaged (with the command that rebuilds it).
    """
    path = Path(run_dir) / "analysis.json"
    rebuild = f"rebuild it with `softgrasp report {Path(run_dir)} --reanalyse`"
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as error:
        raise RunDirectoryError(f"{path}: no analysis of this run; {rebuild}") from error
    except (OSError, UnicodeDecodeError) as error:
        raise RunDirectoryError(f"{path}: cannot be read ({error}); {rebuild}") from error
    try:
        return Analysis.from_json(text)
    except (ValueError, KeyError, TypeError, AttributeError) as error:
        raise RunDirectoryError(f"{path}: damaged ({type(error).__name__}: {error}); "
                                f"{rebuild}") from error


def ok_rows(rows: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    """Rows whose status is :attr:`TaskStatus.OK` (a row without a status counts as ok)."""
    return [r for r in rows if r.get("status", TaskStatus.OK) == TaskStatus.OK]


def group_by(rows: Sequence[Mapping[str, Any]], key: str) -> dict[Any, list[Mapping[str, Any]]]:
    """Rows grouped by a column, groups in first-seen order."""
    groups: dict[Any, list[Mapping[str, Any]]] = {}
    for row in rows:
        groups.setdefault(row.get(key), []).append(row)
    return groups

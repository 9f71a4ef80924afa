"""Tidy result tables: rows (dicts with unit-suffixed column names) to CSV, in parts if large."""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from softgrasp._files import write_text_atomic
from softgrasp.errors import RunDirectoryError


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else repr(value)
    if isinstance(value, (list, tuple)):
        return " ".join(_cell(v) for v in value)
    return str(value)


def columns_of(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    """Union of the rows' keys, in first-seen order."""
    names: dict[str, None] = {}
    for row in rows:
        names.update(dict.fromkeys(row))
    return list(names)


def write_csv(path: str | os.PathLike, rows: Sequence[Mapping[str, Any]],
              columns: Sequence[str] | None = None) -> Path:
    """Write rows to ``path`` atomically; list values become space-separated cells."""
    path = Path(path)
    columns = list(columns) if columns is not None else columns_of(rows)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow([_cell(row.get(name)) for name in columns])
    return write_text_atomic(path, buffer.getvalue())


def write_csv_parts(folder: str | os.PathLike, rows: Sequence[Mapping[str, Any]], *,
                    rows_per_part: int = 10_000) -> list[Path]:
    """Write rows as ``part-00000.csv``, ``part-00001.csv``, ... with identical headers."""
    columns = columns_of(rows)
    parts = []
    for number, start in enumerate(range(0, max(len(rows), 1), rows_per_part)):
        parts.append(write_csv(Path(folder) / f"part-{number:05d}.csv",
                               rows[start:start + rows_per_part], columns))
    return parts


def read_csv(path_or_folder: str | os.PathLike) -> list[dict[str, str]]:
    """Read one CSV file, or every ``part-*.csv`` in a folder as one table (strings).

    Raises:
        RunDirectoryError: a missing or unreadable file, no header line (an empty file), or a
            row with more or fewer cells than the header (a file cut short).
    """
    path = Path(path_or_folder)
    files = sorted(path.glob("part-*.csv")) if path.is_dir() else [path]
    rows: list[dict[str, str]] = []
    for file in files:
        rows.extend(_read_one(file))
    return rows


def _read_one(file: Path) -> list[dict[str, str]]:
    fix = "rebuild it from the task results with `softgrasp report RUN_DIR --partial`"
    try:
        with open(file, newline="", encoding="utf-8") as stream:
            reader = csv.DictReader(stream)
            if reader.fieldnames is None:
                raise RunDirectoryError(f"{file}: empty table (no header line); {fix}")
            rows = []
            for row in reader:
                if None in row or None in row.values():
                    raise RunDirectoryError(
                        f"{file}:{reader.line_num}: {len(row) - (None in row)} cells where "
                        f"the header has {len(reader.fieldnames)} (the file is cut short or "
                        f"damaged); {fix}")
                rows.append(row)
            return rows
    except FileNotFoundError as error:
        raise RunDirectoryError(f"{file}: no such table") from error
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        raise RunDirectoryError(f"{file}: cannot be read ({error}); {fix}") from error

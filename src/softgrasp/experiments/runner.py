"""Resumable, parallel execution of independent grasp tasks with atomic per-task results.

A run directory holds one JSON file per finished task under ``tasks/``. A task whose file exists
is skipped on restart, so a killed run resumes without losing or repeating work. Each file is
written to a temporary name and renamed, so a crash never leaves a half-written result; the
temporary names are skipped by :func:`load_results`. Pool workers exit when their parent dies
(:func:`softgrasp._process.die_with_parent`), so a killed run leaves no process behind.
Errors softgrasp raises on purpose (:class:`~softgrasp.errors.SoftGraspError`, e.g. a diverged
solver) are recorded as the task's ``status`` and the run goes on; anything else is a bug and
stops the run.
"""

from __future__ import annotations

import json
import logging
import os
import time
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Any, Generic, TypeVar

from softgrasp._files import is_temporary, write_text_atomic
from softgrasp._process import die_with_parent
from softgrasp.errors import (
    InvalidConfigError,
    RunDirectoryError,
    SoftGraspError,
    SolverDivergedError,
)

logger = logging.getLogger(__name__)


class TaskStatus(StrEnum):
    """How a task ended: the ``status`` of its result row (the strings in ``results.csv``)."""

    OK = "ok"
    DIVERGED = "diverged"  # the solver found no equilibrium (SolverDivergedError)
    ERROR = "error"        # another softgrasp error (bad grasp, bad input); see the message


PayloadT = TypeVar("PayloadT")


@dataclass(frozen=True)
class Task(Generic[PayloadT]):
    """One unit of work.

    Attributes:
        task_id: Stable, file-name-safe identifier (e.g. ``"tall_cylinder-g007"``).
        payload: The arguments of the evaluate function, e.g. a
            :class:`~softgrasp.experiments.payload.GraspPayload`; picklable (worker processes,
            Ray). The runner never reads it.
    """

    task_id: str
    payload: PayloadT

    def __post_init__(self) -> None:
        if not self.task_id or any(c in self.task_id for c in "/\\\0") or self.task_id[0] == ".":
            raise InvalidConfigError(f"task id {self.task_id!r} is not a safe file name")


def write_json_atomic(path: Path, data: Any) -> None:
    """Write ``data`` as JSON to ``path`` via a temporary file in the same folder and a rename."""
    write_text_atomic(path, json.dumps(data, indent=1, sort_keys=True, allow_nan=True))


Evaluate = Callable[[Task[Any]], Mapping[str, Any]]
"""A task's evaluation: ``Task -> row`` (a JSON-serialisable mapping); picklable (module level)
for worker processes."""


def _run_one(evaluate: Evaluate, task: Task[Any]) -> dict[str, Any]:
    """Evaluate one task, turning deliberate softgrasp errors into a recorded status."""
    start = time.perf_counter()
    try:
        row = dict(evaluate(task))
        row.setdefault("status", TaskStatus.OK)
        row.setdefault("message", "")
    except SolverDivergedError as error:
        row = {"status": TaskStatus.DIVERGED, "message": str(error)}
    except SoftGraspError as error:
        row = {"status": TaskStatus.ERROR, "message": f"{type(error).__name__}: {error}"}
    row["task_id"] = task.task_id
    row["wall_time_s"] = time.perf_counter() - start
    return row


def task_path(run_dir: Path, task_id: str) -> Path:
    """Where the result of ``task_id`` is stored."""
    return Path(run_dir) / "tasks" / f"{task_id}.json"


def load_results(run_dir: str | os.PathLike, task_ids: Iterable[str] | None = None
                 ) -> list[dict[str, Any]]:
    """The finished task results of a run: all, sorted by task id, or those of ``task_ids``
    that have finished, in that order."""
    folder = Path(run_dir) / "tasks"
    if folder.exists() and not folder.is_dir():
        raise RunDirectoryError(f"{folder} is a file, not a folder: {Path(run_dir)} is damaged "
                                f"or not a softgrasp run directory; move the file away")
    rows = [_read_task(p) for p in sorted(folder.glob("*.json"))
            if not is_temporary(p) and not p.name.startswith(".")]
    if task_ids is None:
        return rows
    by_id = {row["task_id"]: row for row in rows}
    return [by_id[i] for i in task_ids if i in by_id]


def _read_task(path: Path) -> dict[str, Any]:
    """One task result; a damaged file is an error that says how to re-run that task."""
    fix = f"delete {path} to run that grasp again"
    try:
        row = json.loads(path.read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError) as error:
        raise RunDirectoryError(f"{path}: damaged task result (not valid JSON: {error}); "
                                f"{fix}") from error
    except OSError as error:
        raise RunDirectoryError(f"{path}: cannot be read ({error.strerror or error}); {fix}") \
            from error
    if not isinstance(row, dict) or row.get("task_id") != path.stem:
        raise RunDirectoryError(f"{path}: damaged task result (no task_id {path.stem!r}); "
                                f"{fix}")
    return row


def run_tasks(tasks: Iterable[Task[Any]], evaluate: Evaluate,
              run_dir: str | os.PathLike, *, workers: int = 1, progress: bool = True,
              description: str = "grasps") -> list[dict[str, Any]]:
    """Evaluate every unfinished task, in parallel over ``workers`` processes.

    Args:
        tasks: The tasks; ids must be unique.
        evaluate: A picklable (module-level) function ``Task -> row``, where row is a
            JSON-serialisable mapping. It may raise :class:`SoftGraspError` to mark a failure.
        run_dir: The run directory; results go to ``run_dir/tasks/<task_id>.json``.
        workers: Worker processes; 1 runs in this process (no pickling, easy debugging).
        progress: Show a tqdm progress bar with the estimated time left (on stderr).
        description: Label of the progress bar.

    Returns:
        The rows of all tasks (finished earlier or now), in task order.
    """
    tasks = list(tasks)
    ids = [t.task_id for t in tasks]
    if len(set(ids)) != len(ids):
        raise InvalidConfigError("task ids must be unique")
    if workers < 1:
        raise InvalidConfigError(f"workers must be >= 1, got {workers}")
    run_dir = Path(run_dir)
    todo = [t for t in tasks if not task_path(run_dir, t.task_id).exists()]
    logger.info("%d of %d tasks already done in %s", len(tasks) - len(todo), len(tasks), run_dir)
    from tqdm.auto import tqdm

    bar = tqdm(total=len(tasks), initial=len(tasks) - len(todo), desc=description, unit="task",
               disable=not progress, smoothing=0.1)

    def finish(row: dict[str, Any]) -> None:
        write_json_atomic(task_path(run_dir, row["task_id"]), row)
        bar.set_postfix_str(f"{row['task_id']}: {row['status']}", refresh=False)
        bar.update(1)

    try:
        if workers == 1:
            for task in todo:
                finish(_run_one(evaluate, task))
        else:
            with ProcessPoolExecutor(max_workers=workers, initializer=die_with_parent,
                                     initargs=(os.getpid(),)) as pool:
                pending: set[Future] = {pool.submit(_run_one, evaluate, t) for t in todo}
                while pending:
                    done, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for future in done:
                        finish(future.result())
    finally:
        bar.close()
    return load_results(run_dir, ids)

"""The typed payload of a grasp task and the run directory's task list (``tasks.json``).

A :class:`GraspPayload` is everything one grasp evaluation needs (the object, the pose, the
configuration sections that decide what it computes); the experiments build one per grasp
(:func:`softgrasp.experiments.evaluate.grasp_payload`) and
:func:`~softgrasp.experiments.evaluate.evaluate_grasp` reads it. Its JSON form is the flat
record ``tasks.json`` has always held, one per task::

    {"task_id": "box-g000", "source": "box", "object": "box", "resolution": "coarse",
     "grasp_index": 0, "pose": [px, py, pz, qw, qx, qy, qz], "sampler_seed": 2968811710,
     "material": {...}, "squeeze": {...}, "metrics": {...}, "shake": {...},
     "trajectory_path": "runs/box/trajectories/box-g000.h5"}

so run directories written before the payload was typed still load (``tests/experiments``
reads the committed ``docs/results/*/tasks.json``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from softgrasp.errors import InvalidConfigError, RunDirectoryError
from softgrasp.experiments.config import (
    MaterialConfig,
    MetricsConfig,
    ShakeConfig,
    SqueezeConfig,
    build_section,
)
from softgrasp.experiments.runner import Task, write_json_atomic
from softgrasp.objects.catalogue import Resolution

POSE_SIZE = 7
"""A DefGraspSim pose: position [m] and unit quaternion (w, x, y, z)."""

TASK_LIST = "tasks.json"
"""The run directory's list of every task with its payload (written before any grasp runs)."""


@dataclass(frozen=True)
class GraspPayload:
    """The arguments of one grasp evaluation.

    Attributes:
        source: Built-in object name or tet mesh path.
        object: The object's name in the tables.
        resolution: Mesh resolution of a built-in object.
        grasp_index: Index of the grasp among the object's candidates (>= 0).
        pose: DefGraspSim pose [px, py, pz, qw, qx, qy, qz] (position [m], quaternion), (7,).
        sampler_seed: Seed the candidates were sampled with (-1: read from a grasp file).
        material: The object's material.
        squeeze: The squeeze protocol (target force and steps, or explicit force levels).
        metrics: The metric options.
        shake: The shake ground truth (``enabled`` false: squeeze only).
        trajectory_path: Where the evaluation saves the trajectory ("" = not saved).
        settle_cache: The run's folder of settled objects ("" = settle in memory only).

    Raises:
        InvalidConfigError: a value of the wrong type or out of range (the message names it).
    """

    source: str
    object: str
    resolution: Resolution
    grasp_index: int
    pose: tuple[float, ...]
    sampler_seed: int
    material: MaterialConfig
    squeeze: SqueezeConfig
    metrics: MetricsConfig
    shake: ShakeConfig
    trajectory_path: str = ""
    settle_cache: str = ""

    def __post_init__(self) -> None:
        for name in ("source", "object", "trajectory_path", "settle_cache"):
            if not isinstance(getattr(self, name), str):
                raise InvalidConfigError(f"grasp payload: {name} must be a string, got "
                                         f"{getattr(self, name)!r}")
        if self.resolution not in Resolution._value2member_map_:
            raise InvalidConfigError(f"grasp payload: resolution must be one of "
                                     f"{', '.join(r.value for r in Resolution)}, got "
                                     f"{self.resolution!r}")
        object.__setattr__(self, "resolution", Resolution(self.resolution))
        for name, low in (("grasp_index", 0), ("sampler_seed", -1)):
            value = getattr(self, name)
            if not (isinstance(value, int) and not isinstance(value, bool) and value >= low):
                raise InvalidConfigError(f"grasp payload: {name} must be an integer >= {low}, "
                                         f"got {value!r}")
        try:
            pose = tuple(float(v) for v in self.pose)
        except (TypeError, ValueError):
            pose = ()
        if len(pose) != POSE_SIZE or not all(math.isfinite(v) for v in pose):
            raise InvalidConfigError(f"grasp payload: pose must be {POSE_SIZE} finite numbers "
                                     f"[px, py, pz, qw, qx, qy, qz], got {self.pose!r}")
        object.__setattr__(self, "pose", pose)
        for name, kind in SECTIONS.items():
            if not isinstance(getattr(self, name), kind):
                raise InvalidConfigError(f"grasp payload: {name} must be a {kind.__name__}, "
                                         f"got {getattr(self, name)!r}")

    def to_json(self) -> dict[str, Any]:
        """The JSON record (plain values; the sections as tables)."""
        data = dataclasses.asdict(self)
        data["pose"] = list(self.pose)
        data["squeeze"]["force_levels"] = list(self.squeeze.force_levels)
        return json.loads(json.dumps(data))  # enums to their strings, tuples to lists

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> GraspPayload:
        """The payload of a JSON record (:meth:`to_json`; unknown keys are refused).

        Raises:
            InvalidConfigError: a missing or unknown key, or a bad value (named).
        """
        if not isinstance(data, Mapping):
            raise InvalidConfigError(f"grasp payload must be a JSON object, got {data!r}")
        names = [f.name for f in dataclasses.fields(cls)]
        required = [f.name for f in dataclasses.fields(cls)
                    if f.default is dataclasses.MISSING]
        unknown = sorted(set(data) - set(names))
        missing = [name for name in required if name not in data]
        if unknown or missing:
            raise InvalidConfigError(
                "grasp payload: " + "; ".join(
                    ([f"unknown key(s) {unknown}"] if unknown else [])
                    + ([f"missing key(s) {missing}"] if missing else [])))
        values = dict(data)
        for name, kind in SECTIONS.items():
            values[name] = build_section(kind, values[name], name)
        return cls(**values)


SECTIONS: Mapping[str, type] = {"material": MaterialConfig, "squeeze": SqueezeConfig,
                                "metrics": MetricsConfig, "shake": ShakeConfig}
"""The configuration sections a payload carries (what a grasp task computes)."""


def task_record(task: Task[GraspPayload]) -> dict[str, Any]:
    """One entry of ``tasks.json``: the task id beside the payload's JSON record."""
    return {"task_id": task.task_id, **task.payload.to_json()}


def task_from_record(record: Mapping[str, Any]) -> Task[GraspPayload]:
    """The task of one ``tasks.json`` entry.

    Raises:
        InvalidConfigError: no task id, or a bad payload.
    """
    if not isinstance(record, Mapping) or not isinstance(record.get("task_id"), str):
        raise InvalidConfigError(f"task record without a task_id: {str(record)[:80]}")
    payload = {k: v for k, v in record.items() if k != "task_id"}
    return Task(record["task_id"], GraspPayload.from_json(payload))


def write_task_list(run_dir: str | os.PathLike, tasks: Sequence[Task[GraspPayload]]) -> Path:
    """Write ``run_dir/tasks.json`` (atomically); returns its path."""
    path = Path(run_dir) / TASK_LIST
    write_json_atomic(path, [task_record(t) for t in tasks])
    return path


def read_task_list(run_dir: str | os.PathLike) -> list[Task[GraspPayload]]:
    """The tasks of a run directory, from its ``tasks.json``.

    Raises:
        RunDirectoryError: no ``tasks.json``, or a damaged one (names the entry and the fix).
    """
    path = Path(run_dir) / TASK_LIST
    fix = "rerun `softgrasp run` with the run's configuration to rewrite it"
    try:
        records = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as error:
        raise RunDirectoryError(f"{Path(run_dir)} is not a run directory (no {TASK_LIST}); "
                                f"start one with `softgrasp run`") from error
    except (OSError, ValueError, UnicodeDecodeError) as error:
        raise RunDirectoryError(f"{path}: the run's task list is damaged ({error}); {fix}") \
            from error
    if not isinstance(records, list):
        raise RunDirectoryError(f"{path}: is damaged (not a list of tasks with task_id); {fix}")
    tasks = []
    for index, record in enumerate(records):
        try:
            tasks.append(task_from_record(record))
        except InvalidConfigError as error:
            raise RunDirectoryError(f"{path}: entry {index} is damaged ({error}); {fix}") \
                from error
    return tasks

"""Ground-truth result files: :class:`~softgrasp.ground_truth.ShakeResult` as JSON.

The format (``"format": "softgrasp.shake"``) is one JSON object: ``kind`` ("linear" or
"angular"), ``directions`` (k x 3, object frame), ``failure_levels`` (k), ``statuses`` (k;
"censored" for a direction that held at the cap, written "held" before censoring was
recorded), ``iterations`` (k), ``max_level``, ``resolution``, ``pickup`` (the
:class:`~softgrasp.ground_truth.PickupResult` fields), ``cpu_time_s``, ``criterion``
("slip-onset" or "contact-loss"), ``relative_resolution``, ``levels`` (k), ``lag_unconverged``
(k), ``failure_modes`` (k) and, for readers that do not compute them, ``mean_level`` and
``mean_censored``. The fields from ``criterion`` on are optional when reading (files written
before them load with their defaults). Files are written atomically.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import numpy as np

from softgrasp._files import write_text_atomic
from softgrasp.errors import TrajectoryFormatError
from softgrasp.ground_truth import PickupResult, ShakeResult

__all__ = ["SHAKE_FILE_FORMAT", "read_shake_result", "write_shake_result"]

SHAKE_FILE_FORMAT = "softgrasp.shake"
"""The ``format`` tag of a shake result file."""


def write_shake_result(path: str | os.PathLike, result: ShakeResult) -> Path:
    """Write ``result`` as JSON to ``path`` (atomically) and return the path;
    :func:`read_shake_result` reads it back."""
    pickup = dataclasses.asdict(result.pickup)
    pickup["reason"] = str(result.pickup.reason)
    data = {
        "format": SHAKE_FILE_FORMAT,
        "kind": str(result.kind),
        "directions": result.directions.tolist(),
        "failure_levels": result.failure_accelerations.tolist(),
        "statuses": [str(s) for s in result.statuses],
        "iterations": result.iterations.tolist(),
        "max_level": result.max_acceleration,
        "resolution": result.resolution,
        "pickup": pickup,
        "cpu_time_s": result.cpu_time_s,
        "criterion": str(result.criterion),
        "relative_resolution": result.relative_resolution,
        "levels": np.asarray(result.levels).tolist(),
        "lag_unconverged": np.asarray(result.lag_unconverged).tolist(),
        "failure_modes": [str(m) for m in result.failure_modes or ()],
        "mean_level": result.mean,
        "mean_censored": result.mean_censored,
    }
    return write_text_atomic(path, json.dumps(data, indent=1))


def read_shake_result(path: str | os.PathLike) -> ShakeResult:
    """Read a result written by :func:`write_shake_result`.

    Raises:
        TrajectoryFormatError: if the file is missing, not JSON, not a shake result, or
            incomplete (the message names the file and the problem).
    """
    try:
        data = json.loads(Path(path).read_text())
        if not isinstance(data, dict) or data.get("format") != SHAKE_FILE_FORMAT:
            found = data.get("format") if isinstance(data, dict) else type(data).__name__
            raise ValueError(f"format is {found!r}, expected {SHAKE_FILE_FORMAT!r}")
        pickup = dict(data["pickup"])
        pickup["contact_counts"] = tuple(pickup["contact_counts"])
        modes = data.get("failure_modes")
        return ShakeResult(np.array(data["directions"], dtype=float),
                           np.array(data["failure_levels"], dtype=float),
                           tuple(data["statuses"]), np.array(data["iterations"], dtype=np.int64),
                           float(data["max_level"]), float(data["resolution"]),
                           PickupResult(**pickup), float(data["cpu_time_s"]), data["kind"],
                           criterion=data.get("criterion", "slip-onset"),
                           relative_resolution=float(data.get("relative_resolution", 0.0)),
                           levels=data.get("levels"),
                           lag_unconverged=data.get("lag_unconverged"),
                           failure_modes=None if modes is None else tuple(modes))
    except (OSError, ValueError, KeyError, TypeError) as error:  # our errors are ValueErrors
        raise TrajectoryFormatError(f"cannot read a shake result from {path}: {error}"
                                    ) from error

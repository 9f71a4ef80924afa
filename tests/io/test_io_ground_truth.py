"""Shake result files: round trip, the on-disk layout, and damaged files."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from softgrasp.errors import InvalidInputError, TrajectoryFormatError
from softgrasp.geometry.directions import gravity_directions
from softgrasp.ground_truth import (
    FailureMode,
    PickupReason,
    PickupResult,
    ShakeCriterion,
    ShakeKind,
    ShakeResult,
    ShakeStatus,
)
from softgrasp.io.ground_truth import SHAKE_FILE_FORMAT, read_shake_result, write_shake_result


def example() -> ShakeResult:
    return ShakeResult(gravity_directions(16), np.linspace(0, 50, 16), ("failed",) * 15
                       + ("censored",), np.arange(16), 50.0, 0.5,
                       PickupResult(True, "ok", 3e-4, (5, 6), 7), 12.5,
                       criterion="contact-loss", relative_resolution=0.01,
                       levels=np.full(16, 9), lag_unconverged=np.arange(16) % 2,
                       failure_modes=("no_equilibrium",) * 14 + ("slid_out", ""))


def test_shake_result_round_trip(tmp_path):
    result = example()
    path = write_shake_result(tmp_path / "g.shake.json", result)
    back = read_shake_result(path)
    np.testing.assert_array_equal(back.failure_accelerations, result.failure_accelerations)
    assert back.statuses == result.statuses and back.pickup == result.pickup
    assert back.mean == pytest.approx(25.0) and back.minimum == 0.0
    assert back.criterion is ShakeCriterion.CONTACT_LOSS and back.relative_resolution == 0.01
    np.testing.assert_array_equal(back.levels, np.full(16, 9))
    np.testing.assert_array_equal(back.lag_unconverged, np.arange(16) % 2)
    assert back.failure_modes[-2:] == (FailureMode.SLID_OUT, FailureMode.NONE)
    np.testing.assert_array_equal(back.censored, [False] * 15 + [True])
    row = back.as_dict()
    assert row["failure_accel_15_m_s2"] == 50.0 and row["shake_status_15"] == "censored"
    assert row["shake_censored_count"] == 1 and row["linear_instability_censored"] is True
    assert row["shake_criterion"] == "contact-loss" and row["shake_lag_unconverged"] == 8
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(TrajectoryFormatError, match="bad.json"):
        read_shake_result(tmp_path / "bad.json")


def test_the_file_holds_plain_strings_and_the_mean(tmp_path):
    result = dataclasses.replace(example(), kind=ShakeKind.ANGULAR)
    data = json.loads(write_shake_result(tmp_path / "t.json", result).read_text())
    assert data["format"] == SHAKE_FILE_FORMAT and data["kind"] == "angular"
    assert data["statuses"][-1] == "censored" and data["pickup"]["reason"] == "ok"
    assert data["mean_level"] == pytest.approx(25.0) and data["mean_censored"] is True
    back = read_shake_result(tmp_path / "t.json")
    assert back.kind is ShakeKind.ANGULAR and back.statuses[0] is ShakeStatus.FAILED
    assert back.pickup.reason is PickupReason.OK
    assert "angular_instability_rad_s2" in back.as_dict()


@pytest.mark.parametrize("damage", [
    lambda d: d.update(statuses=["held"] * 15 + ["wobbly"]),
    lambda d: d.update(criterion="sideways"),
    lambda d: d.update(levels=[1, 2]),
    lambda d: d.update(failure_modes=["slipped"] * 16),
    lambda d: d.update(failure_levels=[1.0, 2.0]),
    lambda d: d.pop("pickup"),
    lambda d: d.update(kind="sideways"),
    lambda d: d["pickup"].update(reason="maybe"),
])
def test_damaged_files_are_format_errors_naming_the_file(tmp_path, damage):
    path = write_shake_result(tmp_path / "g.shake.json", example())
    data = json.loads(path.read_text())
    damage(data)
    path.write_text(json.dumps(data))
    with pytest.raises(TrajectoryFormatError, match="g.shake.json"):
        read_shake_result(path)


def test_results_check_their_shapes():
    with pytest.raises(InvalidInputError, match="per direction"):
        ShakeResult(gravity_directions(16), np.zeros(3), ("failed",) * 3, np.zeros(3), 50.0,
                    0.5, PickupResult(True, "ok", 0.0, (1, 1), 0), 1.0)
    assert ShakeStatus.CENSORED == "censored" and {ShakeStatus.NO_GRASP} == {"no_grasp"}


def test_files_written_before_censoring_and_the_criteria_still_load(tmp_path):
    # The layout of PR-era files: "held" for a direction that held at the cap, no criterion,
    # relative resolution, level counts, lag counts or failure modes.
    data = {"format": SHAKE_FILE_FORMAT, "kind": "linear",
            "directions": gravity_directions(16).tolist(),
            "failure_levels": [10.0] * 15 + [50.0], "statuses": ["failed"] * 15 + ["held"],
            "iterations": [100] * 16, "max_level": 50.0, "resolution": 0.5,
            "pickup": {"success": True, "reason": "ok", "sag": 1e-4, "contact_counts": [4, 5],
                       "iterations": 6, "message": ""}, "cpu_time_s": 30.0, "mean_level": 12.5}
    path = tmp_path / "old.shake.json"
    path.write_text(json.dumps(data))
    back = read_shake_result(path)
    assert back.statuses[-1] is ShakeStatus.CENSORED and back.mean_censored
    assert back.criterion is ShakeCriterion.SLIP_ONSET and back.relative_resolution == 0.0
    np.testing.assert_array_equal(back.levels, np.zeros(16))
    assert back.failure_modes == (FailureMode.NONE,) * 16

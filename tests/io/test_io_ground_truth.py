"""Shake result files: round trip, the on-disk layout, and damaged files."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from softgrasp.errors import InvalidInputError, TrajectoryFormatError
from softgrasp.geometry.directions import gravity_directions
from softgrasp.ground_truth import PickupReason, PickupResult, ShakeKind, ShakeResult, ShakeStatus
from softgrasp.io.ground_truth import SHAKE_FILE_FORMAT, read_shake_result, write_shake_result


def example() -> ShakeResult:
    return ShakeResult(gravity_directions(16), np.linspace(0, 50, 16), ("failed",) * 15
                       + ("held",), np.arange(16), 50.0, 0.5,
                       PickupResult(True, "ok", 3e-4, (5, 6), 7), 12.5)


def test_shake_result_round_trip(tmp_path):
    result = example()
    path = write_shake_result(tmp_path / "g.shake.json", result)
    back = read_shake_result(path)
    np.testing.assert_array_equal(back.failure_accelerations, result.failure_accelerations)
    assert back.statuses == result.statuses and back.pickup == result.pickup
    assert back.mean == pytest.approx(25.0) and back.minimum == 0.0
    row = back.as_dict()
    assert row["failure_accel_15_m_s2"] == 50.0 and row["shake_status_15"] == "held"
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(TrajectoryFormatError, match="bad.json"):
        read_shake_result(tmp_path / "bad.json")


def test_the_file_holds_plain_strings_and_the_mean(tmp_path):
    result = dataclasses.replace(example(), kind=ShakeKind.ANGULAR)
    data = json.loads(write_shake_result(tmp_path / "t.json", result).read_text())
    assert data["format"] == SHAKE_FILE_FORMAT and data["kind"] == "angular"
    assert data["statuses"][-1] == "held" and data["pickup"]["reason"] == "ok"
    assert data["mean_level"] == pytest.approx(25.0)
    back = read_shake_result(tmp_path / "t.json")
    assert back.kind is ShakeKind.ANGULAR and back.statuses[0] is ShakeStatus.FAILED
    assert back.pickup.reason is PickupReason.OK
    assert "angular_instability_rad_s2" in back.as_dict()


@pytest.mark.parametrize("damage", [
    lambda d: d.update(statuses=["held"] * 15 + ["wobbly"]),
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
    assert ShakeStatus.HELD == "held" and {ShakeStatus.NO_GRASP} == {"no_grasp"}

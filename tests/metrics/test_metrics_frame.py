"""frame_metrics / trajectory_metrics / metrics_at_force and the layering rule."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import warnings

import numpy as np
import pytest
from _metric_cases import as_b3, patch_frame

from softgrasp.contacts import ContactFrame, Trajectory
from softgrasp.errors import ContactDataWarning, InvalidInputError
from softgrasp.metrics import (
    B1_FIELDS,
    INCLUDE_B3_DEFAULT,
    FrameMetrics,
    HullStatus,
    frame_metrics,
    gravity_quality,
    hull_metrics,
    metrics_at_force,
    trajectory_metrics,
)
from softgrasp.wrench import DEFAULT_BUDGET, frame_wrench_space

L = 0.05


def test_frame_metrics_matches_the_building_blocks():
    frame = patch_frame(14, seed=7)
    metrics = frame_metrics(frame, torque_scale=L, include_b3=True)
    space, _ = frame_wrench_space(frame, torque_scale=L, budget="B1")
    hull = hull_metrics(space.wrenches)
    q = gravity_quality(space, com=frame.object_com, mass=frame.object_mass)
    b3 = gravity_quality(as_b3(space), com=frame.object_com, mass=frame.object_mass)
    assert isinstance(metrics, FrameMetrics) and metrics.budget == DEFAULT_BUDGET == "BF"
    assert metrics.hull_status is HullStatus.FORCE_CLOSURE and metrics.force_closure
    assert metrics.epsilon_b1 == hull.epsilon and metrics.volume_b1 == hull.volume
    assert (metrics.q_sec_b1, metrics.q_dir_b1) == (q.q_sec, q.q_dir)
    assert (metrics.q_sec_b1_uncapped, metrics.q_dir_b1_uncapped) == (q.q_sec_uncapped,
                                                                      q.q_dir_uncapped)
    assert metrics.q_sec_b3 == b3.q_sec and metrics.q_dir_b3_uncapped == b3.q_dir_uncapped
    assert metrics.contact_count == 14 and metrics.finger_count == 2
    assert metrics.gravity_method == "hull" and metrics.flags == ()
    assert metrics.q_sec_uncapped <= metrics.q_proj_uncapped


def test_default_budget_equals_its_building_blocks():
    frame = patch_frame(14, seed=7)
    metrics = frame_metrics(frame, torque_scale=L)
    space, _ = frame_wrench_space(frame, torque_scale=L)
    assert space.budget == "BF"
    hull = hull_metrics(space.wrenches)
    q = gravity_quality(space, com=frame.object_com, mass=frame.object_mass)
    assert (metrics.epsilon, metrics.volume) == (hull.epsilon, hull.volume)
    assert (metrics.q_sec_uncapped, metrics.q_dir) == (q.q_sec_uncapped, q.q_dir)
    np.testing.assert_array_equal(metrics.radial_loads, q.radial_loads)


def test_bn_reused_from_b1_equals_its_own_hull():
    """BN's values come from B1's hull times n; building BN's own GWS gives the same."""
    for seed, count in ((7, 14), (2, 9), (4, 40)):
        frame = patch_frame(count, seed=seed)
        metrics = frame_metrics(frame, torque_scale=L, budget="BN")
        space, prepared = frame_wrench_space(frame, torque_scale=L, budget="BN")
        hull = hull_metrics(space.wrenches)
        q = gravity_quality(space, com=frame.object_com, mass=frame.object_mass)
        assert metrics.epsilon == pytest.approx(hull.epsilon, rel=1e-12)
        assert metrics.volume == pytest.approx(hull.volume, rel=1e-12)
        for name in ("q_sec", "q_dir", "q_sec_uncapped", "q_dir_uncapped"):
            assert getattr(metrics, name) == pytest.approx(getattr(q, name), rel=1e-12)
        np.testing.assert_allclose(metrics.radial_loads, q.radial_loads, rtol=1e-12)
        n = prepared.contact_count
        assert metrics.q_sec_uncapped == pytest.approx(n * metrics.q_sec_b1_uncapped, rel=1e-15)
        assert metrics.epsilon == pytest.approx(n * metrics.epsilon_b1, rel=1e-15)
        assert metrics.volume == pytest.approx(n**6 * metrics.volume_b1, rel=1e-14)


def test_budget_b1_reproduces_the_paper_fields():
    frame = patch_frame(12, seed=3)
    b1 = frame_metrics(frame, torque_scale=L, budget="B1")
    default = frame_metrics(frame, torque_scale=L)
    assert b1.budget == "B1"
    for name, b1_name in B1_FIELDS.items():
        assert getattr(b1, name) == getattr(b1, b1_name) == getattr(default, b1_name)


def test_b3_is_opt_in_and_nan_when_skipped():
    assert INCLUDE_B3_DEFAULT is False
    metrics = frame_metrics(patch_frame(), torque_scale=L)
    for name in ("q_sec_b3", "q_dir_b3", "q_sec_b3_uncapped", "q_dir_b3_uncapped"):
        assert math.isnan(getattr(metrics, name))


def test_b3_for_other_budgets_uses_measured_forces():
    frame = patch_frame(10, seed=8)
    b1 = frame_metrics(frame, torque_scale=L, budget="B1", include_b3=True)
    b2 = frame_metrics(frame, torque_scale=L, budget="B2", include_b3=True)
    bn = frame_metrics(frame, torque_scale=L, budget="BN", include_b3=True)
    assert b2.q_sec_b3_uncapped == pytest.approx(b1.q_sec_b3_uncapped, rel=1e-12)
    assert bn.q_sec_b3_uncapped == pytest.approx(b1.q_sec_b3_uncapped, rel=1e-12)
    # nesting (docs/metrics.md#budgets): B1 within B3 within B2 and within BN
    assert b1.q_sec_uncapped < b1.q_sec_b3_uncapped < b2.q_sec_uncapped
    assert b1.q_sec_b3_uncapped < bn.q_sec_uncapped
    assert b2.q_sec_b1_uncapped == b1.q_sec_uncapped


def test_budget_b3_alone_is_rejected():
    with pytest.raises(InvalidInputError, match="include_b3"):
        frame_metrics(patch_frame(), torque_scale=L, budget="B3")


def test_as_dict_is_json_plain():
    metrics = frame_metrics(patch_frame(), torque_scale=L)
    row = metrics.as_dict()
    back = json.loads(json.dumps(row))                             # NaN marks "not computed"
    assert back.keys() == row.keys()
    assert all(back[k] == row[k] or (math.isnan(back[k]) and math.isnan(row[k])) for k in row)
    assert row["hull_status"] == "force_closure" and row["force_closure"] is True
    assert row["radial_load_05"] == float(metrics.radial_loads[5])
    assert all(isinstance(v, float | int | bool | str) for v in row.values())


def test_flipped_normals_are_repaired():
    good = patch_frame(10, seed=9)
    normals = good.normals.copy()
    normals[::3] *= -1
    bad = patch_frame(10, seed=9, normals=normals)
    with pytest.warns(ContactDataWarning, match="flipped 4"):
        repaired = frame_metrics(bad, torque_scale=L)
    reference = frame_metrics(good, torque_scale=L)
    assert repaired.flipped_normal_count == 4
    assert repaired.epsilon == pytest.approx(reference.epsilon, rel=1e-12)
    assert repaired.q_sec == pytest.approx(reference.q_sec, rel=1e-12)


def squeeze(steps: int = 6) -> Trajectory:
    frames = [patch_frame(10, seed=11, scale=0.2 * (i + 1), mass=0.5)
              for i in range(steps)]
    frames = [ContactFrame(**{**{k: getattr(f, k) for k in (
        "points", "normals", "normal_forces", "finger_ids", "object_com", "object_mass",
        "grip_force", "closing_axis", "lateral_axis")}, "time": 0.1 * i})
        for i, f in enumerate(frames)]
    return Trajectory(frames=tuple(frames), torque_scale=L)


def test_trajectory_metrics_series_and_columns():
    traj = squeeze()
    series = trajectory_metrics(traj)
    assert len(series) == len(traj) and isinstance(series[0], FrameMetrics)
    q_sec = series.column("q_sec_uncapped")
    assert q_sec.shape == (6,) and np.all(np.diff(q_sec) > 0)     # homogeneous in the force
    np.testing.assert_allclose(q_sec / q_sec[0], np.arange(1, 7), rtol=1e-9)
    assert series.column("hull_status").tolist() == ["force_closure"] * 6
    assert series.column("radial_loads").shape == (6, 16)
    capped = series.column("q_dir")
    assert capped.max() <= 0.5 * 9.81 * (1 + 1e-15)
    with pytest.raises(KeyError, match="nope"):
        series.column("nope")


def test_protocol_helpers_of_the_series():
    traj = squeeze()
    series = trajectory_metrics(traj)
    force = traj.grip_force
    assert series.squeeze_slice() == slice(0, 6)
    assert series.squeeze_slice(force[2]) == slice(0, 3)
    q = series.column("q_sec")
    assert series.value_at_force("q_sec", force[3]) == q[3]
    assert series.value_at_force("q_sec", force[3], window=3) == pytest.approx(q[1:4].mean())
    assert math.isnan(series.value_at_force("q_sec", 1e9))
    one_finger = trajectory_metrics(Trajectory(frames=tuple(
        ContactFrame(time=f.time, points=f.points[:5], normals=f.normals[:5],
                     normal_forces=f.normal_forces[:5], finger_ids=f.finger_ids[:5],
                     object_com=f.object_com, object_mass=f.object_mass)
        for f in traj.frames[:2]), torque_scale=L))
    assert one_finger.squeeze_slice() == slice(0, 0)


def test_metrics_at_force():
    traj = squeeze()
    target = traj.grip_force[3] - 1e-9
    index, metrics = metrics_at_force(traj, target)
    assert index == 3
    assert metrics.q_sec == frame_metrics(traj.frames[3], torque_scale=L).q_sec
    assert metrics_at_force(traj, traj.grip_force.max() * 2) is None


def test_importing_metrics_loads_no_simulator_or_plotting():
    code = ("import sys, softgrasp.metrics; bad = [m for m in sys.modules if m.split('.')[0] in "
            "('ipctk', 'matplotlib') or m.startswith('softgrasp.sim')]; print(bad); "
            "sys.exit(1 if bad else 0)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_no_warning_for_clean_frames():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        frame_metrics(patch_frame(), torque_scale=L)


def test_b1_can_be_skipped_and_bn_always_has_it():
    frame = patch_frame(12, seed=5)
    full = frame_metrics(frame, torque_scale=L)
    lean = frame_metrics(frame, torque_scale=L, include_b1=False)
    assert math.isnan(lean.q_sec_b1) and math.isnan(lean.epsilon_b1)
    assert (lean.q_sec, lean.epsilon, lean.volume) == (full.q_sec, full.epsilon, full.volume)
    bn = frame_metrics(frame, torque_scale=L, budget="BN", include_b1=False)
    assert math.isfinite(bn.q_sec_b1)                       # BN is computed from B1's hull

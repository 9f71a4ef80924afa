"""The budgets (``docs/metrics.md#budgets``): BF's scales, mesh convergence, known answers."""

from __future__ import annotations

import numpy as np
import pytest
from _metric_cases import E_Y, R, patch_frame

from softgrasp.contacts import ContactFrame
from softgrasp.errors import InvalidInputError
from softgrasp.metrics import frame_metrics, gravity_quality, hull_metrics
from softgrasp.wrench import Budget, check_budget, contact_wrenches, finger_scales

L = 0.05


def pad_frame(nodes: int, seed: int = 0, *, jitter: float = 0.25, half: float = 0.01,
              force: float = 5.0, uniform: bool = False) -> ContactFrame:
    """Two square pads (side 2 half at x = +-R) sampled like a mesh: nodes x nodes jittered grid
    points, nodal areas off by up to +-jitter, nodal force = pressure x nodal area, each pad
    pressed with ``force`` [N]. The pressure is a smooth dome off the pad centre (or uniform)."""
    rng = np.random.default_rng(seed)
    grid = ((np.arange(nodes) + 0.5) / nodes * 2 - 1) * half
    y0, z0 = (v.ravel() for v in np.meshgrid(grid, grid))
    spacing = 2 * half / nodes
    points, normals, forces, fingers = [], [], [], []
    for finger, side in enumerate((1.0, -1.0)):
        y = y0 + rng.uniform(-jitter, jitter, y0.size) * spacing
        z = z0 + rng.uniform(-jitter, jitter, z0.size) * spacing
        area = spacing**2 * (1 + rng.uniform(-jitter, jitter, y0.size))
        dome = 1 - (y**2 + (z + 0.3 * half) ** 2) / (2.5 * half**2)
        pressure = np.ones_like(y) if uniform else dome
        nodal = pressure * area
        points.append(np.column_stack([np.full(y.size, side * R), y, z]))
        normals.append(np.tile([-side, 0.0, 0.0], (y.size, 1)))
        forces.append(force * nodal / nodal.sum())
        fingers.append(np.full(y.size, finger, np.int8))
    return ContactFrame(time=0.0, points=np.vstack(points), normals=np.vstack(normals),
                        normal_forces=np.concatenate(forces), finger_ids=np.concatenate(fingers),
                        object_com=np.array([0.0, 0.002, -0.004]), object_mass=0.2,
                        grip_force=force, closing_axis=np.array([-1.0, 0.0, 0.0]),
                        lateral_axis=E_Y)


def test_default_budget_converges_under_refinement_where_b1_scales_like_one_over_n():
    coarse, fine = (frame_metrics(pad_frame(nodes, seed=1), torque_scale=L) for nodes in (6, 13))
    assert (coarse.contact_count, fine.contact_count) == (72, 338)
    for name in ("q_sec_uncapped", "q_dir_uncapped", "epsilon"):
        assert getattr(fine, name) == pytest.approx(getattr(coarse, name), rel=0.05), name
    # The paper's B1 shrinks with the contact count (docs/metrics.md#budgets): Q x n is steady.
    ratio = fine.q_sec_b1_uncapped / coarse.q_sec_b1_uncapped
    assert ratio == pytest.approx(72 / 338, rel=0.15)


def test_uniform_pressure_gives_each_contact_its_fingers_total_force():
    frame = pad_frame(7, uniform=True, jitter=0.0)
    scales = finger_scales(frame.normal_forces, frame.finger_ids)
    np.testing.assert_allclose(scales, 5.0, rtol=1e-12)
    # ... so with equal fingers BF is B2 (s_i = both fingers' total, 10 N) at half the scale.
    bf = frame_metrics(frame, torque_scale=L)
    b2 = frame_metrics(frame, torque_scale=L, budget="B2")
    assert bf.q_sec_uncapped == pytest.approx(b2.q_sec_uncapped / 2, rel=1e-9)
    assert bf.epsilon == pytest.approx(b2.epsilon / 2, rel=1e-9)
    assert bf.volume == pytest.approx(b2.volume / 64, rel=1e-9)


def test_finger_scales_closed_form():
    forces = np.array([1.0, 4.0, 2.0, 9.0, 0.0, 3.0])
    fingers = np.array([0, 0, 0, 1, 1, 1])
    # finger 0: F = 7, n = 3; finger 1: F = 12, n = 3: s_i = sqrt(F n lambda_i)
    expected = np.sqrt(np.array([21.0, 84.0, 42.0, 324.0, 0.0, 108.0]))
    np.testing.assert_allclose(finger_scales(forces, fingers), expected, rtol=1e-14)
    # homogeneous of degree 1; one contact gets its own force; one group without finger ids
    np.testing.assert_allclose(finger_scales(3.7e200 * forces, fingers), 3.7e200 * expected,
                               rtol=1e-13)
    np.testing.assert_allclose(finger_scales([2.5]), [2.5])
    np.testing.assert_allclose(finger_scales(forces), np.sqrt(19.0 * 6 * forces), rtol=1e-14)
    # between the finger's force (B2 per finger) and n_j lambda_i (BN per finger)
    bn = 3 * forces
    total = np.where(fingers == 0, 7.0, 12.0)
    scales = finger_scales(forces, fingers)
    assert np.all(np.minimum(bn, total) <= scales + 1e-12)
    assert np.all(scales <= np.maximum(bn, total) + 1e-12)


def test_finger_scales_are_per_finger():
    frame = patch_frame(12, seed=4)
    together = finger_scales(frame.normal_forces)
    apart = finger_scales(frame.normal_forces, frame.finger_ids)
    for finger in (0, 1):
        mine = frame.finger_ids == finger
        np.testing.assert_allclose(apart[mine], finger_scales(frame.normal_forces[mine]))
    assert not np.allclose(together, apart)


def test_budget_names():
    assert check_budget("BF") is Budget.BF and Budget.B1 == "B1"
    with pytest.raises(InvalidInputError, match="budget must be one of"):
        check_budget("B9")
    with pytest.raises(InvalidInputError, match="finger_ids"):
        contact_wrenches([[0, 0, 0], [0, 1, 0]], [[1.0, 0, 0]] * 2, [1.0, 1.0], torque_scale=L,
                         finger_ids=[0, 1, 1])


def test_nesting_of_the_budgets_on_random_grasps(seed):
    """Q_B1 <= Q_B3 <= Q_BN (an L1 ball of radius n holds the unit L-infinity ball)."""
    frame = patch_frame(10, seed=seed)
    metrics = frame_metrics(frame, torque_scale=L, budget="BN", include_b3=True)
    assert metrics.q_sec_b1_uncapped <= metrics.q_sec_b3_uncapped <= metrics.q_sec_uncapped
    assert metrics.q_dir_b1_uncapped <= metrics.q_dir_b3_uncapped <= metrics.q_dir_uncapped


def test_bf_hull_and_lp_paths_agree():
    frame = patch_frame(9, seed=2)
    space = contact_wrenches(frame.points, frame.normals, frame.normal_forces, torque_scale=L,
                             finger_ids=frame.finger_ids)
    com = np.array([0.0, 0.001, -0.004])
    hull = gravity_quality(space, com=com, mass=0.2, hull=hull_metrics(space.wrenches))
    lp = gravity_quality(space, com=com, mass=0.2, method="lp")
    assert hull.method == "hull" and lp.method == "lp"
    assert lp.q_sec_uncapped == pytest.approx(hull.q_sec_uncapped, rel=1e-7)
    np.testing.assert_allclose(lp.radial_loads, hull.radial_loads, rtol=1e-7)

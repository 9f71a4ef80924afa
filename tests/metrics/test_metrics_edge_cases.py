"""Every row of the edge-case table of ``docs/metrics.md#edge-cases``."""

from __future__ import annotations

import itertools
import math
import warnings

import numpy as np
import pytest
from _metric_cases import antipodal_space, patch_frame
from scipy.spatial import QhullError

import softgrasp.metrics.epsilon as epsilon_module
import softgrasp.metrics.gravity as gravity_module
from softgrasp.contacts import ContactFrame
from softgrasp.errors import ContactDataWarning, InvalidContactsError, InvalidInputError
from softgrasp.metrics import HullStatus, frame_metrics, gravity_quality, hull_metrics
from softgrasp.wrench import WrenchSpace, contact_wrenches

L = 0.05


def frame_from(base: ContactFrame, keep) -> ContactFrame:
    keep = np.asarray(keep)
    return ContactFrame(time=base.time, points=base.points[keep], normals=base.normals[keep],
                        normal_forces=base.normal_forces[keep], finger_ids=base.finger_ids[keep],
                        object_com=base.object_com, object_mass=base.object_mass,
                        closing_axis=base.closing_axis, lateral_axis=base.lateral_axis)


def assert_all_zero(metrics):
    assert (metrics.epsilon, metrics.volume, metrics.force_closure) == (0.0, 0.0, False)
    assert (metrics.q_sec, metrics.q_dir, metrics.q_sec_uncapped, metrics.q_dir_uncapped) == (
        0.0, 0.0, 0.0, 0.0)


def test_no_contacts():
    metrics = frame_metrics(frame_from(patch_frame(), np.zeros(0, dtype=int)), torque_scale=L,
                            include_b3=True)
    assert_all_zero(metrics)
    assert metrics.hull_status is HullStatus.NO_WRENCHES and metrics.contact_count == 0
    assert "no_contacts" in metrics.flags
    assert metrics.q_sec_b3 == 0.0 and metrics.q_dir_b3 == 0.0


def test_all_forces_below_lambda_min_are_dropped_with_a_warning():
    base = patch_frame()
    tiny = ContactFrame(time=0.0, points=base.points, normals=base.normals,
                        normal_forces=np.full(base.contact_count, 1e-10),
                        finger_ids=base.finger_ids, object_com=base.object_com, object_mass=0.2)
    with pytest.warns(ContactDataWarning, match="dropped 12 of 12"):
        metrics = frame_metrics(tiny, torque_scale=L)
    assert_all_zero(metrics)
    assert metrics.dropped_contact_count == 12 and metrics.hull_status is HullStatus.NO_WRENCHES


def test_single_finger_gives_zero_epsilon_and_q_but_a_volume():
    base = patch_frame(16, seed=3)
    metrics = frame_metrics(frame_from(base, base.finger_ids == 0), torque_scale=L)
    assert metrics.finger_count == 1 and "single_finger" in metrics.flags
    assert metrics.epsilon == 0.0 and not metrics.force_closure
    assert metrics.q_sec == 0.0 and metrics.q_dir == 0.0
    assert metrics.volume > 0 and metrics.hull_status is HullStatus.ORIGIN_OUTSIDE


def test_fewer_than_seven_wrenches():
    result = hull_metrics(np.vstack([np.eye(6)[:3], -np.eye(6)[:3]]))
    assert result.status is HullStatus.TOO_FEW_WRENCHES
    assert (result.epsilon, result.volume, result.force_closure) == (0.0, 0.0, False)


def test_rank_deficient_uses_lp_path_and_can_be_positive():
    space = antipodal_space(1.0)
    hull = hull_metrics(space.wrenches)
    q = gravity_quality(space, com=np.zeros(3), mass=1.0, hull=hull)
    assert hull.status is HullStatus.RANK_DEFICIENT and q.method == "lp" and q.q_sec > 0


def test_rank_six_origin_strictly_outside():
    base = patch_frame(16, seed=4)
    shifted = contact_wrenches(base.points, base.normals, base.normal_forces, torque_scale=L,
                               lateral_axis=[0, 1, 0])
    wrenches = shifted.wrenches + [0, 0, 100.0, 0, 0, 0]          # pushes every force upwards
    space = WrenchSpace(wrenches, shifted.owner, shifted.reference_point, L, "B1", 16)
    hull = hull_metrics(space.wrenches)
    assert hull.status is HullStatus.ORIGIN_OUTSIDE and hull.volume > 0 and hull.epsilon == 0
    q = gravity_quality(space, com=base.object_com, mass=1.0, hull=hull)
    assert (q.q_sec, q.q_dir) == (0.0, 0.0) and "origin_outside" in q.flags
    lp = gravity_quality(space, com=base.object_com, mass=1.0, method="lp")
    assert lp.q_sec_uncapped == 0.0 and lp.q_dir_uncapped == pytest.approx(0.0, abs=1e-9)


def cube_space(shift_axis: int) -> WrenchSpace:
    """{-1, 1}^6 shifted by +1 along one axis: the origin lies on the facet w_axis = 0."""
    cube = np.array(list(itertools.product([-1.0, 1.0], repeat=6)))
    cube[:, shift_axis] += 1.0
    return WrenchSpace(cube, np.arange(64), np.zeros(3), 1.0, "B1", 64)


def test_origin_on_boundary_with_an_active_facet_gives_zero():
    space = cube_space(0)                                          # facet normal -e_fx
    hull = hull_metrics(space.wrenches)
    assert hull.status is HullStatus.ORIGIN_ON_BOUNDARY
    assert hull.epsilon == 0 and not hull.force_closure
    assert hull.volume == pytest.approx(64.0, rel=1e-9)
    q = gravity_quality(space, com=np.zeros(3), mass=100.0, hull=hull)
    assert (q.q_sec, q.q_dir) == (0.0, 0.0) and "origin_on_boundary" in q.flags


def test_origin_on_boundary_with_only_vacuous_facets_keeps_the_formula():
    space = cube_space(3)                  # facet normal -e_tau_x; gamma = 0 for c = p
    hull = hull_metrics(space.wrenches)
    assert hull.status is HullStatus.ORIGIN_ON_BOUNDARY
    q = gravity_quality(space, com=np.zeros(3), mass=100.0, hull=hull)
    lp = gravity_quality(space, com=np.zeros(3), mass=100.0, method="lp")
    assert q.method == "hull" and q.q_sec_uncapped == pytest.approx(1.0, rel=1e-12)
    from softgrasp.geometry import gravity_directions
    np.testing.assert_allclose(q.radial_loads, 1 / np.abs(gravity_directions(16)).max(axis=1),
                               rtol=1e-12)
    assert lp.q_sec_uncapped == pytest.approx(1.0, rel=1e-7)
    np.testing.assert_allclose(lp.radial_loads, q.radial_loads, rtol=1e-7)


def test_qhull_error_at_rank_six_retries_with_qj(monkeypatch):
    real = epsilon_module.ConvexHull
    calls = []

    def flaky(points, qhull_options=None):
        calls.append(qhull_options)
        if qhull_options != "QJ":
            raise QhullError("QH6271 simulated precision error")
        return real(points, qhull_options=qhull_options)

    monkeypatch.setattr(epsilon_module, "ConvexHull", flaky)
    frame = patch_frame(8, seed=1)
    metrics = frame_metrics(frame, torque_scale=L, budget="B1")
    assert calls == ["Q0", None, "QJ"] and "joggled" in metrics.flags
    assert metrics.force_closure and metrics.epsilon > 0
    assert metrics.gravity_method == "lp"                          # joggled facets are not used
    monkeypatch.setattr(epsilon_module, "ConvexHull", real)
    exact = frame_metrics(frame, torque_scale=L, budget="B1")
    assert metrics.epsilon == pytest.approx(exact.epsilon, rel=1e-3)
    assert metrics.q_sec == pytest.approx(exact.q_sec, rel=1e-7)


def test_qhull_failing_twice_gives_nan_and_lp_q(monkeypatch):
    def broken(points, qhull_options=None):
        raise QhullError("QH6271 simulated precision error")

    frame = patch_frame(8, seed=1)
    exact = frame_metrics(frame, torque_scale=L)
    monkeypatch.setattr(epsilon_module, "ConvexHull", broken)
    metrics = frame_metrics(frame, torque_scale=L)
    assert metrics.hull_status is HullStatus.QHULL_FAILED
    assert math.isnan(metrics.epsilon) and math.isnan(metrics.volume)
    assert metrics.gravity_method == "lp"
    assert metrics.q_sec_uncapped == pytest.approx(exact.q_sec_uncapped, rel=1e-7)
    assert metrics.q_dir_uncapped == pytest.approx(exact.q_dir_uncapped, rel=1e-7)


def test_flat_section_two_hard_points_com_off_axis():
    q = gravity_quality(antipodal_space(1.0), com=np.array([0.0, 0.0, -0.01]), mass=1.0)
    assert q.q_sec == 0.0 and q.q_dir == 0.0


class FakeResult:
    status, x = 4, None


def test_lp_failure_is_retried_once(monkeypatch):
    real = gravity_module.linprog
    calls = []

    def flaky(*args, **kwargs):
        calls.append(kwargs["method"])
        return FakeResult() if len(calls) == 1 else real(*args, **kwargs)

    monkeypatch.setattr(gravity_module, "_highs", None)            # linprog only
    monkeypatch.setattr(gravity_module, "linprog", flaky)
    q = gravity_quality(antipodal_space(1.0), com=np.zeros(3), mass=100.0)
    assert calls[:2] == ["highs-ds", "highs"]
    assert q.q_sec_uncapped == pytest.approx(0.594377118641784, rel=1e-7)
    assert "lp_failed" not in q.flags


def test_warm_start_failure_falls_back_to_linprog(monkeypatch):
    calls = []
    real = gravity_module.linprog

    def counted(*args, **kwargs):
        calls.append(kwargs["method"])
        return real(*args, **kwargs)

    monkeypatch.setattr(gravity_module._WarmModel, "solve", lambda self: None)
    monkeypatch.setattr(gravity_module, "linprog", counted)
    q = gravity_quality(antipodal_space(1.0), com=np.zeros(3), mass=100.0)
    assert calls and q.q_sec_uncapped == pytest.approx(0.594377118641784, rel=1e-7)


def test_lp_failing_twice_gives_nan_and_a_flag(monkeypatch):
    monkeypatch.setattr(gravity_module._WarmModel, "solve", lambda self: None)
    monkeypatch.setattr(gravity_module, "linprog", lambda *a, **k: FakeResult())
    q = gravity_quality(antipodal_space(1.0), com=np.zeros(3), mass=100.0)
    assert math.isnan(q.q_sec) and math.isnan(q.q_dir) and "lp_failed" in q.flags


def test_duplicate_contacts_are_fine():
    base = patch_frame(10, seed=5)
    doubled = frame_from(base, np.concatenate([np.arange(10), [0, 3, 7]]))
    # COM-centred: duplicates would move the contact centroid (and so change epsilon).
    a = frame_metrics(base, torque_scale=L, reference="com", budget="BN")
    b = frame_metrics(doubled, torque_scale=L, reference="com", budget="BN")
    assert b.force_closure and b.hull_status is HullStatus.FORCE_CLOSURE
    # Duplicates add the same wrench rows: the B1 hull (and everything from it) is unchanged.
    for name in ("epsilon_b1", "volume_b1", "q_sec_b1_uncapped", "q_dir_b1_uncapped"):
        assert getattr(b, name) == pytest.approx(getattr(a, name), rel=1e-9)
    # BN counts the contacts as given (docs/metrics.md#budgets): 13 instead of 10.
    assert (a.contact_count, b.contact_count) == (10, 13)
    assert b.q_sec_uncapped == pytest.approx(13 / 10 * a.q_sec_uncapped, rel=1e-9)


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_nan_or_inf_input_raises(bad):
    base = patch_frame(6)
    points = base.points.copy()
    points[2, 1] = bad
    with pytest.raises(InvalidContactsError, match="points"):
        frame_from(base, np.arange(6)).__class__(
            time=0.0, points=points, normals=base.normals, normal_forces=base.normal_forces,
            finger_ids=base.finger_ids, object_com=base.object_com, object_mass=0.2)
    with pytest.raises(InvalidInputError, match="points"):
        contact_wrenches(points, base.normals, base.normal_forces, torque_scale=L)
    with pytest.raises(InvalidInputError, match="NaN or inf"):
        hull_metrics(np.full((8, 6), bad))
    with pytest.raises(InvalidInputError, match="com"):
        gravity_quality(antipodal_space(), com=np.array([0.0, bad, 0.0]), mass=1.0)


@pytest.mark.parametrize("mass", [0.0, -1.0, math.nan])
def test_non_positive_mass_raises(mass):
    with pytest.raises(InvalidInputError, match="mass"):
        gravity_quality(antipodal_space(), com=np.zeros(3), mass=mass)
    assert issubclass(InvalidInputError, ValueError)


@pytest.mark.parametrize("length", [0.0, -0.1, math.inf])
def test_non_positive_torque_scale_raises(length):
    with pytest.raises(InvalidInputError, match="torque_scale"):
        frame_metrics(patch_frame(), torque_scale=length)
    with pytest.raises(InvalidInputError, match="torque_scale"):
        contact_wrenches([[0, 0, 0]], [[1.0, 0, 0]], [1.0], torque_scale=length)


def test_zero_force_contacts_appended_give_identical_results():
    base = patch_frame(12, seed=6)
    rng = np.random.default_rng(6)
    extra = 5
    padded = ContactFrame(
        time=0.0,
        points=np.vstack([base.points, rng.normal(0, 0.02, (extra, 3))]),
        normals=np.vstack([base.normals, np.tile([[1.0, 0, 0]], (extra, 1))]),
        normal_forces=np.concatenate([base.normal_forces, np.zeros(extra)]),
        finger_ids=np.concatenate([base.finger_ids, np.ones(extra, np.int8)]),
        object_com=base.object_com, object_mass=base.object_mass, grip_force=base.grip_force,
        closing_axis=base.closing_axis, lateral_axis=base.lateral_axis)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ContactDataWarning)
        a = frame_metrics(base, torque_scale=L, include_b3=True)
        b = frame_metrics(padded, torque_scale=L, include_b3=True)
    assert b.dropped_contact_count == extra
    assert a.as_dict() | {"dropped_contact_count": 0} == b.as_dict() | {"dropped_contact_count": 0}


def test_volume_past_the_float_range_is_inf_not_an_overflow_error():
    """sigma**6 overflowed a Python float above |W| ~ 2.4e51 N (issue 12)."""
    base = np.vstack([np.eye(6), -np.eye(6)]) * 2.0                   # T1 cross-polytope
    finite = hull_metrics(base * 1e51)
    assert finite.volume == pytest.approx(5.688888888888889e306, rel=1e-12)
    for scale in (1e52, 1e300):
        hull = hull_metrics(base * scale)
        assert hull.status is HullStatus.FORCE_CLOSURE
        assert hull.epsilon == pytest.approx(scale * 2.0 / math.sqrt(6), rel=1e-12)
        assert hull.volume == math.inf
    assert finite.scaled(10.0).volume == math.inf


def test_an_overflowing_gravity_map_is_a_clear_error_not_a_scipy_value_error():
    """A = [I; [c - p]x / L] with inf entries reached linprog as a bare ValueError (issue 12)."""
    space = antipodal_space(1.0)                                     # rank 5: the LP path
    for com in ([1e308, 0.0, 0.0], [0.0, 1e10, 0.0]):
        with pytest.raises(InvalidInputError, match="torque scales"):
            gravity_quality(space, com=np.array(com), mass=1.0)
    frame = patch_frame(8, seed=2, object_com=np.array([0.0, 0.0, 1e305]))
    with pytest.raises(InvalidInputError, match="torque scales"):
        frame_metrics(frame, torque_scale=1e-5)


def test_lp_round_off_below_zero_is_clipped(monkeypatch):
    """An LP that answers -2.9e-17 for a load that cannot be held gives Q = 0 (issue 12)."""
    real = gravity_module.SectionLP.radial

    def noisy(self, directions):
        return real(self, directions) - 2.9e-17

    monkeypatch.setattr(gravity_module.SectionLP, "radial", noisy)
    q = gravity_quality(antipodal_space(1.0), com=np.array([0.0, 0.0, -0.01]), mass=1.0)
    assert q.q_dir == 0.0 and q.q_dir_uncapped == 0.0 and q.q_sec == 0.0
    assert (q.radial_loads >= 0).all() and not np.signbit(q.radial_loads).any()

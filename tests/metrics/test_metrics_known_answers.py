"""Known-answer tests T1–T13 (``docs/metrics.md#known-answers``; hull/closed form 1e-9 rel,
LP 1e-7)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from _metric_cases import R, antipodal_space, as_b3, box_space
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, HalfspaceIntersection, QhullError

from softgrasp.geometry import DESERNO_16_INRADIUS, gravity_directions
from softgrasp.metrics import (
    HullStatus,
    gravity_quality,
    hull_metrics,
    monotonicity,
    polytope_inradius,
    rank_correlations,
)
from softgrasp.wrench import contact_wrenches

HULL = 1e-9
LP = 1e-7
G = 9.81
HEAVY = 1e3  # kg: caps far above every value, so capped == uncapped


def cross_polytope(a: float = 2.0) -> np.ndarray:
    return np.vstack([a * np.eye(6), -a * np.eye(6)])


# ----------------------------------------------------------------------------------- T1–T4
def test_t1_cross_polytope():
    result = hull_metrics(cross_polytope(2.0))
    assert result.force_closure and result.status is HullStatus.FORCE_CLOSURE
    assert result.epsilon == pytest.approx(0.816496580927726, rel=HULL)
    assert result.volume == pytest.approx(4096 / 720, rel=HULL)


def test_t2_hypercube():
    cube = np.array(list(itertools.product([-1.0, 1.0], repeat=6)))
    result = hull_metrics(cube)
    assert result.force_closure
    assert result.epsilon == pytest.approx(1.0, rel=HULL)
    assert result.volume == pytest.approx(64.0, rel=HULL)


def test_t3_translated_cross_polytope_is_not_force_closure():
    a = 2.0
    result = hull_metrics(cross_polytope(a) + 2 * a * np.eye(6)[0])
    assert not result.force_closure
    assert result.status is HullStatus.ORIGIN_OUTSIDE
    assert result.epsilon == 0.0
    assert result.volume == pytest.approx(4096 / 720, rel=HULL)


def test_t4_rank_deficiency_returns_status_not_joggled_sliver():
    w = np.delete(cross_polytope(2.0), [5, 11], axis=0)       # drop +-e_6
    result = hull_metrics(w)
    assert result.status is HullStatus.RANK_DEFICIENT and result.affine_rank == 5
    assert (result.epsilon, result.volume, result.force_closure) == (0.0, 0.0, False)
    # Why QJ must not be the default: plain qhull refuses, QJ fakes force closure.
    with pytest.raises(QhullError, match="QH6154"):
        ConvexHull(w)
    joggled = ConvexHull(w, qhull_options="QJ")
    offsets = -joggled.equations[:, -1]
    assert offsets.min() > 0 and offsets.min() < 1e-8 and joggled.volume < 1e-8


def one_pad_space(forces):
    a = 0.01
    points = np.array([[R, a, a], [R, a, -a], [R, -a, a], [R, -a, -a]])
    return contact_wrenches(points, [[-1.0, 0, 0]] * 4, forces, torque_scale=R,
                            reference_point=points.mean(axis=0), lateral_axis=[0, 1, 0])


def test_t4b_one_pad_affine_degeneracy():
    space = one_pad_space([1.0] * 4)
    assert np.linalg.matrix_rank(space.wrenches) == 6              # linear rank 6 ...
    result = hull_metrics(space.wrenches)
    assert result.status is HullStatus.RANK_DEFICIENT and result.affine_rank == 5  # ... affine 5
    assert (result.epsilon, result.volume, result.force_closure) == (0.0, 0.0, False)
    gravity = gravity_quality(space, com=np.zeros(3), mass=1.0, hull=result)
    assert gravity.method == "lp"
    assert gravity.q_sec == 0.0 and gravity.q_dir == 0.0


def test_t4b_unequal_forces_origin_outside():
    space = one_pad_space([0.5, 0.7, 0.9, 1.1])
    result = hull_metrics(space.wrenches)
    assert result.affine_rank == 6 and result.status is HullStatus.ORIGIN_OUTSIDE
    assert result.epsilon == 0.0 and not result.force_closure and result.volume > 0
    assert result.facet_offsets.min() < 0                          # max qhull offset > 0
    gravity = gravity_quality(space, com=np.zeros(3), mass=1.0, hull=result)
    assert gravity.method == "hull" and "origin_outside" in gravity.flags
    assert gravity.q_sec == 0.0 and gravity.q_dir == 0.0


# ------------------------------------------------------------------------------------- T5
def test_t5_homogeneity():
    k = 3.7
    base, scaled = box_space(), box_space(forces=(k,) * 4)
    h1, h2 = hull_metrics(base.wrenches), hull_metrics(scaled.wrenches)
    assert h2.epsilon == pytest.approx(k * h1.epsilon, rel=HULL)
    assert h2.volume == pytest.approx(k**6 * h1.volume, rel=HULL)
    com = np.array([0.0, 0.004, -0.01])
    q1 = gravity_quality(base, com=com, mass=HEAVY)
    q2 = gravity_quality(scaled, com=com, mass=HEAVY)
    assert q2.q_sec_uncapped == pytest.approx(k * q1.q_sec_uncapped, rel=HULL)
    assert q2.q_dir_uncapped == pytest.approx(k * q1.q_dir_uncapped, rel=HULL)


# ------------------------------------------------------------------------------------- T7
def polygon_gauge(v: np.ndarray, k: int = 8) -> np.ndarray:
    """Gauge of the unit regular k-gon with vertices at angles 2 pi j / k, for rows of v (2D)."""
    mid = (2 * np.arange(k) + 1) * np.pi / k
    return (v @ np.stack([np.cos(mid), np.sin(mid)])).max(axis=1) / math.cos(math.pi / k)


@pytest.mark.parametrize("force", [1.0, 2.5])
def test_t7_two_antipodal_hard_contacts(force):
    space = antipodal_space(force)
    hull = hull_metrics(space.wrenches)
    assert hull.status is HullStatus.RANK_DEFICIENT and hull.affine_rank == 5
    assert (hull.epsilon, hull.volume, hull.force_closure) == (0.0, 0.0, False)
    q = gravity_quality(space, com=np.zeros(3), mass=HEAVY, hull=hull)
    assert q.method == "lp"
    h = 0.8 * math.cos(math.pi / 8)
    assert q.q_sec_uncapped == pytest.approx(force * h / math.sqrt(1 + h * h), rel=LP)
    assert q.q_sec_uncapped == pytest.approx(0.594377118641784 * force, rel=LP)
    d = gravity_directions(16)
    closed = force * 0.8 / (polygon_gauge(d[:, 1:]) + 0.8 * np.abs(d[:, 0]))
    np.testing.assert_allclose(q.radial_loads, closed, rtol=LP)
    assert q.q_dir_uncapped == pytest.approx(0.628539361055 * force, rel=LP)
    assert set(np.flatnonzero(np.isclose(q.radial_loads, q.radial_loads.min()))) == {5, 7, 9, 11}


def test_t7_radial_vector_and_caps():
    q = gravity_quality(antipodal_space(1.0), com=np.zeros(3), mass=0.5 / G)
    expected = [0.631899, 0.745481, 0.631899, 0.745481, 1, 0.628539, 0.8, 0.628539, 1, 0.628539,
                0.8, 0.628539, 0.631899, 0.745481, 0.631899, 0.745481]
    np.testing.assert_allclose(q.radial_loads, expected, atol=1e-6)
    assert q.q_sec == pytest.approx(0.400681293984, rel=LP)
    assert q.q_sec == pytest.approx(0.5 * DESERNO_16_INRADIUS, rel=HULL)
    assert q.q_dir == pytest.approx(0.5, rel=HULL)


def test_t7_budgets_b3_and_b2():
    b3 = gravity_quality(as_b3(antipodal_space(1.0)), com=np.zeros(3), mass=HEAVY)
    h3 = 2 * 0.8 * math.cos(math.pi / 8)
    assert b3.method == "lp"
    assert b3.q_sec_uncapped == pytest.approx(h3 / math.sqrt(1 + h3 * h3), rel=LP)
    assert b3.q_sec_uncapped == pytest.approx(0.828273981063, rel=LP)
    assert b3.q_dir_uncapped == pytest.approx(0.870285269153, rel=LP)
    b2 = gravity_quality(antipodal_space(1.0, budget="B2"), com=np.zeros(3), mass=HEAVY)
    assert b2.q_sec_uncapped == pytest.approx(1.188754237284, rel=LP)
    assert b2.q_dir_uncapped == pytest.approx(1.257078722109, rel=LP)


# ------------------------------------------------------------------------------------- T8
def test_t8_com_off_the_axis_gives_zero():
    q = gravity_quality(antipodal_space(1.0), com=np.array([0.0, 0.0, -0.01]), mass=HEAVY)
    assert q.q_sec == 0.0 and q.q_dir == 0.0
    assert q.q_sec_uncapped == 0.0 and q.q_dir_uncapped == 0.0


# ------------------------------------------------------------------------------------- T9
def radial_lp_6d(wrenches: np.ndarray, direction: np.ndarray) -> float:
    """rho_P'(v) = max s s.t. W^T alpha = s v, 1^T alpha <= 1, alpha >= 0 (the radial LP)."""
    m = len(wrenches)
    cost = np.zeros(m + 1)
    cost[-1] = -1.0
    result = linprog(cost, A_ub=np.append(np.ones(m), 0.0)[None], b_ub=[1.0],
                     A_eq=np.column_stack([wrenches.T, -direction]), b_eq=np.zeros(6),
                     bounds=[(0, None)] * (m + 1), method="highs-ds")
    assert result.status == 0
    return float(result.x[-1])


def test_t9_box_grasp_hull_values_and_facet_lp():
    space = box_space()
    hull = hull_metrics(space.wrenches)
    assert hull.affine_rank == 6 and hull.force_closure
    assert hull.epsilon == pytest.approx(0.264160620699, rel=HULL)
    assert hull.volume == pytest.approx(0.6158964297618, rel=HULL)
    nearest = hull.facet_normals[np.argmin(hull.facet_offsets)]
    assert radial_lp_6d(space.wrenches, nearest) == pytest.approx(hull.epsilon, rel=LP)
    rng = np.random.default_rng(9)
    for u in rng.normal(size=(5, 6)):                              # rho(u) >= eps everywhere
        assert radial_lp_6d(space.wrenches, u / np.linalg.norm(u)) >= hull.epsilon * (1 - LP)


@pytest.mark.parametrize(("com", "q_sec", "q_dir"), [
    ((0.0, 0.0, 0.0), 0.624695047554, 0.628539361055),
    ((0.0, 0.0, -0.02), 0.391687822430, 0.400000000000),
    ((0.0, 0.01, 0.0), 0.529297309669, 0.75 / math.sqrt(2)),
])
def test_t9_box_grasp_gravity_hull_equals_lp(com, q_sec, q_dir):
    space = box_space()
    hull = hull_metrics(space.wrenches)
    facets = gravity_quality(space, com=np.array(com), mass=HEAVY, hull=hull)
    lp = gravity_quality(space, com=np.array(com), mass=HEAVY, method="lp")
    assert facets.method == "hull" and lp.method == "lp"
    assert facets.q_sec_uncapped == pytest.approx(q_sec, rel=HULL)
    assert facets.q_dir_uncapped == pytest.approx(q_dir, rel=HULL)
    assert lp.q_sec_uncapped == pytest.approx(facets.q_sec_uncapped, rel=HULL)
    np.testing.assert_allclose(lp.radial_loads, facets.radial_loads, rtol=HULL)
    if com == (0.0, 0.0, -0.02):
        assert np.argmin(facets.radial_loads) in (6, 10)          # d = +-e_y


# ------------------------------------------------------------------------------------ T10
def test_t10_deserno_table_symmetry_and_inradius():
    s, h = math.sqrt(3) / 2, math.sqrt(2) / 2
    table = np.array([
        (0.5, 0, s), (0, 0.5, s), (-0.5, 0, s), (0, -0.5, s),
        (1, 0, 0), (h, h, 0), (0, 1, 0), (-h, h, 0), (-1, 0, 0), (-h, -h, 0), (0, -1, 0),
        (h, -h, 0), (0.5, 0, -s), (0, 0.5, -s), (-0.5, 0, -s), (0, -0.5, -s)])
    d = gravity_directions(16)
    np.testing.assert_allclose(d, table, atol=1e-15, rtol=0)
    assert all(np.abs(d + row).sum(axis=1).min() < 1e-15 for row in d)   # D = -D
    assert DESERNO_16_INRADIUS == pytest.approx(0.801362587967236, rel=1e-15)
    exact = math.sqrt((90 + 24 * math.sqrt(2)) / 193)
    assert DESERNO_16_INRADIUS == pytest.approx(exact, rel=1e-15)
    assert polytope_inradius(d) == pytest.approx(DESERNO_16_INRADIUS, rel=1e-12)
    hull = ConvexHull(d)
    assert len(hull.simplices) == 28 and hull.volume == pytest.approx(2.738164877378, rel=1e-12)


# ------------------------------------------------------------------------------------ T11
@pytest.mark.parametrize("seed", range(5))
def test_t11_inradius_of_an_intersection_is_the_min(seed):
    rng = np.random.default_rng(seed)
    first = ConvexHull(rng.normal(size=(20, 3)) + rng.normal(0, 0.1, 3))
    second = ConvexHull(rng.normal(size=(20, 3)) * [2.0, 0.7, 1.0])
    assert (first.equations[:, -1] < 0).all() and (second.equations[:, -1] < 0).all()
    meet = HalfspaceIntersection(np.vstack([first.equations, second.equations]), np.zeros(3))
    expected = min(polytope_inradius(first.points), polytope_inradius(second.points))
    assert polytope_inradius(meet.intersections) == pytest.approx(expected, abs=1e-10)


# ------------------------------------------------------------------------------------ T12
def test_t12_orderings_box_grasp():
    """T12 on a skewed box grasp (random grasps: ``test_metrics_properties.py``)."""
    space = box_space(forces=(0.6, 1.3, 0.9, 1.1))
    com = np.array([0.001, 0.003, -0.006])
    b1 = gravity_quality(space, com=com, mass=HEAVY)
    b3 = gravity_quality(as_b3(space), com=com, mass=HEAVY)
    b2 = gravity_quality(box_space(forces=(0.6, 1.3, 0.9, 1.1), budget="B2"), com=com, mass=HEAVY)
    assert b1.q_sec_uncapped <= b1.q_dir_uncapped
    assert b1.q_sec_uncapped <= b3.q_sec_uncapped * (1 + LP) <= b2.q_sec_uncapped * (1 + LP) ** 2
    assert b1.q_dir_uncapped <= b3.q_dir_uncapped * (1 + LP) <= b2.q_dir_uncapped * (1 + LP) ** 2


# ------------------------------------------------------------------------------------ T13
@pytest.mark.parametrize(("y", "mon_ch", "mon_s"), [
    (np.arange(10.0), 1.0, 1.0),
    (-np.arange(10.0), 1.0, -1.0),
    (np.full(6, 3.0), 0.0, 0.0),
    ([0, 1, 0, 1, 0], 0.0, 0.0),
    ([1, 2, 3, 2], 1 / 3, 1 / 3),
    ([0, 0, 1, 1, 2], 0.5, 0.5),
])
def test_t13_monotonicity_values(y, mon_ch, mon_s):
    assert monotonicity(y) == pytest.approx(mon_ch, abs=1e-15)
    assert monotonicity(y, signed=True) == pytest.approx(mon_s, abs=1e-15)


def test_t13_tie_free_variant_and_sizes():
    assert monotonicity([0, 0, 1, 1, 2], ties="nonzero") == 1.0
    assert monotonicity([5.0, 7.0]) == 1.0                        # n = 2: n - 1 = 1
    assert math.isnan(monotonicity([5.0])) and math.isnan(monotonicity([]))


def test_t13_sorted_by_ground_truth():
    gs, q = np.array([3.0, 1.0, 2.0]), np.array([30.0, 10.0, 20.0])
    assert monotonicity(q, key=gs, signed=True) == 1.0
    correlations = rank_correlations(q, gs)
    assert correlations.spearman == pytest.approx(1.0)
    assert correlations.kendall == pytest.approx(1.0)

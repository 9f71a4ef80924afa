"""Seeded property tests: invariances (docs/metrics.md#wrenches, T6), homogeneity (T5),
orderings (T12), hull == LP."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from _metric_cases import as_b3, patch_grasp, random_rotation
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog
from scipy.spatial import ConvexHull

import softgrasp.metrics.epsilon as epsilon_module
from softgrasp.geometry import gravity_directions
from softgrasp.metrics import (
    SectionLP,
    gravity_map,
    gravity_quality,
    hull_metrics,
    projected_quality,
)
from softgrasp.wrench import contact_wrenches

HEAVY = 1e3
LP = 1e-7
L = 0.05
E_Y = np.array([0.0, 1.0, 0.0])


def grasp_metrics(points, normals, forces, com, *, lateral=E_Y, reference=None, length=L,
                  directions=None, budget="B1"):
    space = contact_wrenches(points, normals, forces, torque_scale=length,
                             reference_point=reference, lateral_axis=lateral, budget=budget)
    hull = hull_metrics(space.wrenches)
    q = gravity_quality(space, com=com, mass=HEAVY, hull=hull, directions=directions)
    return space, hull, q


def test_t6_reference_point_changes_only_epsilon(seed):
    points, normals, forces, _, com = patch_grasp(12, seed)
    _, h1, q1 = grasp_metrics(points, normals, forces, com)
    _, h2, q2 = grasp_metrics(points, normals, forces, com, reference=com)
    assert h1.force_closure and h2.force_closure
    assert h2.volume == pytest.approx(h1.volume, rel=1e-9)
    assert q2.q_sec_uncapped == pytest.approx(q1.q_sec_uncapped, rel=1e-9)
    assert q2.q_dir_uncapped == pytest.approx(q1.q_dir_uncapped, rel=1e-9)
    assert abs(h2.epsilon - h1.epsilon) > 1e-6 * h1.epsilon         # epsilon does move


def test_t6_torque_scale(seed):
    points, normals, forces, _, com = patch_grasp(12, seed)
    _, h1, q1 = grasp_metrics(points, normals, forces, com)
    _, h2, q2 = grasp_metrics(points, normals, forces, com, length=4 * L)
    assert h2.force_closure == h1.force_closure
    assert h2.volume * (4 * L) ** 3 == pytest.approx(h1.volume * L**3, rel=1e-9)
    assert q2.q_sec_uncapped == pytest.approx(q1.q_sec_uncapped, rel=1e-9)
    assert q2.q_dir_uncapped == pytest.approx(q1.q_dir_uncapped, rel=1e-9)
    assert h2.epsilon < h1.epsilon                                  # larger L, smaller torques


def rotated(rotation, points, normals, com):
    return points @ rotation.T, normals @ rotation.T, com @ rotation.T


def test_t6_rotating_everything_including_directions(seed):
    rng = np.random.default_rng(100 + seed)
    rotation = random_rotation(rng)
    points, normals, forces, _, com = patch_grasp(12, seed)
    _, h1, q1 = grasp_metrics(points, normals, forces, com)
    p2, n2, c2 = rotated(rotation, points, normals, com)
    _, h2, q2 = grasp_metrics(p2, n2, forces, c2, lateral=rotation @ E_Y,
                              directions=gravity_directions(16) @ rotation.T)
    assert h2.force_closure == h1.force_closure
    assert h2.epsilon == pytest.approx(h1.epsilon, rel=1e-9)
    assert h2.volume == pytest.approx(h1.volume, rel=1e-9)
    assert q2.q_sec_uncapped == pytest.approx(q1.q_sec_uncapped, rel=1e-9)
    np.testing.assert_allclose(q2.radial_loads, q1.radial_loads, rtol=1e-9)


def test_t6_rotating_inputs_and_tangent_frames_but_not_directions(seed):
    rng = np.random.default_rng(200 + seed)
    rotation = random_rotation(rng)
    points, normals, forces, _, com = patch_grasp(12, seed)
    _, h1, q1 = grasp_metrics(points, normals, forces, com)
    p2, n2, c2 = rotated(rotation, points, normals, com)
    _, h2, q2 = grasp_metrics(p2, n2, forces, c2, lateral=rotation @ E_Y)
    assert h2.force_closure == h1.force_closure
    assert h2.epsilon == pytest.approx(h1.epsilon, rel=1e-9)
    assert h2.volume == pytest.approx(h1.volume, rel=1e-9)


def test_rotation_without_rotating_the_tangent_frame_is_within_cone_error(seed):
    """An honest tolerance: the 8-edge cone turns relative to the contacts."""
    rng = np.random.default_rng(300 + seed)
    points, normals, forces, _, com = patch_grasp(12, seed)
    _, h1, _ = grasp_metrics(points, normals, forces, com)
    changed = 0
    for _ in range(3):
        rotation = random_rotation(rng)
        p2, n2, c2 = rotated(rotation, points, normals, com)
        _, h2, _ = grasp_metrics(p2, n2, forces, c2, lateral=E_Y)   # frame NOT rotated
        assert h2.force_closure == h1.force_closure
        assert h2.epsilon == pytest.approx(h1.epsilon, rel=0.1)
        changed += abs(h2.epsilon / h1.epsilon - 1) > 1e-6
    assert changed                                                   # the frame does matter


@pytest.mark.parametrize("k", [0.25, 3.7])
def test_t5_homogeneity_random(seed, k):
    points, normals, forces, _, com = patch_grasp(10, seed)
    _, h1, q1 = grasp_metrics(points, normals, forces, com)
    _, h2, q2 = grasp_metrics(points, normals, k * forces, com)
    assert h2.epsilon == pytest.approx(k * h1.epsilon, rel=1e-9)
    assert h2.volume == pytest.approx(k**6 * h1.volume, rel=1e-9)
    assert q2.q_sec_uncapped == pytest.approx(k * q1.q_sec_uncapped, rel=1e-9)
    assert q2.q_dir_uncapped == pytest.approx(k * q1.q_dir_uncapped, rel=1e-9)


def test_t12_orderings(seed):
    points, normals, forces, _, com = patch_grasp(8, seed)
    b1_space, _, b1 = grasp_metrics(points, normals, forces, com)
    b3 = gravity_quality(as_b3(b1_space), com=com, mass=HEAVY)
    _, _, b2 = grasp_metrics(points, normals, forces, com, budget="B2")
    _, q_proj = projected_quality(b1_space, mass=HEAVY)
    assert 0 < b1.q_sec_uncapped <= b1.q_dir_uncapped
    assert b1.q_sec_uncapped <= q_proj
    slack = 1 + LP
    assert b1.q_sec_uncapped <= b3.q_sec_uncapped * slack
    assert b3.q_sec_uncapped <= b2.q_sec_uncapped * slack
    assert b1.q_dir_uncapped <= b3.q_dir_uncapped * slack
    assert b3.q_dir_uncapped <= b2.q_dir_uncapped * slack
    # B3 is strictly between here: the orderings are not equalities.
    assert b1.q_sec_uncapped < 0.99 * b3.q_sec_uncapped < 0.99 * b2.q_sec_uncapped


def test_hull_path_equals_lp_path(seed):
    points, normals, forces, _, com = patch_grasp(10, seed)
    space, hull, facets = grasp_metrics(points, normals, forces, com)
    lp = gravity_quality(space, com=com, mass=HEAVY, method="lp")
    assert facets.method == "hull" and lp.method == "lp"
    assert lp.q_sec_uncapped == pytest.approx(facets.q_sec_uncapped, rel=LP)
    np.testing.assert_allclose(lp.radial_loads, facets.radial_loads, rtol=LP)


@pytest.mark.parametrize("budget", ["B1", "B3"])
def test_warm_started_lps_equal_cold_linprog(seed, budget):
    points, normals, forces, _, com = patch_grasp(8, seed)
    space = contact_wrenches(points, normals, forces, torque_scale=L, lateral_axis=E_Y)
    space = as_b3(space) if budget == "B3" else space
    a = gravity_map(com, space.reference_point, L)
    warm, cold = SectionLP(space, a), SectionLP(space, a, warm_start=False)
    assert warm.warm_start and not cold.warm_start
    d = gravity_directions(16)
    np.testing.assert_allclose(warm.radial(d), cold.radial(d), rtol=LP)
    seeds = np.vstack([np.eye(3), -np.eye(3), d])
    rho_warm, flag_warm = warm.inradius(seeds)
    rho_cold, flag_cold = cold.inradius(seeds)
    assert flag_warm is None and flag_cold is None
    assert rho_warm == pytest.approx(rho_cold, rel=LP)


@pytest.mark.parametrize("contact_count", [6, 20, 60])
def test_fast_q0_hull_equals_default_qhull(seed, contact_count):
    points, normals, forces, _, com = patch_grasp(contact_count, seed)
    space = contact_wrenches(points, normals, forces, torque_scale=L, lateral_axis=E_Y)
    fast, default = hull_metrics(space.wrenches), hull_metrics(space.wrenches, fast=False)
    assert fast.qhull_options == "Q0" and default.qhull_options == "Qx"
    assert fast.status is default.status
    assert fast.epsilon == pytest.approx(default.epsilon, rel=1e-12)
    assert fast.volume == pytest.approx(default.volume, rel=1e-12)
    q_fast = gravity_quality(space, com=com, mass=HEAVY, hull=fast)
    q_default = gravity_quality(space, com=com, mass=HEAVY, hull=default)
    assert q_fast.q_sec_uncapped == pytest.approx(q_default.q_sec_uncapped, rel=1e-12)
    np.testing.assert_allclose(q_fast.radial_loads, q_default.radial_loads, rtol=1e-12)


def test_convexity_certificate_rejects_a_bent_boundary(monkeypatch):
    points, normals, forces, _, _ = patch_grasp(10, 0)
    wrenches = contact_wrenches(points, normals, forces, torque_scale=L, budget="B1").wrenches
    scaled = wrenches / np.abs(wrenches).max()
    hull = ConvexHull(scaled, qhull_options="Q0")
    assert epsilon_module._locally_convex(scaled, hull)
    equations = hull.equations.copy()
    equations[0, -1] += 1e-9                                       # lift one facet's neighbours
    bent = SimpleNamespace(neighbors=hull.neighbors, simplices=hull.simplices,
                           equations=equations)
    assert not epsilon_module._locally_convex(scaled, bent)
    monkeypatch.setattr(epsilon_module, "_locally_convex", lambda points, hull: False)
    assert hull_metrics(wrenches).qhull_options == "Qx"


def force_closure_lp(wrenches: np.ndarray) -> float:
    """t* = max t s.t. W^T alpha = 0, 1^T alpha = 1, alpha_i >= t (docs/metrics.md#epsilon);
    -inf if 0 ∉ P."""
    m = len(wrenches)
    cost = np.zeros(m + 1)
    cost[-1] = -1.0
    a_eq = np.vstack([np.column_stack([wrenches.T, np.zeros(6)]), np.append(np.ones(m), 0.0)])
    a_ub = np.column_stack([-np.eye(m), np.ones(m)])                # t - alpha_i <= 0
    result = linprog(cost, A_ub=a_ub, b_ub=np.zeros(m), A_eq=a_eq, b_eq=np.append(np.zeros(6), 1),
                     bounds=[(0, None)] * m + [(None, None)], method="highs")
    assert result.status in (0, 2)                                 # 2: infeasible, 0 not in P
    return float(result.x[-1]) if result.status == 0 else -np.inf


@pytest.mark.parametrize("one_finger", [False, True])
def test_hull_force_closure_agrees_with_the_lp(seed, one_finger):
    points, normals, forces, fingers, _ = patch_grasp(12, seed)
    keep = fingers == 0 if one_finger else np.ones(12, dtype=bool)
    space = contact_wrenches(points[keep], normals[keep], forces[keep], torque_scale=L,
                             lateral_axis=E_Y)
    hull = hull_metrics(space.wrenches)
    scaled = space.wrenches / np.abs(space.wrenches).max()
    assert hull.force_closure == (force_closure_lp(scaled) > 1e-9)
    assert hull.force_closure is not one_finger


def test_caps(seed):
    points, normals, forces, _, com = patch_grasp(10, seed)
    space = contact_wrenches(points, normals, forces, torque_scale=L, lateral_axis=E_Y)
    light = gravity_quality(space, com=com, mass=1e-3)
    heavy = gravity_quality(space, com=com, mass=HEAVY)
    weight = 1e-3 * 9.81
    assert light.q_sec == pytest.approx(weight * 0.801362587967236, rel=1e-12)
    assert light.q_dir == pytest.approx(weight, rel=1e-12)
    assert heavy.q_sec == heavy.q_sec_uncapped and heavy.q_dir == heavy.q_dir_uncapped
    assert light.q_sec_uncapped == heavy.q_sec_uncapped


@settings(max_examples=25, deadline=None, derandomize=True)
@given(st.integers(min_value=8, max_value=16), st.integers(min_value=0, max_value=10**6))
def test_q_sec_is_below_every_radial_load(contact_count, grasp_seed):
    points, normals, forces, _, com = patch_grasp(contact_count, grasp_seed)
    _, hull, q = grasp_metrics(points, normals, forces, com)
    assert hull.force_closure
    assert q.q_sec_uncapped <= q.radial_loads.min() * (1 + 1e-12)
    assert q.q_sec_uncapped > 0

"""The single-thread linear algebra of the metrics (docs/metrics.md#speed) against the plain
computation: TSQR singular values, the blocked facet formulas, the Q0 certificate's vertex sums."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from _metric_cases import patch_grasp
from scipy.spatial import ConvexHull

import softgrasp.metrics.epsilon as epsilon_module
import softgrasp.metrics.gravity as gravity_module
from softgrasp.geometry import gravity_directions
from softgrasp.metrics import gravity_map, gravity_quality, hull_metrics
from softgrasp.metrics._serial import QR_BLOCK_ROWS, singular_values
from softgrasp.metrics.epsilon import affine_rank
from softgrasp.tolerances import DEFAULT_TOLERANCES
from softgrasp.wrench import contact_wrenches

L = 0.05
E_Y = np.array([0.0, 1.0, 0.0])


@pytest.mark.parametrize("rows", [5, QR_BLOCK_ROWS, QR_BLOCK_ROWS + 1, 3 * QR_BLOCK_ROWS + 7,
                                  40 * QR_BLOCK_ROWS])
def test_tsqr_singular_values_equal_the_svd(seed, rows):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(rows, 6)) * np.array([1e3, 1.0, 1.0, 1e-3, 1e-6, 1e-9])
    expected = np.linalg.svd(x, compute_uv=False)
    np.testing.assert_allclose(singular_values(x), expected, rtol=1e-12, atol=0)


def test_tsqr_keeps_a_rank_deficiency(seed):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(5000, 4)) @ rng.normal(size=(4, 6))        # rank 4 exactly
    values = singular_values(x)
    assert values[4] < 1e-12 * values[0] and values[3] > 1e-3 * values[0]
    np.testing.assert_allclose(values[:4], np.linalg.svd(x, compute_uv=False)[:4], rtol=1e-12)
    assert affine_rank(x, rank_tol=1e-9) == 4
    plane = rng.normal(size=6) + rng.normal(size=(5000, 3)) @ rng.normal(size=(3, 6))
    assert np.count_nonzero(singular_values(plane) > 1e-9 * singular_values(plane)[0]) == 4
    assert affine_rank(plane, rank_tol=1e-9) == 3                   # an affine 3-plane off 0


def plain_facet_section(hull, a, d, tolerances):
    """The facet formulas of docs/metrics.md#hull-path on whole arrays (the pre-blocking code)."""
    normals, offsets = hull.facet_normals, hull.facet_offsets
    gamma_norm = np.linalg.norm(normals @ a, axis=1)
    active = gamma_norm > tolerances.gamma_min
    assert not np.any(active & (offsets / hull.scale <= tolerances.interior_tol))
    rho = float(np.min(offsets[active] / gamma_norm[active]))
    along = normals @ (-a @ d.T)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratios = offsets[:, None] / along
    ratios[along <= tolerances.gamma_min] = np.inf
    return rho, ratios.min(axis=0)


@pytest.mark.parametrize("block", [1, 97, 4096])
def test_blocked_facet_formulas_equal_the_whole_array_ones(monkeypatch, seed, block):
    points, normals, forces, _, com = patch_grasp(40, seed)
    space = contact_wrenches(points, normals, forces, torque_scale=L, lateral_axis=E_Y)
    hull = hull_metrics(space.wrenches)
    assert hull.force_closure and len(hull.facet_offsets) > 4096     # several default blocks
    a, d = gravity_map(com, space.reference_point, L), gravity_directions(16)
    rho, radial = plain_facet_section(hull, a, d, DEFAULT_TOLERANCES)
    monkeypatch.setattr(gravity_module, "PRODUCT_BLOCK_ROWS", block)
    result = gravity_quality(space, com=com, mass=1e3, hull=hull)
    assert result.method == "hull" and math.isfinite(rho)
    assert result.q_sec_uncapped == pytest.approx(rho, rel=1e-14)
    np.testing.assert_allclose(result.radial_loads, radial, rtol=1e-14)


def test_certificate_refuses_a_neighbour_table_that_does_not_close():
    points, normals, forces, _, _ = patch_grasp(10, 0)
    wrenches = contact_wrenches(points, normals, forces, torque_scale=L).wrenches
    scaled = wrenches / np.abs(wrenches).max()
    hull = ConvexHull(scaled, qhull_options="Q0")
    assert epsilon_module._locally_convex(scaled, hull)
    swapped = hull.neighbors.copy()
    swapped[0, [0, 1]] = swapped[0, [1, 0]]          # facet 0's neighbours across the wrong ridges
    broken = SimpleNamespace(neighbors=swapped, simplices=hull.simplices,
                             equations=hull.equations)
    assert not epsilon_module._locally_convex(scaled, broken)
    missing = hull.neighbors.copy()
    missing[3, 2] = -1
    assert not epsilon_module._locally_convex(
        scaled, SimpleNamespace(neighbors=missing, simplices=hull.simplices,
                                equations=hull.equations))

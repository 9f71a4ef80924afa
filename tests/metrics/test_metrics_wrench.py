"""Friction cones, tangent frames, torsion and preprocessing (``docs/metrics.md#inputs``,
``docs/metrics.md#cones``, ``docs/metrics.md#wrenches``)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _metric_cases import antipodal_space, patch_frame

from softgrasp.contacts import ContactFrame
from softgrasp.errors import ContactDataWarning, InvalidInputError
from softgrasp.metrics import HullStatus, gravity_quality, hull_metrics
from softgrasp.wrench import (
    contact_wrenches,
    friction_cone_edges,
    prepare_contacts,
    reference_point_of,
    tangent_frames,
)


def test_tangent_frame_follows_the_lateral_axis():
    normals = np.array([[-1.0, 0, 0], [0.6, 0.0, 0.8]])
    t1, t2 = tangent_frames(normals, lateral_axis=[0, 1.0, 0])
    np.testing.assert_allclose(t1, [[0, 1, 0], [0, 1, 0]], atol=1e-15)
    np.testing.assert_allclose(np.cross(t1, t2), normals, atol=1e-15)   # right-handed
    np.testing.assert_allclose(np.einsum("ij,ij->i", t1, normals), 0, atol=1e-15)


def test_tangent_frame_fallback_is_the_least_aligned_world_axis():
    normals = np.array([[0.0, 1.0, 0.0], [0.1, 0.2, 0.97]])
    t1, _ = tangent_frames(normals, lateral_axis=[0, 1.0, 0])     # parallel for row 0
    np.testing.assert_allclose(t1[0], [1, 0, 0], atol=1e-15)
    t1_none, _ = tangent_frames(normals)
    assert abs(t1_none[1] @ [1, 0, 0]) > 0.99                    # x is least aligned with row 1


def test_edges_have_unit_normal_component_and_inscribed_capacity():
    normals = np.array([[0.0, 0.0, 1.0]])
    edges = friction_cone_edges(normals, friction=0.8, edge_count=8)
    assert edges.shape == (1, 8, 3)
    np.testing.assert_allclose(edges[0, :, 2], 1.0)
    np.testing.assert_allclose(np.linalg.norm(edges[0], axis=1), math.sqrt(1 + 0.64))
    # Mid-face capacity of the inscribed cone is mu cos(pi/K); circumscribed restores mu.
    mid = 0.5 * (edges[0, 0, :2] + edges[0, 1, :2])
    assert np.linalg.norm(mid) == pytest.approx(0.8 * math.cos(math.pi / 8), rel=1e-12)
    outer = friction_cone_edges(normals, friction=0.8, edge_count=8, circumscribed=True)
    mid = 0.5 * (outer[0, 0, :2] + outer[0, 1, :2])
    assert np.linalg.norm(mid) == pytest.approx(0.8, rel=1e-12)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"friction": -0.1}, "friction"), ({"edge_count": 2}, "edge_count"),
    ({"edge_count": 4.5}, "edge_count"),
])
def test_bad_cone_options_raise(kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        friction_cone_edges(np.array([[0.0, 0, 1]]), **kwargs)


def test_wrench_rows_and_budgets():
    space = antipodal_space(2.0)
    assert space.wrenches.shape == (16, 6) and space.row_count == 16
    np.testing.assert_array_equal(space.owner, np.repeat([0, 1], 8))
    np.testing.assert_allclose(np.abs(space.forces[:, 0]), 2.0)   # s_i = lambda_i (B1)
    # Torque = (x - p) x f / L.
    expected = np.cross([0.03, 0, 0], space.forces[0]) / 0.03
    np.testing.assert_allclose(space.wrenches[0, 3:], expected)
    b0 = antipodal_space(2.0, budget="B0")
    b2 = contact_wrenches([[0.03, 0, 0], [-0.03, 0, 0]], [[-1.0, 0, 0], [1.0, 0, 0]], [1.0, 3.0],
                          torque_scale=0.03, budget="B2")
    np.testing.assert_allclose(np.abs(b0.forces[:, 0]), 1.0)
    np.testing.assert_allclose(np.abs(b2.forces[:, 0]), 4.0)      # s_i = total force


def test_soft_finger_torsion_adds_rows_and_resists_the_off_axis_torque():
    hard = antipodal_space(1.0)
    soft = antipodal_space(1.0, torsion_length=2 / 3 * 0.8 * 0.005)
    assert soft.row_count == hard.row_count + 4
    np.testing.assert_array_equal(soft.owner, np.repeat([0, 1], 10))
    assert hull_metrics(hard.wrenches).status is HullStatus.RANK_DEFICIENT
    hull = hull_metrics(soft.wrenches)
    assert hull.affine_rank == 6 and hull.force_closure
    com = np.array([0.0, 0.0, -0.001])
    assert gravity_quality(hard, com=com, mass=100.0).q_sec == 0.0
    assert gravity_quality(soft, com=com, mass=100.0).q_sec > 0.0


def test_preprocessing_drops_flips_and_warns():
    base = patch_frame(8, seed=2)
    normals = base.normals.copy()
    normals[[1, 6]] *= -1                                          # wrong orientation
    forces = base.normal_forces.copy()
    forces[3] = 1e-12                                              # below lambda_min
    frame = ContactFrame(time=1.5, points=base.points, normals=normals, normal_forces=forces,
                         finger_ids=base.finger_ids, object_com=base.object_com,
                         object_mass=0.2, closing_axis=base.closing_axis)
    with pytest.warns(ContactDataWarning, match="dropped 1 of 8.*flipped 2"):
        prepared = prepare_contacts(frame)
    assert prepared.contact_count == 7 and prepared.flipped_count == 2
    keep = np.delete(np.arange(8), 3)
    np.testing.assert_allclose(prepared.normals, base.normals[keep])


def test_relative_lambda_min():
    frame = patch_frame(8, seed=2, normal_forces=np.array([1.0, 2e-7, 1, 1, 1, 1, 1, 1]))
    with pytest.warns(ContactDataWarning):
        assert prepare_contacts(frame).contact_count == 7          # 2e-7 <= 1e-6 * max


def test_reference_points():
    points = np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, 1.0, 0]])
    forces = np.array([1.0, 1.0, 2.0])
    com = np.array([0.0, 0.0, 5.0])
    np.testing.assert_allclose(reference_point_of(points, forces, com, "contacts"),
                               [2 / 3, 1 / 3, 0])
    np.testing.assert_allclose(reference_point_of(points, forces, com, "pressure"),
                               [0.75, 0.5, 0])
    np.testing.assert_allclose(reference_point_of(points, forces, com, "com"), com)
    with pytest.raises(InvalidInputError, match="reference"):
        reference_point_of(points, forces, com, "centre")


def test_bad_wrench_inputs_raise():
    with pytest.raises(InvalidInputError, match="normal_forces"):
        contact_wrenches([[0, 0, 0]], [[1.0, 0, 0]], [-1.0], torque_scale=0.1)
    with pytest.raises(InvalidInputError, match="budget"):
        contact_wrenches([[0, 0, 0]], [[1.0, 0, 0]], [1.0], torque_scale=0.1, budget="B9")
    with pytest.raises(InvalidInputError, match="normals"):
        contact_wrenches([[0, 0, 0]], [[1.0, 0]], [1.0], torque_scale=0.1)

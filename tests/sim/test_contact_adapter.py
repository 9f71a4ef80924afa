"""Regression tests for the ipctk 1.6.1 traps the adapter works around (solver-notes §4.1)."""

from __future__ import annotations

import ipctk
import numpy as np
import pytest

from softgrasp.sim import _ipc

pytestmark = pytest.mark.sim

DHAT = 2e-4


def _tet(lowest_z: float):
    vertices = np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 0.01], [0.0, 0.01, 0.01],
                         [-0.01, -0.01, 0.01]]) + [0.0, 0.0, lowest_z]
    faces = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    return vertices, faces


def _model(vertices, faces, *, friction=0.0):
    finger = (np.array([[1.0, 1.0, 1.0], [1.01, 1.0, 1.0], [1.0, 1.01, 1.0]]),
              np.array([[0, 1, 2]]))
    return _ipc.ContactModel(vertices, faces, [finger, (finger[0] + 1.0, finger[1])],
                             plane=((0.0, 0.0, 1.0), (0.0, 0.0, 0.0)), dhat=DHAT,
                             barrier_stiffness=2e4, friction=friction, eps_v=1e-5)


def test_plane_vertex_activates_within_dhat_not_dhat_over_two():
    vertices, faces = _tet(0.75 * DHAT)
    model = _model(vertices, faces)
    positions = model.rest_positions
    assert model.collision_count(positions) == 1
    assert model.energy(positions) > 0
    report = model.report(positions)
    assert report.ground_normal[0, 2] > 0          # pushes the vertex up
    # Outside d^: nothing.
    far = _model(*_tet(1.01 * DHAT))
    assert far.collision_count(far.rest_positions) == 0
    assert far.energy(far.rest_positions) == 0.0


def test_plane_argument_order_gives_finite_signed_distances():
    plane = _ipc.make_plane((0.0, 0.0, 2.0), (0.0, 0.0, 0.5))
    np.testing.assert_allclose(np.asarray(plane.normal()).ravel(), [0, 0, 1])
    distances = _ipc.plane_distances(plane, [[0.0, 0.0, 0.75], [1.0, 2.0, 0.25]])
    assert np.isfinite(distances).all()
    np.testing.assert_allclose(distances, [0.25, -0.25])
    # The trap itself: (origin, normal) in ipctk's positional order is a different plane.
    swapped = ipctk.Hyperplane(np.array([0.0, 0.0, 0.5]), np.array([0.0, 0.0, 1.0]))
    assert not np.allclose(np.asarray(swapped.normal()).ravel(), [0, 0, 1])
    with pytest.raises(ValueError):
        _ipc.make_plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0))


def test_fingers_do_not_see_the_platform():
    # A finger vertex below the plane must not produce a plane collision (NaN barrier).
    vertices, faces = _tet(0.01)
    finger = (np.array([[0.0, 0.0, -0.01], [0.01, 0.0, -0.01], [0.0, 0.01, -0.01]]),
              np.array([[0, 1, 2]]))
    model = _ipc.ContactModel(vertices, faces, [finger, (finger[0] + 1.0, finger[1])],
                              plane=((0.0, 0.0, 1.0), (0.0, 0.0, 0.0)), dhat=DHAT,
                              barrier_stiffness=2e4, friction=0.5, eps_v=1e-5)
    assert model.collision_count(model.rest_positions) == 0
    assert np.isfinite(model.energy(model.rest_positions))

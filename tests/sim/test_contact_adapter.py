"""Regression tests for the ipctk 1.6.1 traps the adapter works around
(docs/engine.md#ipctk-traps)."""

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
    assert model.collision_count(positions, platform=True) == 1
    assert model.energy_term(positions, platform=True).energy(positions) > 0
    report = model.report(positions, platform=True)
    assert report.ground_normal[0, 2] > 0          # pushes the vertex up
    # Outside d^: nothing.
    far = _model(*_tet(1.01 * DHAT))
    assert far.collision_count(far.rest_positions, platform=True) == 0
    assert far.energy_term(far.rest_positions, platform=True).energy(far.rest_positions) == 0.0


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
    assert model.collision_count(model.rest_positions, platform=True) == 0
    assert np.isfinite(model.energy_term(model.rest_positions, platform=True)
                       .energy(model.rest_positions))


def test_ccd_narrow_phase_is_skipped_only_where_no_collision_is_possible():
    vertices, faces = _tet(1e-4)  # lowest vertex 0.1 mm above the plane, inside d^ = 0.2 mm
    contact = _model(vertices, faces)
    start = contact.rest_positions.copy()
    model = contact.energy_term(start, platform=True)  # one solve's contact energy
    assert model.clearance(start) == pytest.approx(1e-4, rel=1e-9)
    down = np.zeros_like(start)
    down[:len(vertices), 2] = -1.0
    # 2 x 0.02 mm < half the 0.1 mm gap: the narrow phase is skipped, the step is safe.
    assert model.begin_line_search(start, start + 2e-5 * down) == 1.0
    model.end_line_search()
    assert model.clearance(start + 2e-5 * down) == pytest.approx(8e-5, rel=1e-9)
    # 0.3 mm would pass through the plane: the exact CCD runs and cuts the step.
    alpha = model.begin_line_search(start, start + 3e-4 * down)
    model.end_line_search()
    assert 0.0 < alpha < 1e-4 / 3e-4
    # Far from everything the clearance is d^ (pairs beyond d^ are not tracked).
    far = contact.rest_positions.copy()
    far[:len(vertices), 2] += 0.01
    assert model.clearance(far) == DHAT

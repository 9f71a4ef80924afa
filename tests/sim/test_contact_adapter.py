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


def _box_on_plane(small_box, rng, *, friction=0.0):
    """The small box's surface with its bottom vertices scattered within 2 d^ of the plane."""
    surface_ids = np.asarray(small_box.surface_vertex_ids)
    remap = np.full(small_box.vertex_count, -1)
    remap[surface_ids] = np.arange(len(surface_ids))
    surface = small_box.rest_positions[surface_ids].copy()
    surface[:, 2] -= surface[:, 2].min()
    bottom = surface[:, 2] < 1e-9
    surface[bottom, 2] = rng.uniform(-0.2, 2.0, bottom.sum()) * DHAT
    surface[bottom, 2] = np.maximum(surface[bottom, 2], 1e-6)
    finger = (np.array([[1.0, 1.0, 1.0], [1.01, 1.0, 1.0], [1.0, 1.01, 1.0]]),
              np.array([[0, 1, 2]]))
    model = _ipc.ContactModel(surface, remap[small_box.surface_faces],
                              [finger, (finger[0] + 1.0, finger[1])],
                              plane=((0.0, 0.0, 1.0), (0.0, 0.0, 0.0)), dhat=DHAT,
                              barrier_stiffness=2e4, friction=friction, eps_v=1e-5)
    return model, model.rest_positions.copy()


def _ground(model):
    return model._layers(True)[1]


def test_plane_candidates_are_the_broad_phase_candidates(small_box, rng):
    model, v0 = _box_on_plane(small_box, rng)
    layer = _ground(model)
    ns = model.surface_count
    a = np.asfortranarray(v0[:ns])
    motion = np.zeros_like(a)
    motion[:, 2] = rng.uniform(-3, 3, ns) * DHAT
    b = np.asfortranarray(a + motion)
    for ours, theirs in ((layer.candidates(a), None), (layer.candidates(a, b), b)):
        reference = ipctk.Candidates()
        if theirs is None:
            reference.build(layer.mesh, a, DHAT)
        else:
            reference.build(layer.mesh, a, theirs, inflation_radius=DHAT)
        ids = [c.vertex_id for c in ours.pv_candidates]
        expected = [c.vertex_id for c in reference.pv_candidates]
        assert set(expected) <= set(ids) and ids == sorted(ids) and len(expected) > 3
        assert not (len(ours.ee_candidates) or len(reference.ee_candidates)
                    or len(reference.fv_candidates))
        # The collision sets along the sweep are the same: the same barrier to the last bit.
        for alpha in (0.0, 0.4, 1.0) if theirs is not None else (0.0,):
            v = np.asfortranarray(a + alpha * motion)
            ours_set, theirs_set = _ipc._new_collisions(), _ipc._new_collisions()
            ours_set.build(ours, layer.mesh, v, DHAT)
            theirs_set.build(reference, layer.mesh, v, DHAT)
            assert len(ours_set) == len(theirs_set)
            assert model.barrier(ours_set, layer.mesh, v) == model.barrier(theirs_set,
                                                                          layer.mesh, v)
            np.testing.assert_array_equal(model.barrier.gradient(ours_set, layer.mesh, v),
                                          model.barrier.gradient(theirs_set, layer.mesh, v))
        if theirs is not None:
            assert ours.compute_collision_free_stepsize(layer.mesh, a, b) == \
                reference.compute_collision_free_stepsize(layer.mesh, a, b) < 1.0


def test_friction_reuses_the_normal_sets_of_its_lag_positions(small_box, rng):
    model, v0 = _box_on_plane(small_box, rng, friction=0.5)
    reference = v0.copy()
    reference[:, 0] -= 3e-6  # some slip
    v1 = v0.copy()
    v1[:, 0] += 1e-6
    # Evaluated first at the lag positions: their sets give the tangential sets.
    reused = model.energy_term(v0, reference, platform=True)
    values = [reused.energy(v0), reused.energy(v1)]
    gradients = [reused.energy_gradient_hessian(v)[1] for v in (v0, v1)]
    # Built on their own (a fresh model: the friction linearisation is cached per model).
    fresh_model, _ = _box_on_plane(small_box, np.random.default_rng(7), friction=0.5)
    fresh = fresh_model.energy_term(v0, reference, platform=True)
    for layer in fresh.layers:
        fresh.friction.tangential(layer)
    assert [fresh.energy(v0), fresh.energy(v1)] == values
    for v, gradient in zip((v0, v1), gradients, strict=True):
        np.testing.assert_array_equal(fresh.energy_gradient_hessian(v)[1], gradient)
    assert values[1] > values[0] > 0


def _whole_mesh_distance(model, positions, finger, search):
    """The finger-object distance from a broad phase over the whole finger layer."""
    layer = model._finger_layers[finger]
    v = np.asfortranarray(positions)
    candidates = ipctk.Candidates()
    candidates.build(layer.mesh, v, search)
    collisions = _ipc._new_collisions()
    collisions.build(candidates, layer.mesh, v, search)
    if len(collisions) == 0:
        return float("inf")
    return float(np.sqrt(collisions.compute_minimum_distance(layer.mesh, v)))


def test_finger_distance_on_the_near_triangles_is_the_whole_mesh_distance(small_box):
    from .conftest import make_sim

    sim = make_sim(small_box)
    model = sim.model
    contact = model.contact
    base = model.collision_positions(model.initial_state())
    axis = model.closing_axis
    found = 0
    for k, block in enumerate(contact.finger_slices):
        sign = 1.0 if k == 0 else -1.0
        for moved in (0.0, 0.03, 0.034, 0.0349, 0.035, 0.036):
            trial = base.copy()
            trial[block] += sign * moved * axis
            for search in (1.6e-3, 4e-3):
                expected = _whole_mesh_distance(contact, trial, k, search)
                assert contact.finger_distance(trial, k, search=search) == expected
                found += np.isfinite(expected)
    assert found >= 6  # finite distances were compared, not only misses


def test_layer_cache_returns_the_set_built_at_the_same_positions(small_box, rng):
    model, v0 = _box_on_plane(small_box, rng)
    layer = model._main
    v = np.asfortranarray(v0)
    first = layer.collisions(v)
    assert layer.collisions(v.copy()) is first
    moved = v0.copy()
    moved[:, 2] += 1e-5
    other = layer.collisions(np.asfortranarray(moved))
    assert other is not first and layer.collisions(v) is first  # two positions kept


def _box_between_pads(small_box, rng, *, gaps=(0.7, 1.9)):
    """The small box's surface between two pads (fine triangle grids) that its x faces touch
    within d^ (the faces' vertices scattered ``gaps`` d^ from the pad plane)."""
    surface_ids = np.asarray(small_box.surface_vertex_ids)
    remap = np.full(small_box.vertex_count, -1)
    remap[surface_ids] = np.arange(len(surface_ids))
    surface = small_box.rest_positions[surface_ids].copy()
    half = surface[:, 0].max()
    grid = np.linspace(-0.012, 0.012, 7)
    y, z = (a.ravel() for a in np.meshgrid(grid, grid))
    quads = np.array([[i * 7 + j, i * 7 + j + 1, (i + 1) * 7 + j + 1, (i + 1) * 7 + j]
                      for i in range(6) for j in range(6)])
    triangles = np.vstack([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    fingers = []
    for side in (1.0, -1.0):
        face = np.abs(surface[:, 0] - side * half) < 1e-9
        surface[face, 0] += side * (1.0 - rng.uniform(*gaps, face.sum())) * DHAT
        pad = np.column_stack([np.full(y.size, side * (half + DHAT)), y, z])
        fingers.append((pad, triangles if side > 0 else triangles[:, ::-1]))
    model = _ipc.ContactModel(surface, remap[small_box.surface_faces], fingers, plane=None,
                              dhat=DHAT, barrier_stiffness=2e4, friction=0.0, eps_v=1e-5)
    return model, model.rest_positions.copy()


def _from_scratch(model, positions):
    v = np.asfortranarray(positions)
    layer = model._main
    collisions = layer.build(v)
    return (model.barrier(collisions, layer.mesh, v),
            model.barrier.gradient(collisions, layer.mesh, v),
            model.barrier.hessian(collisions, layer.mesh, v, ipctk.PSDProjectionMethod.NONE))


def test_the_solves_candidate_superset_gives_the_barrier_of_sets_built_from_scratch(small_box,
                                                                                   rng):
    # The sets may hold a different number of entries (which duplicate and zero-weight pairs
    # the max approximation keeps depends on the candidates it is given); the barrier, its
    # gradient and its Hessian are the same (the Hessian projected per pair is not: it depends
    # on that split, as it does between a sweep's and a point's candidates).
    model, v0 = _box_between_pads(small_box, rng)
    ns = model.surface_count
    pad = model.rest_positions[model.finger_slices[0], 0].min()
    face = np.flatnonzero(v0[:ns, 0] > pad - 3 * DHAT)  # the +x face, 1.3-2.08 d^ from its pad
    v0[face, 0] = pad - rng.permutation(np.linspace(1.3, 2.08, face.size)) * DHAT
    reach = (_ipc.SUPERSET_INFLATION - 0.5) * DHAT
    energy = model.energy_term(v0, platform=False)
    # The box slides towards the +x pad: by 0.9 x the reach (0.45 d^) pairs up to 1.45 d^ away
    # come within d^, all in the lag's superset (it holds every pair closer than 2 d^); by 1.1
    # d^ those up to 2.1 d^ away do, which only a superset anchored nearer holds.
    for shift, rebuilt in ((0.9 * reach, 0), (0.9 * reach, 0), (1.1 * DHAT, 1)):
        moved = v0.copy()
        moved[:ns, 0] += shift
        value, gradient, hessian = _from_scratch(model, moved)
        e, g, _ = energy.derivatives(moved, hessians=False)
        h = model.barrier.hessian(energy._sets(moved)[0], model._main.mesh,
                                  np.asfortranarray(moved), ipctk.PSDProjectionMethod.NONE)
        assert value > 0 and e == pytest.approx(value, rel=1e-12)
        np.testing.assert_allclose(g, gradient, rtol=0, atol=1e-12 * np.abs(gradient).max())
        assert abs(h - hessian).max() <= 1e-12 * abs(hessian).max()
        assert energy.superset_builds == rebuilt
    assert energy.friction.superset_builds == 1
    # The last shift brought pairs from beyond 2 d^ within d^ (what makes the test bite).
    far = _ipc._new_collisions()
    layer = model._main
    far.build(layer.candidates(np.asfortranarray(v0)), layer.mesh,
              np.asfortranarray(moved), DHAT)
    assert model.barrier(far, layer.mesh, np.asfortranarray(moved)) < value


def test_ccd_on_the_superset_is_the_ccd_of_the_sweep(small_box, rng):
    model, v0 = _box_between_pads(small_box, rng, gaps=(0.2, 0.4))
    reach = (_ipc.SUPERSET_INFLATION - 0.5) * DHAT
    ns = model.surface_count
    towards = np.zeros_like(v0)
    towards[:ns, 0] = np.sign(v0[:ns, 0])  # every vertex towards its pad
    layer = model._main
    for length, anchored in ((0.9 * reach, True), (4.0 * reach, False)):
        end = v0 + length * towards
        energy = model.energy_term(v0, platform=False)
        alpha = energy.begin_line_search(v0, end)
        used = energy._sweep_candidates()[0]
        energy.end_line_search()
        sweep = layer.candidates(np.asfortranarray(v0), np.asfortranarray(end))
        expected = sweep.compute_collision_free_stepsize(
            layer.mesh, np.asfortranarray(v0), np.asfortranarray(end))
        assert 0.0 < alpha < 1.0 and alpha == pytest.approx(expected, rel=1e-9)
        # A sweep within reach uses the lag's superset, a longer one its own candidates.
        assert (used is energy.friction.superset(layer)) == anchored


def test_a_fingers_set_split_from_the_main_set_is_the_one_of_its_own_broad_phase(small_box,
                                                                               rng):
    model, v0 = _box_between_pads(small_box, rng, gaps=(0.2, 0.9))
    v = np.asfortranarray(v0)
    total = len(model._main.collisions(v))
    sizes = []
    for k, layer in enumerate(model._finger_layers):
        split = layer.collisions(v)  # from the main set (the layer's source)
        own = _ipc._new_collisions()
        own.build(layer.candidates(v), layer.mesh, v, DHAT)  # a broad phase on its own mesh
        assert len(split) == len(own) > 10
        sizes.append(len(own))
        expected = model.barrier.gradient(own, layer.mesh, v)
        np.testing.assert_allclose(model.barrier.gradient(split, layer.mesh, v), expected,
                                   rtol=0, atol=1e-12 * np.abs(expected).max())
        assert split.compute_minimum_distance(layer.mesh, v) == \
            own.compute_minimum_distance(layer.mesh, v)
        # Nothing of the other finger is in it: its force on the other pad is zero.
        other = model.finger_slices[1 - k]
        assert not np.asarray(model.barrier.gradient(split, layer.mesh, v)).reshape(
            -1, 3)[other].any()
    assert sum(sizes) == total  # no object self-contact here: every pair is one finger's

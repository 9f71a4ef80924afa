"""The fixed-pattern Newton matrix is the general path's matrix, to the last bit
(docs/engine.md#newton-cost)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp

from softgrasp.fem.linear_solver import BorderedMatrix, BorderedSolver, ScipySolver
from softgrasp.sim import DisplacementDrive, ForceDrive, ProtocolSqueeze, SolverSettings
from softgrasp.sim._assembly import NewtonAssembly
from softgrasp.sim.model import SimModel
from softgrasp.sim.step import _general_matrix, _StepProblem, step

from .conftest import make_sim

pytestmark = pytest.mark.sim


def _parts(model: SimModel, problem: _StepProblem, q: np.ndarray):
    """What the step assembles from at q: E + shift, the corner without contact, H_k."""
    _, _, data = model.elastic.energy_gradient_hessian_data(model.object_positions(q))
    data[model.elastic.diagonal_positions] += model.hessian_shift[:-1]
    _, _, hessians = problem.contact.derivatives(problem.collision_positions(q))
    return data, float(model.hessian_shift[-1]), hessians


def _assert_same_matrix(model: SimModel, data, corner, hessians, *, symmetric=True):
    fast = model.assembly.assemble(data.copy(), corner, hessians)
    assert isinstance(fast, BorderedMatrix)
    general = _general_matrix(model, data.copy(), corner, hessians)
    m = model.elastic.dof_count
    block = general[:m, :m].tocsr()
    block.sort_indices()
    np.testing.assert_array_equal(fast.block.indptr, block.indptr)
    np.testing.assert_array_equal(fast.block.indices, block.indices)
    np.testing.assert_array_equal(fast.block.data, block.data)
    # The solver reads the last row: border and corner to the last bit.
    np.testing.assert_array_equal(fast.border, general[m, :m].toarray().ravel())
    assert fast.corner == general[m, m]
    upper = sp.triu(block, format="csr")
    np.testing.assert_array_equal(fast.upper.data, upper.data)
    np.testing.assert_array_equal(fast.upper.indices, upper.indices)
    if symmetric:  # the last column is the same sum added in another order
        np.testing.assert_allclose(general[:m, m].toarray().ravel(), fast.border, rtol=1e-12,
                                   atol=1e-12 * np.abs(fast.border).max())
    return fast, general


@pytest.fixture(scope="module")
def squeezed(small_box):
    sim = make_sim(small_box)
    ProtocolSqueeze(target_force=4.0, steps=3).run(sim)
    return sim


def test_fixed_pattern_matrix_is_the_general_one_in_contact(squeezed, rng):
    model = squeezed.model
    for drive in (ForceDrive(4.0), DisplacementDrive(squeezed.state.closing)):
        problem = _StepProblem.at(model, squeezed.state,
                                  dataclasses.replace(squeezed.control, drive=drive))
        q0 = model.dofs(squeezed.state)
        for scale in (0.0, 1e-6):
            q = q0 + scale * rng.standard_normal(q0.shape)
            data, corner, hessians = _parts(model, problem, q)
            assert len(hessians) == 4  # barrier and friction, fingers and platform
            fast, general = _assert_same_matrix(model, data, corner, hessians)
            assert np.count_nonzero(fast.border) > 0
            b = rng.standard_normal(model.elastic.dof_count + 1)
            solver = BorderedSolver(ScipySolver())
            np.testing.assert_array_equal(solver.solve(fast, b), solver.solve(general, b))


def test_fixed_pattern_matrix_with_cancelling_and_zero_weight_entries(squeezed, rng):
    """Random values on the real contact pattern, a second Hessian cancelling part of the
    first, and the closing axis along x (zero weights on y and z): the order of every sum."""
    model = squeezed.model
    problem = _StepProblem.at(model, squeezed.state, squeezed.control)
    data, corner, hessians = _parts(model, problem, model.dofs(squeezed.state))
    first = hessians[0].copy()
    first.data = rng.standard_normal(first.nnz)
    second = first.copy()
    cancel = rng.random(first.nnz) < 0.3
    second.data = np.where(cancel, -first.data, rng.standard_normal(first.nnz))
    third = hessians[2].copy()
    third.data = rng.standard_normal(third.nnz)
    assembly = model.assembly
    weight = np.asarray(assembly.weight).copy()
    fingers = np.flatnonzero(np.asarray(assembly.object_dof) < 0)
    weight[fingers[fingers % 3 != 0]] = 0.0
    j = model.kinematic_map.copy()
    j.data = np.where(np.asarray(assembly.object_dof) < 0, weight, 1.0)
    model_x = _ModelWithMap(model, j)
    _assert_same_matrix(model_x, data, corner, [first, second, third], symmetric=False)


class _ModelWithMap:
    """A model seen through another kinematic map (the assembly and the general path)."""

    def __init__(self, model: SimModel, j: sp.csr_matrix):
        self.elastic = model.elastic
        self.contact = model.contact
        self.kinematic_map = j
        self.kinematic_map_transpose = j.T.tocsr()
        self.assembly = NewtonAssembly(model.elastic, j)


def test_fixed_pattern_refuses_self_contact_and_exact_zeros(squeezed):
    model = squeezed.model
    problem = _StepProblem.at(model, squeezed.state, squeezed.control)
    data, corner, hessians = _parts(model, problem, model.dofs(squeezed.state))
    assert model.assembly.assemble(data.copy(), corner, hessians) is not None
    # Two surface vertices that share no tet (opposite faces of the cube): self-contact.
    surface = model.surface_ids
    positions = model.mesh.rest_positions[surface]
    a, b = int(np.argmin(positions[:, 0])), int(np.argmax(positions[:, 0]))
    size = hessians[0].shape[0]
    extra = sp.csc_matrix(([1.0, 1.0], ([3 * a, 3 * b], [3 * b, 3 * a])), shape=(size, size))
    assert model.assembly.assemble(data.copy(), corner, hessians + [extra]) is None
    interior = np.setdiff1d(np.arange(model.mesh.vertex_count), surface)[0]
    zero = data.copy()
    zero[model.elastic.hessian_pattern[0][3 * interior]] = 0.0  # no contact reaches it
    assert model.assembly.assemble(zero, corner, hessians) is None


def test_steps_are_the_same_with_and_without_the_fixed_pattern(small_box, monkeypatch):
    # SuperLU: PARDISO's last bits depend on what it solved earlier in the process.
    settings = SolverSettings(linear_solver="scipy")

    def squeeze():
        sim = make_sim(small_box, settings=settings)
        trajectory = ProtocolSqueeze(target_force=4.0, steps=3).run(sim)
        result = step(sim.model, sim.state, dataclasses.replace(sim.control, platform=False))
        return trajectory, result

    fast, fast_step = squeeze()
    monkeypatch.setattr(NewtonAssembly, "assemble", lambda self, *args: None)
    general, general_step = squeeze()
    np.testing.assert_array_equal(fast.scalars["newton_iterations"],
                                  general.scalars["newton_iterations"])
    np.testing.assert_array_equal(fast.fields["positions"], general.fields["positions"])
    np.testing.assert_array_equal(fast.grip_force, general.grip_force)
    assert fast_step.iterations == general_step.iterations
    np.testing.assert_array_equal(fast_step.state.positions, general_step.state.positions)


def test_collision_displacements_are_the_sparse_product(squeezed, rng):
    model = squeezed.model
    q = rng.standard_normal(model.elastic.dof_count + 1) * 1e-3
    q[::7] = 0.0
    q[1::11] = -0.0
    np.testing.assert_array_equal(model.collision_displacements(q),
                                  (model.kinematic_map @ q).reshape(-1, 3))
    assert model.collision_displacements(q).shape == (model.contact.vertex_count, 3)

"""Sparse SPD solvers agree with each other and refuse non-PD matrices."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from _fem_meshes import box_grid, deformed
from numpy.typing import NDArray

from softgrasp.fem.inertia import lumped_masses, mass_matrix
from softgrasp.fem.linear_solver import (
    BorderedMatrix,
    BorderedSolver,
    LinearSolveError,
    LinearSolver,
    PardisoSolver,
    add_diagonal,
    available_linear_solvers,
    make_linear_solver,
)
from softgrasp.fem.neohookean import ElasticModel

SOLVERS = available_linear_solvers()


def random_spd(n: int, seed: int) -> sp.csr_matrix:
    rng = np.random.default_rng(seed)
    a = sp.random(n, n, density=0.05, random_state=rng, format="csr")
    return (a @ a.T + 0.1 * sp.eye(n)).tocsr()


def test_scipy_and_cholespy_are_available():
    assert "scipy" in SOLVERS and "cholespy" in SOLVERS


@pytest.mark.parametrize("name", SOLVERS)
def test_solvers_solve_a_random_spd_system(name):
    a = random_spd(120, 0)
    rng = np.random.default_rng(1)
    b = rng.standard_normal(120)
    expected = np.linalg.solve(a.toarray(), b)
    solver = make_linear_solver(name)
    assert isinstance(solver, LinearSolver) and solver.name == name
    x = solver.solve(a, b)
    np.testing.assert_allclose(x, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
    many = solver.solve(a, np.stack([b, 2 * b], axis=1))  # several right-hand sides
    np.testing.assert_allclose(many[:, 1], 2 * expected, rtol=1e-9,
                               atol=1e-9 * np.abs(expected).max())


@pytest.mark.parametrize("name", SOLVERS)
def test_solvers_agree_on_the_shifted_fem_hessian(name):
    mesh = box_grid((3, 3, 4), (0.03, 0.03, 0.04))
    model = ElasticModel(mesh)
    _, gradient, hessian = model.energy_gradient_hessian(deformed(mesh, 0, 0.3))
    # The simulator's Levenberg shift 1e-6 M; plus 1e-2 M here so rigid modes are well posed.
    a = hessian + 1e-2 * mass_matrix(lumped_masses(mesh, 1000.0))
    b = -gradient.ravel()
    reference = make_linear_solver("scipy").solve(a, b)
    x = make_linear_solver(name).solve(a, b)
    np.testing.assert_allclose(x, reference, rtol=0, atol=1e-7 * np.abs(reference).max())
    np.testing.assert_allclose(a @ x, b, rtol=0, atol=1e-8 * np.abs(b).max())


@pytest.mark.parametrize("name", [s for s in SOLVERS if s != "scipy-spsolve"])
def test_non_pd_matrix_raises(name):
    a = random_spd(60, 2) - 5.0 * sp.eye(60)  # indefinite
    with pytest.raises(LinearSolveError, match="positive definite"):
        make_linear_solver(name).solve(a.tocsr(), np.ones(60))
    singular = sp.diags(np.r_[np.ones(10), -1.0, np.ones(5)]).tocsr()
    with pytest.raises(LinearSolveError):
        make_linear_solver(name).solve(singular, np.ones(16))


def test_bad_shapes_and_nan_raise():
    solver = make_linear_solver("auto")
    with pytest.raises(LinearSolveError, match="rhs"):
        solver.solve(sp.eye(4, format="csr"), np.ones(3))
    with pytest.raises(LinearSolveError, match="NaN"):
        solver.solve(sp.eye(4, format="csr"), np.array([1.0, np.nan, 0.0, 0.0]))


def test_make_linear_solver_auto_and_unknown():
    expected = "pardiso" if "pardiso" in SOLVERS else "scipy"
    assert make_linear_solver().name == expected
    assert make_linear_solver("auto").name == expected
    with pytest.raises(ValueError, match="unknown linear solver"):
        make_linear_solver("umfpack")


@pytest.mark.parametrize("name", SOLVERS)
def test_a_solver_is_reusable_across_values_and_patterns(name):
    solver = make_linear_solver(name)
    rng = np.random.default_rng(5)
    a = random_spd(80, 3)
    b = rng.standard_normal(80)
    for matrix in (a, 2.0 * a + sp.eye(80), random_spd(80, 4), a):  # same, same, new pattern
        x = solver.solve(matrix.tocsr(), b)
        np.testing.assert_allclose(matrix @ x, b, rtol=0, atol=1e-9 * np.abs(b).max())
    if name == "scipy-spsolve":  # no positive-definiteness check by design
        return
    # a failure leaves the solver usable
    with pytest.raises(LinearSolveError):
        solver.solve((a - 10.0 * sp.eye(80)).tocsr(), b)
    np.testing.assert_allclose(a @ solver.solve(a, b), b, rtol=0, atol=1e-9 * np.abs(b).max())


def bordered_spd(n: int, touching: NDArray, seed: int) -> sp.csr_matrix:
    """A sparse SPD block with a last row/column coupled only to the ``touching`` rows."""
    rng = np.random.default_rng(seed)
    block = random_spd(n, seed).toarray()
    border = np.zeros(n)
    border[touching] = rng.standard_normal(len(touching))
    corner = border @ np.linalg.solve(block, border) + 0.5  # Schur complement 0.5
    full = np.block([[block, border[:, None]], [border[None, :], np.array([[corner]])]])
    return sp.csr_matrix(full)


@pytest.mark.parametrize("name", [s for s in SOLVERS if s != "scipy-spsolve"])
def test_bordered_solver_matches_a_dense_solve(name):
    solver = BorderedSolver(make_linear_solver(name))
    assert isinstance(solver, LinearSolver) and solver.name == f"{name}-bordered"
    rng = np.random.default_rng(7)
    for touching in (np.array([3, 40, 77]), np.array([5, 6]), np.array([], dtype=int)):
        a = bordered_spd(90, touching, 8)
        b = rng.standard_normal((91, 2))
        expected = np.linalg.solve(a.toarray(), b)
        x = solver.solve(a, b)
        np.testing.assert_allclose(x, expected, rtol=0, atol=1e-9 * np.abs(expected).max())
        np.testing.assert_allclose(solver.solve(a, b[:, 0]), expected[:, 0], rtol=0,
                                   atol=1e-9 * np.abs(expected).max())


@pytest.mark.parametrize("name", [s for s in SOLVERS if s != "scipy-spsolve"])
def test_bordered_solver_refuses_a_non_pd_border(name):
    a = bordered_spd(60, np.array([1, 2, 30]), 9).tolil()
    a[60, 60] -= 0.6  # Schur complement 0.5 - 0.6 < 0 while the block stays PD
    assert np.linalg.eigvalsh(a.toarray()).min() < 0
    with pytest.raises(LinearSolveError, match="Schur complement"):
        BorderedSolver(make_linear_solver(name)).solve(a.tocsr(), np.ones(61))


@pytest.mark.skipif("pardiso" not in SOLVERS,
                    reason="pypardiso is installed only on x86-64 (pyproject)")
def test_bordered_pardiso_keeps_its_analysis_when_only_the_border_changes():
    inner = make_linear_solver("pardiso")
    solver = BorderedSolver(inner)
    b = np.ones(81)
    for touching in ([1, 2], [10, 50, 70], [3]):  # contacts come and go
        a = bordered_spd(80, np.array(touching), 11)
        np.testing.assert_allclose(a @ solver.solve(a, b), b, rtol=0, atol=1e-9)
    assert inner.analyses == 1
    plain = make_linear_solver("pardiso")
    for touching in ([1, 2], [10, 50, 70]):
        plain.solve(bordered_spd(80, np.array(touching), 11), b)
    assert plain.analyses == 2  # the full matrix's pattern changed


def bordered_parts(a: sp.csr_matrix) -> BorderedMatrix:
    """The parts of a bordered matrix (full CSR with a last row and column)."""
    a = a.tocsr()
    m = a.shape[0] - 1
    block = a[:m, :m].tocsr()
    block.sort_indices()
    return BorderedMatrix(block, a[m, :m].toarray().ravel(), float(a[m, m]))


def test_bordered_matrix_converts_back_to_the_full_matrix():
    a = bordered_spd(50, np.array([2, 9, 40]), 12)
    parts = bordered_parts(a)
    assert parts.shape == (51, 51)
    full = parts.tocsr()
    assert full.has_canonical_format
    np.testing.assert_array_equal(full.toarray(), a.toarray())
    assert full.nnz == a.nnz  # zero border entries are not stored


@pytest.mark.parametrize("name", [s for s in SOLVERS if s != "scipy-spsolve"])
def test_bordered_solver_takes_the_parts_with_the_same_result(name):
    rng = np.random.default_rng(13)
    for touching in (np.array([3, 40, 77]), np.array([], dtype=int)):
        a = bordered_spd(90, touching, 8)
        b = rng.standard_normal(91)
        full = BorderedSolver(make_linear_solver(name)).solve(a, b)
        parts = bordered_parts(a)
        # To the last bit: the same arithmetic on the same numbers.
        np.testing.assert_array_equal(BorderedSolver(make_linear_solver(name)).solve(parts, b),
                                      full)
        # Any other solver takes the parts as the full matrix.
        np.testing.assert_allclose(make_linear_solver(name).solve(parts, b), full, rtol=0,
                                   atol=1e-9 * np.abs(full).max())


def test_bordered_parts_with_nan_raise():
    parts = bordered_parts(bordered_spd(20, np.array([1]), 3))
    bad = BorderedMatrix(parts.block, np.full(20, np.nan), parts.corner)
    with pytest.raises(LinearSolveError, match="NaN"):
        BorderedSolver(make_linear_solver("auto")).solve(bad, np.ones(21))


@pytest.mark.skipif("pardiso" not in SOLVERS,
                    reason="pypardiso is installed only on x86-64 (pyproject)")
def test_pardiso_solves_from_the_upper_triangle_alone():
    a = random_spd(70, 21)
    b = np.random.default_rng(2).standard_normal((70, 2))
    upper = sp.triu(a, format="csr")
    upper.sort_indices()
    upper.indices = upper.indices.astype(np.int32)
    upper.indptr = upper.indptr.astype(np.int32)
    for array in (upper.indptr, upper.indices):
        array.flags.writeable = False  # a fixed pattern: the comparison is skipped
    solver = make_linear_solver("pardiso")
    assert isinstance(solver, PardisoSolver)
    expected = make_linear_solver("pardiso").solve(a, b)
    np.testing.assert_array_equal(solver.solve_upper(upper, b), expected)
    np.testing.assert_array_equal(solver.solve_upper(upper, b), expected)
    assert solver.analyses == 1
    with pytest.raises(LinearSolveError, match="NaN"):
        solver.solve_upper(upper, np.full((70, 2), np.nan))
    with pytest.raises(LinearSolveError, match="not fit"):
        solver.solve_upper(upper, np.ones(69))


def test_add_diagonal_keeps_the_kind_and_leaves_the_input_alone():
    rng = np.random.default_rng(21)
    a = bordered_spd(40, np.array([4, 30]), 14)
    d = rng.uniform(0.5, 2.0, 41)
    expected = (a + sp.diags(d)).toarray()
    before = a.toarray()
    shifted = add_diagonal(a, d)
    np.testing.assert_array_equal(shifted.toarray(), expected)
    np.testing.assert_array_equal(a.toarray(), before)
    parts = bordered_parts(a)
    upper = sp.triu(parts.block, format="csr")
    upper.sort_indices()
    parts = BorderedMatrix(parts.block, parts.border, parts.corner, upper)
    moved = add_diagonal(parts, d)
    assert isinstance(moved, BorderedMatrix)
    np.testing.assert_array_equal(moved.tocsr().toarray(), expected)
    np.testing.assert_array_equal(moved.upper.toarray(), np.triu(expected[:40, :40]))
    np.testing.assert_array_equal(parts.tocsr().toarray(), before)
    # A matrix without stored diagonal entries takes the sparse sum.
    off = sp.csr_matrix(np.array([[0.0, 1.0], [1.0, 0.0]]))
    np.testing.assert_array_equal(add_diagonal(off, [2.0, 3.0]).toarray(), [[2, 1], [1, 3]])

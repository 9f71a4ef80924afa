"""Stable Neo-Hookean kernel: finite differences, projection, rest state, invariances, stress."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import scipy.sparse as sp
from _fem_meshes import box_grid, deformed
from hypothesis import example, given, settings
from hypothesis import strategies as st

from softgrasp.errors import InvalidInputError
from softgrasp.fem.material import Material
from softgrasp.fem.neohookean import ElasticModel, von_mises_stress
from softgrasp.geometry.mesh import TetMesh

# Levi-Civita symbol, for the exact second derivative of det F.
_EPS = np.zeros((3, 3, 3))
for _a, _b, _c in [(0, 1, 2), (1, 2, 0), (2, 0, 1)]:
    _EPS[_a, _b, _c], _EPS[_a, _c, _b] = 1.0, -1.0


def reference_element_hessians(model: ElasticModel, positions, *, project: bool):
    """NumPy reference: the 9x9 Hessian in F from the invariants, ``eigh``-clamped, mapped by G.

    Independent of the kernel's SVD and analytic eigen-system. vec(F) is row-major (F_ij -> 3i+j).
    """
    lam, mu, alpha = model.material.stable_neohookean
    f = model.deformation_gradients(positions)  # (m, 3, 3)
    m = len(f)
    ic = np.einsum("mij,mij->m", f, f)
    j = np.linalg.det(f)
    cof = np.stack([np.cross(f[:, 1], f[:, 2]), np.cross(f[:, 2], f[:, 0]),
                    np.cross(f[:, 0], f[:, 1])], axis=1)  # dJ/dF
    fv, gv = f.reshape(m, 9), cof.reshape(m, 9)
    h3 = np.einsum("ikp,jlq,Mpq->Mijkl", _EPS, _EPS, f).reshape(m, 9, 9)  # d2J/dF_ij dF_kl
    h = (mu * (1 - 1 / (ic + 1)))[:, None, None] * np.eye(9)
    h += (2 * mu / (ic + 1) ** 2)[:, None, None] * fv[:, :, None] * fv[:, None, :]
    h += lam * gv[:, :, None] * gv[:, None, :]
    h += (lam * (j - alpha))[:, None, None] * h3
    if project:
        w, v = np.linalg.eigh(h)
        h = (v * np.maximum(w, 0.0)[:, None, :]) @ np.swapaxes(v, 1, 2)
    # G: dF_ij / dx_(a, r) = delta_ir * d[a, j], d = [-colsum(Dm^-1); Dm^-1].
    dmi = model.dm_inv
    d = np.concatenate([-dmi.sum(axis=1, keepdims=True), dmi], axis=1)  # (m, 4, 3)
    g = np.einsum("ir,maj->mijar", np.eye(3), d).reshape(m, 9, 12)
    return model.rest_volumes[:, None, None] * np.swapaxes(g, 1, 2) @ h @ g


def linear_elastic_stiffness(x: np.ndarray, youngs: float, nu: float) -> np.ndarray:
    """Textbook linear-elastic stiffness V B^T D B of one tet (Voigt notation), (12, 12)."""
    dm = (x[1:] - x[0]).T
    volume = np.linalg.det(dm) / 6.0
    grads = np.linalg.inv(dm)  # row a: gradient of shape function a + 1 [1/m]
    dn = np.vstack([-grads.sum(axis=0), grads])  # (4, 3): gradient of each shape function
    b = np.zeros((6, 12))
    for a in range(4):
        nx, ny, nz = dn[a]
        b[:, 3 * a:3 * a + 3] = [[nx, 0, 0], [0, ny, 0], [0, 0, nz],
                                 [ny, nx, 0], [0, nz, ny], [nz, 0, nx]]
    c = youngs / ((1 + nu) * (1 - 2 * nu))
    dmat = c * np.array([[1 - nu, nu, nu, 0, 0, 0], [nu, 1 - nu, nu, 0, 0, 0],
                         [nu, nu, 1 - nu, 0, 0, 0], [0, 0, 0, (1 - 2 * nu) / 2, 0, 0],
                         [0, 0, 0, 0, (1 - 2 * nu) / 2, 0], [0, 0, 0, 0, 0, (1 - 2 * nu) / 2]])
    return volume * b.T @ dmat @ b


def central_difference_gradient(fun, x, h):
    out = np.zeros_like(x)
    for idx in np.ndindex(*x.shape):
        dx = np.zeros_like(x)
        dx[idx] = h
        out[idx] = (fun(x + dx) - fun(x - dx)) / (2 * h)
    return out


def random_rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


# -- rest state -------------------------------------------------------------------------------


@pytest.mark.parametrize("mesh_name", ["cube_mesh", "grid_mesh", "single_tet_mesh"])
def test_rest_state_has_zero_energy_gradient_and_stress(mesh_name, request, material):
    mesh = request.getfixturevalue(mesh_name)
    model = ElasticModel(mesh, material)
    x0 = mesh.rest_positions
    energy, gradient = model.energy_gradient(x0)
    force_scale = material.youngs_modulus * mesh.volume ** (2 / 3)
    assert abs(energy) <= 1e-12 * material.youngs_modulus * mesh.volume
    assert np.abs(gradient).max() <= 1e-12 * force_scale
    assert np.abs(model.tet_energies(x0)).max() <= 1e-12 * material.youngs_modulus * mesh.volume
    assert np.abs(model.first_piola(x0)).max() <= 1e-12 * material.youngs_modulus
    assert np.abs(model.cauchy_stress(x0)).max() <= 1e-12 * material.youngs_modulus
    assert np.abs(model.von_mises(x0)).max() <= 1e-12 * material.youngs_modulus
    assert model.min_jacobian(x0) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("nu", [-0.5, 0.0, 0.3, 0.45, 0.49])
def test_rest_tangent_equals_linear_elasticity(single_tet_mesh, nu):
    material = Material(youngs_modulus=3e5, poisson_ratio=nu)
    model = ElasticModel(single_tet_mesh, material)
    expected = linear_elastic_stiffness(single_tet_mesh.rest_positions, 3e5, nu)
    for project in (False, True):  # the rest tangent is PSD, so projection must not change it
        got = model.element_hessians(single_tet_mesh.rest_positions, project=project)[0]
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-10 * np.abs(expected).max())


def test_global_rest_hessian_is_the_assembled_linear_stiffness(grid_mesh, material):
    model = ElasticModel(grid_mesh, material)
    _, _, hessian = model.energy_gradient_hessian(grid_mesh.rest_positions)
    n = model.dof_count
    expected = np.zeros((n, n))
    for tet in grid_mesh.tets:
        dofs = (3 * tet[:, None] + np.arange(3)).ravel()
        k = linear_elastic_stiffness(grid_mesh.rest_positions[tet], material.youngs_modulus,
                                     material.poisson_ratio)
        expected[np.ix_(dofs, dofs)] += k
    got = hessian.toarray()
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-10 * np.abs(expected).max())


# -- finite differences -----------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gradient_matches_central_differences(grid_model, seed):
    x = deformed(grid_model.mesh, seed)
    _, gradient = grid_model.energy_gradient(x)
    fd = central_difference_gradient(grid_model.energy, x, 1e-7)
    np.testing.assert_allclose(gradient, fd, rtol=0, atol=1e-6 * np.abs(gradient).max())
    # energy_gradient_hessian returns the same energy and gradient
    energy2, gradient2, _ = grid_model.energy_gradient_hessian(x)
    assert energy2 == pytest.approx(grid_model.energy(x), rel=1e-13)
    assert grid_model.tet_energies(x).sum() == pytest.approx(grid_model.energy(x), rel=1e-13)
    np.testing.assert_allclose(gradient2, gradient, rtol=0, atol=1e-13 * np.abs(gradient).max())


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_exact_hessian_matches_central_differences_of_the_gradient(grid_model, seed):
    x = deformed(grid_model.mesh, seed)
    _, _, hessian = grid_model.energy_gradient_hessian(x, project=False)
    h = 1e-7
    n = grid_model.dof_count
    fd = np.zeros((n, n))
    for i in range(n):
        dx = np.zeros(n)
        dx[i] = h
        dx = dx.reshape(-1, 3)
        fd[:, i] = (grid_model.energy_gradient(x + dx)[1]
                    - grid_model.energy_gradient(x - dx)[1]).ravel() / (2 * h)
    dense = hessian.toarray()
    np.testing.assert_allclose(dense, fd, rtol=0, atol=1e-6 * np.abs(dense).max())


def test_gradient_and_hessian_at_inverted_tets_are_finite_and_consistent(single_tet_mesh):
    model = ElasticModel(single_tet_mesh, Material())
    x = single_tet_mesh.rest_positions.copy()
    x[3, 2] = -0.5 * x[3, 2]  # push the apex through the base: J < 0
    assert model.min_jacobian(x) < 0
    energy, gradient, hessian = model.energy_gradient_hessian(x, project=False)
    assert np.isfinite(energy) and np.isfinite(gradient).all()
    assert np.isfinite(hessian.data).all()
    fd = central_difference_gradient(model.energy, x, 1e-8)
    np.testing.assert_allclose(gradient, fd, rtol=0, atol=1e-6 * np.abs(gradient).max())
    projected = model.energy_gradient_hessian(x)[2].toarray()
    w = np.linalg.eigvalsh(projected)
    assert w.min() >= -1e-9 * w.max()
    stress = model.cauchy_stress(x)
    assert np.isnan(stress).all() and np.isnan(model.von_mises(x)).all()


# -- projection -------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
@pytest.mark.parametrize("scale", [0.05, 0.3, 1.0])
def test_projected_hessian_is_symmetric_psd(grid_model, seed, scale):
    x = deformed(grid_model.mesh, seed, scale)
    _, _, hessian = grid_model.energy_gradient_hessian(x)
    dense = hessian.toarray()
    np.testing.assert_array_equal(dense, dense.T)
    w = np.linalg.eigvalsh(dense)
    assert w.min() >= -1e-9 * w.max()
    elements = grid_model.element_hessians(x)
    we = np.linalg.eigvalsh(elements)
    assert (we.min(axis=1) >= -1e-9 * we.max(axis=1)).all()


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
@pytest.mark.parametrize("scale", [0.02, 0.3, 1.0])
@pytest.mark.parametrize("project", [True, False])
def test_analytic_eigensystem_matches_eigh_reference(grid_model, seed, scale, project):
    x = deformed(grid_model.mesh, seed, scale)
    got = grid_model.element_hessians(x, project=project)
    expected = reference_element_hessians(grid_model, x, project=project)
    tol = 1e-12 * np.abs(expected).max(axis=(1, 2))[:, None, None]
    assert (np.abs(got - expected) <= tol).all()


@pytest.mark.parametrize(
    "f",
    [
        np.eye(3),  # triple singular value
        np.diag([1.2, 1.2, 0.8]),  # double singular value
        np.diag([0.5, 1.0, -0.3]),  # inverted
        np.diag([1e-9, 1.0, 1.0]),  # nearly collapsed
        np.diag([1.0, 1.0, -1.0]),  # reflected, repeated |s|
        np.zeros((3, 3)),  # fully collapsed
        np.outer([1.0, 2.0, 0.5], [0.3, -1.0, 2.0]),  # rank one
    ],
    ids=["identity", "double", "inverted", "collapsed", "reflected", "zero", "rank-one"],
)
@pytest.mark.parametrize("project", [True, False])
def test_analytic_eigensystem_handles_degenerate_singular_values(single_tet_mesh, f, project):
    rng = np.random.default_rng(7)
    r1, r2 = random_rotation(rng), random_rotation(rng)
    model = ElasticModel(single_tet_mesh, Material())
    x0 = single_tet_mesh.rest_positions
    x = x0 @ (r1 @ f @ r2).T  # F = r1 f r2 exactly (affine map of a linear element)
    got = model.element_hessians(x, project=project)
    expected = reference_element_hessians(model, x, project=project)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12 * np.abs(expected).max())


def test_projected_equals_exact_where_element_hessians_are_pd(grid_model):
    # Twist eigenvalues are zero at rest and positive under dilation, so a stretched, noisy
    # state has a mix of PD and indefinite elements.
    rng = np.random.default_rng(4)
    x0 = grid_model.mesh.rest_positions
    x = 1.05 * x0 + 1e-3 * rng.standard_normal(x0.shape)
    exact = grid_model.element_hessians(x, project=False)
    projected = grid_model.element_hessians(x, project=True)
    w = np.linalg.eigvalsh(exact)
    scale = np.abs(exact).max(axis=(1, 2))
    pd = w[:, 0] >= -1e-10 * w[:, -1]  # PSD up to rounding (translations are null modes)
    assert 10 <= pd.sum() < len(pd)
    diff = np.abs(projected - exact).max(axis=(1, 2))
    assert (diff[pd] <= 1e-10 * scale[pd]).all()
    assert (diff[~pd] > 1e-10 * scale[~pd]).all()
    # ... and the global matrices agree when every element is PSD
    x_all = 1.05 * x0 + 1e-6 * rng.standard_normal(x0.shape)
    w_all = np.linalg.eigvalsh(grid_model.element_hessians(x_all, project=False))
    assert (w_all[:, 0] >= -1e-10 * w_all[:, -1]).all()
    a = grid_model.energy_gradient_hessian(x_all, project=True)[2].toarray()
    b = grid_model.energy_gradient_hessian(x_all, project=False)[2].toarray()
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-10 * np.abs(b).max())


def test_hessian_pattern_is_canonical_and_fixed(grid_model):
    x1 = deformed(grid_model.mesh, 0)
    x2 = deformed(grid_model.mesh, 1, 0.5)
    h1 = grid_model.energy_gradient_hessian(x1)[2]
    h2 = grid_model.energy_gradient_hessian(x2)[2]
    assert isinstance(h1, sp.csr_matrix) and h1.shape == (grid_model.dof_count,) * 2
    assert h1.has_canonical_format
    np.testing.assert_array_equal(h1.indices, h2.indices)
    np.testing.assert_array_equal(h1.indptr, h2.indptr)
    check = h1.copy()
    check.has_canonical_format = False
    check.sum_duplicates()
    np.testing.assert_array_equal(check.indices, h1.indices)
    h1.data[:] = 0.0  # callers may modify the returned matrix without touching the model
    h3 = grid_model.energy_gradient_hessian(x2)[2]
    np.testing.assert_array_equal(h3.toarray(), h2.toarray())


def reference_pattern(model: ElasticModel):
    """The Hessian pattern from all 144 DOF pairs of every tet (the direct construction)."""
    n_dof = model.dof_count
    tets = np.asarray(model.mesh.tets, dtype=np.int64)
    dofs = (3 * tets[:, :, None] + np.arange(3)).reshape(-1, 12)
    keys = (np.repeat(dofs, 12, axis=1) * n_dof + np.tile(dofs, (1, 12))).ravel()
    unique, inverse = np.unique(keys, return_inverse=True)
    indptr = np.zeros(n_dof + 1, dtype=np.int64)
    np.cumsum(np.bincount(unique // n_dof, minlength=n_dof), out=indptr[1:])
    return indptr, unique % n_dof, inverse.reshape(-1, 144)


def slots(model: ElasticModel):
    """The CSR slot of every entry (12 i + k) of every tet's block, from the model's ranks."""
    indptr, _, rank = model._pattern
    tets = np.asarray(model.mesh.tets, dtype=np.int64)
    i = np.arange(144) // 12
    k = np.arange(144) % 12
    a = tets[:, i // 3]                                          # (m, 144) row vertex
    return indptr[3 * a + i % 3] + 3 * rank[:, 4 * (i // 3) + k // 3] + k % 3


@pytest.mark.parametrize("mesh_fixture", ["cube_mesh", "grid_mesh", "single_tet_mesh"])
def test_hessian_pattern_is_the_set_of_dof_pairs_sharing_a_tet(mesh_fixture, request):
    mesh = request.getfixturevalue(mesh_fixture)
    model = ElasticModel(mesh)
    indptr, indices, rank = model._pattern
    expected = reference_pattern(model)
    np.testing.assert_array_equal(indptr, expected[0])
    np.testing.assert_array_equal(indices, expected[1])
    np.testing.assert_array_equal(slots(model), expected[2])
    assert model.hessian_pattern[0] is indptr and not indices.flags.writeable


def test_hessian_pattern_of_an_unstructured_mesh():
    # Vertices numbered at random, tets of very different valence: a gmsh-like pattern.
    rng = np.random.default_rng(3)
    mesh = box_grid((3, 2, 2), (0.03, 0.02, 0.02))
    order = rng.permutation(mesh.vertex_count)
    inverse = np.argsort(order)
    shuffled = TetMesh(mesh.rest_positions[order], inverse[np.asarray(mesh.tets)])
    model = ElasticModel(shuffled)
    indptr, indices, expected = reference_pattern(model)
    np.testing.assert_array_equal(model.hessian_pattern[0], indptr)
    np.testing.assert_array_equal(model.hessian_pattern[1], indices)
    np.testing.assert_array_equal(slots(model), expected)


def test_hessian_data_is_the_matrix_data(grid_model):
    x = deformed(grid_model.mesh, 2, 0.3)
    value, grad, hessian = grid_model.energy_gradient_hessian(x)
    value2, grad2, data = grid_model.energy_gradient_hessian_data(x)
    assert value2 == value
    np.testing.assert_array_equal(grad2, grad)
    np.testing.assert_array_equal(data, hessian.data)
    np.testing.assert_array_equal(hessian.indices, grid_model.hessian_pattern[1])


# -- invariances --------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_energy_is_invariant_under_rigid_motion(grid_model, seed):
    rng = np.random.default_rng(100 + seed)
    x = deformed(grid_model.mesh, seed)
    rotation, offset = random_rotation(rng), rng.standard_normal(3)
    y = x @ rotation.T + offset
    e_x, g_x = grid_model.energy_gradient(x)
    e_y, g_y = grid_model.energy_gradient(y)
    assert e_y == pytest.approx(e_x, rel=1e-12)
    np.testing.assert_allclose(g_y, g_x @ rotation.T, rtol=0, atol=1e-11 * np.abs(g_x).max())
    np.testing.assert_allclose(grid_model.tet_energies(y), grid_model.tet_energies(x),
                               rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(grid_model.von_mises(y), grid_model.von_mises(x), rtol=1e-10)
    # rigid motion of the rest shape: zero energy and forces
    z = grid_model.mesh.rest_positions @ rotation.T + offset
    assert abs(grid_model.energy(z)) <= 1e-12 * grid_model.material.youngs_modulus * 1e-4
    assert np.abs(grid_model.energy_gradient(z)[1]).max() <= 1e-9


def test_elastic_forces_sum_to_zero(grid_model):
    x = deformed(grid_model.mesh, 3, 0.3)
    _, gradient = grid_model.energy_gradient(x)
    scale = np.abs(gradient).max()
    np.testing.assert_allclose(gradient.sum(axis=0), 0.0, atol=1e-12 * scale * len(x))
    torque = np.cross(x, gradient).sum(axis=0)  # internal forces exert no net torque
    np.testing.assert_allclose(torque, 0.0, atol=1e-12 * scale * len(x))


# -- stress ----------------------------------------------------------------------------------


def test_von_mises_formula():
    s = 1234.5
    np.testing.assert_allclose(von_mises_stress(np.diag([s, 0.0, 0.0])), s)
    np.testing.assert_allclose(von_mises_stress(np.diag([0.0, -s, 0.0])), s)
    np.testing.assert_allclose(von_mises_stress(s * np.eye(3)), 0.0, atol=1e-12)
    shear = np.zeros((3, 3))
    shear[0, 1] = shear[1, 0] = s
    np.testing.assert_allclose(von_mises_stress(shear), np.sqrt(3) * s)
    batch = np.stack([np.diag([s, 0, 0]), shear])
    np.testing.assert_allclose(von_mises_stress(batch[None]), [[s, np.sqrt(3) * s]])


def test_uniaxial_small_strain_gives_the_linear_uniaxial_stress(grid_mesh):
    material = Material(youngs_modulus=2e5, poisson_ratio=0.3)
    model = ElasticModel(grid_mesh, material)
    strain = 1e-6
    f = np.diag([1 + strain, 1 - 0.3 * strain, 1 - 0.3 * strain])
    x = grid_mesh.rest_positions @ f.T
    sigma = model.cauchy_stress(x)
    expected = material.youngs_modulus * strain
    np.testing.assert_allclose(sigma[:, 0, 0], expected, rtol=1e-5)
    np.testing.assert_allclose(sigma[:, 1, 1], 0.0, atol=1e-5 * expected)
    np.testing.assert_allclose(model.von_mises(x), expected, rtol=1e-5)
    p = model.first_piola(x)
    np.testing.assert_allclose(p[:, 0, 0], expected, rtol=1e-5)
    np.testing.assert_allclose(model.jacobians(x), np.linalg.det(f), rtol=1e-14)


def test_first_piola_is_the_energy_density_derivative(single_tet_mesh, material):
    model = ElasticModel(single_tet_mesh, material)
    rng = np.random.default_rng(3)
    f = np.eye(3) + 0.3 * rng.standard_normal((3, 3))
    x0 = single_tet_mesh.rest_positions

    def density(f_):
        return model.energy(x0 @ f_.T) / single_tet_mesh.volume

    fd = central_difference_gradient(density, f, 1e-7)
    got = model.first_piola(x0 @ f.T)[0]
    np.testing.assert_allclose(got, fd, rtol=0, atol=1e-6 * np.abs(got).max())
    np.testing.assert_allclose(model.deformation_gradients(x0 @ f.T)[0], f, atol=1e-13)


# -- input checks ---------------------------------------------------------------------------


def test_wrong_positions_shape_is_rejected(grid_model):
    with pytest.raises(InvalidInputError, match=r"\(36, 3\)"):
        grid_model.energy(np.zeros((35, 3)))


def test_default_material_and_larger_grid(material):
    mesh = box_grid((3, 2, 2), (0.03, 0.02, 0.02))
    model = ElasticModel(mesh)
    assert model.material == Material()
    x = deformed(mesh, 0, 0.1)
    e, g, h = model.energy_gradient_hessian(x)
    assert e > 0 and g.shape == (mesh.vertex_count, 3)
    assert model.hessian_nnz == h.nnz
    assert isinstance(mesh, TetMesh)


@settings(max_examples=60, deadline=None)
@given(
    # Entries rounded to 1e-6: sub-denormal-scale F (|F| ~ 1e-80, Hessians ~ 1e-156) are no
    # deformation gradient a mesh can have, and there the two computations part at round-off.
    entries=st.lists(st.floats(-2.0, 2.0, allow_nan=False).map(lambda v: round(v, 6)),
                     min_size=9, max_size=9),
    project=st.booleans(),
)
# A singular F with a 1e-6 entry: the analytic invariants and eigh part by 7e-11 of the largest
# entry there (cancellation in the invariants of a rank-deficient F), so the bound is 1e-9.
@example(entries=[0.0, 0.0, 0.0, 0.0, 1e-06, 0.0, 1.0, 1.0, 1.0], project=False)
def test_analytic_eigensystem_matches_eigh_for_arbitrary_f(entries, project):
    mesh = TetMesh(np.array([[0.0, 0, 0], [0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.01]]),
                   np.array([[0, 1, 2, 3]]))
    model = ElasticModel(mesh, Material())
    f = np.array(entries).reshape(3, 3)
    x = mesh.rest_positions @ f.T
    got = model.element_hessians(x, project=project)
    expected = reference_element_hessians(model, x, project=project)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9 * np.abs(expected).max())


def test_model_pickles_for_worker_processes(grid_model):
    x = deformed(grid_model.mesh, 0)
    clone = pickle.loads(pickle.dumps(grid_model))
    assert clone.energy(x) == grid_model.energy(x)
    np.testing.assert_array_equal(clone.energy_gradient_hessian(x)[2].toarray(),
                                  grid_model.energy_gradient_hessian(x)[2].toarray())


def test_diagonal_positions_index_the_hessian_diagonal():
    mesh = box_grid((2, 2, 3), (0.02, 0.02, 0.03))
    model = ElasticModel(mesh)
    _, _, hessian = model.energy_gradient_hessian(deformed(mesh, 0, 0.2))
    np.testing.assert_array_equal(hessian.data[model.diagonal_positions], hessian.diagonal())
    assert len(model.diagonal_positions) == model.dof_count

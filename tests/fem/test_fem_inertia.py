"""Lumped masses, implicit-Euler inertia term and body loads."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from _fem_meshes import deformed

from softgrasp.constants import GRAVITY
from softgrasp.errors import InvalidInputError
from softgrasp.fem.inertia import (
    STANDARD_GRAVITY,
    EnergyInertia,
    body_acceleration,
    gravity_energy,
    gravity_gradient,
    lumped_masses,
    mass_matrix,
)


@pytest.mark.parametrize("mesh_name", ["cube_mesh", "grid_mesh", "single_tet_mesh"])
def test_lumped_masses_sum_to_rho_v(mesh_name, request):
    mesh = request.getfixturevalue(mesh_name)
    masses = lumped_masses(mesh, 1000.0)
    assert masses.shape == (mesh.vertex_count,) and (masses > 0).all()
    assert masses.sum() == pytest.approx(1000.0 * mesh.volume, rel=1e-14)
    # lumped masses reproduce the centre of mass of the uniform body exactly for linear tets
    np.testing.assert_allclose(masses @ mesh.rest_positions / masses.sum(),
                               mesh.center_of_mass(), rtol=0, atol=1e-15)


@pytest.mark.parametrize("density", [0.0, -1.0, np.nan])
def test_lumped_masses_reject_bad_density(cube_mesh, density):
    with pytest.raises(InvalidInputError, match="density"):
        lumped_masses(cube_mesh, density)


def test_inertia_value_gradient_hessian(grid_mesh):
    masses = lumped_masses(grid_mesh, 1000.0)
    rng = np.random.default_rng(0)
    x_prev = deformed(grid_mesh, 0)
    v_prev = rng.standard_normal(x_prev.shape)
    h = 1e-2
    term = EnergyInertia.from_state(masses, h, x_prev, v_prev)
    np.testing.assert_allclose(term.predicted_positions, x_prev + h * v_prev)
    x = deformed(grid_mesh, 1)
    d = x - term.predicted_positions
    assert term.value(x) == pytest.approx(0.5 / h**2 * np.sum(masses[:, None] * d * d), rel=1e-14)
    assert term.value(term.predicted_positions) == 0.0
    # central differences (the energy is quadratic: exact up to rounding)
    eps = 1e-6
    fd = np.zeros_like(x)
    for idx in np.ndindex(*x.shape):
        dx = np.zeros_like(x)
        dx[idx] = eps
        fd[idx] = (term.value(x + dx) - term.value(x - dx)) / (2 * eps)
    g = term.gradient(x)
    np.testing.assert_allclose(g, fd, rtol=0, atol=1e-6 * np.abs(g).max())
    hess = term.hessian(x)
    assert isinstance(hess, sp.csr_matrix) and hess.shape == (x.size, x.size)
    np.testing.assert_allclose(hess.diagonal(), np.repeat(masses, 3) / h**2)
    np.testing.assert_allclose(hess @ d.ravel(), g.ravel(), rtol=1e-13)
    np.testing.assert_allclose(mass_matrix(masses).diagonal(), np.repeat(masses, 3))
    np.testing.assert_allclose(term.velocities(x, x_prev), (x - x_prev) / h)


def test_inertia_with_folded_gravity_has_the_gravity_gradient(grid_mesh):
    masses = lumped_masses(grid_mesh, 1000.0)
    x = grid_mesh.rest_positions
    h = 1e-3
    with_g = EnergyInertia.from_state(masses, h, x, np.zeros_like(x), acceleration=STANDARD_GRAVITY)
    without = EnergyInertia.from_state(masses, h, x, np.zeros_like(x))
    y = deformed(grid_mesh, 2)
    # folding g into x_hat = adding the body load term (up to a constant)
    np.testing.assert_allclose(with_g.gradient(y),
                               without.gradient(y) + gravity_gradient(masses, STANDARD_GRAVITY),
                               rtol=1e-10, atol=1e-12)


def test_inertia_rejects_bad_inputs(cube_mesh):
    masses = lumped_masses(cube_mesh, 1000.0)
    x = cube_mesh.rest_positions
    with pytest.raises(InvalidInputError, match="time_step"):
        EnergyInertia(masses, 0.0, x)
    with pytest.raises(InvalidInputError, match="predicted_positions"):
        EnergyInertia(masses, 1e-3, x[:-1])
    with pytest.raises(InvalidInputError, match="masses"):
        EnergyInertia(-masses, 1e-3, x)


def test_gravity_energy_and_gradient(grid_mesh):
    masses = lumped_masses(grid_mesh, 1000.0)
    a = body_acceleration(STANDARD_GRAVITY, [1.0, 0.0, 2.0])
    np.testing.assert_allclose(a, [-1.0, 0.0, -GRAVITY - 2.0])
    assert GRAVITY == 9.81  # DefGraspSim's value (softgrasp.constants)
    x = deformed(grid_mesh, 0)
    e = gravity_energy(x, masses, a)
    assert e == pytest.approx(-float(np.sum(masses[:, None] * x * a)), rel=1e-14)
    g = gravity_gradient(masses, a)
    d = np.random.default_rng(1).standard_normal(x.shape)
    assert gravity_energy(x + d, masses, a) - e == pytest.approx(float(np.sum(g * d)), rel=1e-12)
    # the load is the weight: total force -sum(gradient) = m (g - a)
    np.testing.assert_allclose(-g.sum(axis=0), masses.sum() * a, rtol=1e-14)
    # lifting the body against gravity raises the energy by m g h
    lift = gravity_energy(x + [0, 0, 0.1], masses, STANDARD_GRAVITY) - \
        gravity_energy(x, masses, STANDARD_GRAVITY)
    assert lift == pytest.approx(masses.sum() * GRAVITY * 0.1, rel=1e-12)
    with pytest.raises(InvalidInputError, match="acceleration"):
        gravity_gradient(masses, [0.0, 9.8])

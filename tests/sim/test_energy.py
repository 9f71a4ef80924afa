"""Finite-difference checks of the whole step energy and the rest state."""

from __future__ import annotations

import dataclasses

import ipctk
import numpy as np
import pytest

from softgrasp.constants import GRAVITY
from softgrasp.sim import DisplacementDrive, ForceDrive, ProtocolSqueeze, SolverSettings
from softgrasp.sim.step import _StepProblem
from softgrasp.sim.threads import configure_threads

from .conftest import make_sim

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def single_thread_squeeze(small_box):
    """A squeezed box with ipctk on one thread: its collision sets are then deterministic (with
    more threads a near-zero-weight correction pair may come and go between builds)."""
    threads = ipctk.get_num_threads()
    configure_threads(ipc_threads=1)
    sim = make_sim(small_box)
    ProtocolSqueeze(target_force=4.0, steps=3).run(sim)
    yield sim
    ipctk.set_num_threads(threads)


@pytest.mark.parametrize("drive", [DisplacementDrive(2e-4), ForceDrive(3.0)],
                         ids=["displacement", "force"])
def test_total_energy_gradient_matches_central_differences(single_thread_squeeze, drive, rng):
    sim = single_thread_squeeze
    model = sim.model
    # Off-equilibrium: friction lagged at the squeezed state, evaluated away from it.
    problem = _StepProblem.at(model, sim.state, dataclasses.replace(sim.control, drive=drive))
    q0 = model.dofs(sim.state)
    q = q0 + 2e-6 * rng.standard_normal(q0.shape)
    energy, gradient, matrix = problem.energy_gradient_hessian(q)
    hessian = matrix.tocsr()  # a BorderedMatrix (or a CSR matrix off the fixed pattern)
    assert problem.contact.collision_count(problem.collision_positions(q)) > 0
    for _ in range(3):
        direction = rng.standard_normal(q.shape)
        h = 1e-9  # the default barrier's pressure rises over ~1 um of gap (engine.md#barrier-rule)
        fd = (problem.energy(q + h * direction) - problem.energy(q - h * direction)) / (2 * h)
        exact = float(gradient @ direction)
        assert fd == pytest.approx(exact, rel=1e-5, abs=1e-9)  # measured: ~1e-6 (h limited)
    # The PSD-projected, shifted Hessian is symmetric positive definite.
    dense_direction = rng.standard_normal(q.shape)
    assert float(dense_direction @ (hessian @ dense_direction)) > 0
    assert abs(hessian - hessian.T).max() <= 1e-9 * abs(hessian).max()


def test_rest_state_is_stress_free(small_box):
    sim = make_sim(small_box, gravity=np.zeros(3), platform=False)
    result = sim.step(DisplacementDrive(0.0))
    assert result.newton.converged
    np.testing.assert_allclose(sim.state.positions, small_box.rest_positions, atol=1e-12)
    assert np.nanmax(sim.elastic.von_mises(sim.state.positions)) < 1e-6
    assert sim.elastic.energy(sim.state.positions) == pytest.approx(0.0, abs=1e-15)


def test_object_settles_on_platform(small_box):
    sim = make_sim(small_box, settings=SolverSettings(residual_tolerance=1e-6))
    sim.step(DisplacementDrive(0.0))
    report = sim.contact_report()
    weight = sim.object_mass * GRAVITY
    assert report.ground_normal.sum(axis=0)[2] == pytest.approx(weight, rel=0.01)
    gap = sim.state.positions[:, 2].min() - sim.model.platform_height
    assert 0 < gap < sim.model.dhat

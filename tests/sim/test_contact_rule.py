"""The contact layer's rule (docs/engine.md#barrier-rule): ipctk's pressure law, the resolved
d^ and kappa, and a squeeze that does not depend on d^."""

from __future__ import annotations

import numpy as np
import pytest

from softgrasp.constants import GRAVITY
from softgrasp.fem.material import Material
from softgrasp.objects._gmsh import mesh_occ_solid
from softgrasp.sim import (
    Grasp,
    ModelSettings,
    ProtocolSqueeze,
    Scene,
    SimModel,
    _ipc,
    configure_threads,
)
from softgrasp.sim.settings import (
    APPROACH_PRESSURE_FRACTION,
    BARRIER_COMPLIANCE_RATIO,
    DHAT_PER_EDGE,
    ContactParameters,
    barrier_pressure,
)

pytestmark = pytest.mark.sim


@pytest.mark.parametrize("x", [0.999, 0.99, 0.9, 0.5, 0.1])
def test_pressure_law_is_ipctks_area_weighted_physical_barrier(x):
    # An open flat plate (one-sided grid, 12 x 12 mm) at a uniform gap x d^ above the plane:
    # its vertex areas sum to the plate's area, so the total force is p(x) A.
    n, size, dhat, kappa = 7, 0.012, 2e-4, 3e4
    grid = np.linspace(0.0, size, n)
    xx, yy = np.meshgrid(grid, grid, indexing="ij")
    vertices = np.column_stack([xx.ravel(), yy.ravel(), np.zeros(n * n)])
    ids = np.arange(n * n).reshape(n, n)
    a, b, c, d = ids[:-1, :-1].ravel(), ids[1:, :-1].ravel(), ids[1:, 1:].ravel(), \
        ids[:-1, 1:].ravel()
    faces = np.vstack([np.column_stack([a, c, b]), np.column_stack([a, d, c])])  # normal -z
    model = _ipc.ContactModel(vertices, faces, [], plane=((0, 0, 1), (0, 0, -x * dhat)),
                              dhat=dhat, barrier_stiffness=kappa, friction=0.0, eps_v=1e-5)
    report = model.report(model.rest_positions, platform=True)
    force = report.ground_normal.sum(axis=0)[2]
    assert force / size ** 2 == pytest.approx(barrier_pressure(x * dhat, dhat, kappa), rel=1e-9)
    if x > 0.99:  # near the onset p = 24 kappa (1 - x)^2
        assert barrier_pressure(x * dhat, dhat, kappa) == pytest.approx(
            24 * kappa * (1 - x) ** 2, rel=0.01)


@pytest.mark.parametrize("youngs_modulus", [1e4, 2e5, 1e8])
def test_default_contact_layer_follows_the_rule(youngs_modulus):
    h, density, volume = 5e-3, 1000.0, 1e-4
    contact = ModelSettings().resolve_contact(edge_length=h, youngs_modulus=youngs_modulus,
                                              density=density, volume=volume)
    assert isinstance(contact, ContactParameters)
    assert contact.dhat == pytest.approx(DHAT_PER_EDGE * h)
    assert contact.reference_pressure == pytest.approx(density * GRAVITY * volume ** (1 / 3))
    assert contact.compliance_ratio(contact.reference_pressure, youngs_modulus) == \
        pytest.approx(BARRIER_COMPLIANCE_RATIO)
    assert contact.pressure(contact.approach_gap) == pytest.approx(
        APPROACH_PRESSURE_FRACTION * contact.reference_pressure, rel=0.01)
    assert 0 < contact.approach_gap < contact.dhat
    # Explicit values win.
    explicit = ModelSettings(dhat=1e-4, barrier_stiffness=5e4).resolve_contact(
        edge_length=h, youngs_modulus=youngs_modulus, density=density, volume=volume)
    assert (explicit.dhat, explicit.barrier_stiffness) == (1e-4, 5e4)


def _sphere_on_its_flat_base():
    """R = 2 cm with the bottom 4 mm cut flat (it rests on the platform), 6 mm elements."""
    def build(occ) -> None:
        sphere = occ.addSphere(0, 0, 0, 0.02)
        slab = occ.addBox(-0.04, -0.04, -0.04, 0.08, 0.08, 0.024)
        occ.cut([(3, sphere)], [(3, slab)])
    return mesh_occ_solid(build, edge_length=0.006)


def _equator_grasp(centre) -> Grasp:
    """Approach along +y, fingers closing along x, through the sphere's centre."""
    X = np.eye(4)
    X[:3, :3] = np.column_stack([[1, 0, 0], [0, 0, -1], [0, 1, 0]])
    X[:3, 3] = np.asarray(centre) - 0.10 * X[:3, 2]
    return Grasp(X)


@pytest.mark.slow
@pytest.mark.parametrize("youngs_modulus", [1e4, 1e6, 1e8])
def test_halving_dhat_moves_the_squeeze_curve_by_less_than_two_percent(youngs_modulus):
    # The default squeeze (gravity, platform, friction, DefGraspSim's target force) of a curved
    # object: the closing displacement at every load step, with the default d^ and with half
    # of it (kappa by the rule in both).
    configure_threads()
    mesh = _sphere_on_its_flat_base()
    grasp = _equator_grasp([0.0, 0.0, 0.0])
    curves = []
    for scale in (1.0, 0.5):
        scene = Scene(mesh, Material(youngs_modulus, 0.3, 1000.0), grasp)
        default = ModelSettings().resolve_contact(
            edge_length=scene.surface_edge_length, youngs_modulus=youngs_modulus,
            density=1000.0, volume=mesh.volume).dhat
        model = SimModel(scene, ModelSettings(dhat=scale * default))
        squeezed = ProtocolSqueeze(steps=4).squeeze(model)
        scalars = squeezed.trajectory.scalars
        np.testing.assert_allclose(2 * squeezed.trajectory.grip_force,
                                   scalars["applied_force_n"], rtol=0.01)
        curves.append(scalars["closing_displacement_m"])
    full, half = curves
    assert np.all(full > 0)
    np.testing.assert_allclose(half, full, rtol=0.02)

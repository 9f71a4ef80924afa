"""Physics checks: linear elasticity, Newton's third law, force control at any stiffness, the
trajectory."""

from __future__ import annotations

import numpy as np
import pytest

from softgrasp.contacts import Trajectory
from softgrasp.fem.material import Material
from softgrasp.geometry.gripper import GripperGeometry
from softgrasp.geometry.primitives import box_tet_mesh
from softgrasp.sim import (
    DisplacementDrive,
    Grasp,
    Gripper,
    ProtocolSqueeze,
    Scene,
    Simulator,
    SolverSettings,
)

from .conftest import TOP_DOWN, make_sim

pytestmark = pytest.mark.sim


def test_cube_between_frictionless_plates_matches_linear_elasticity():
    side = 0.02
    mesh = box_tet_mesh([side] * 3, [5, 5, 5])
    material = Material(2e5, 0.3, 1000.0)
    # Rigid plates larger than the face (26 x 26 mm pads), tessellated at 2 mm (object: 4 mm)
    # and offset from the object grid; no gravity, no platform, no friction.
    geometry = GripperGeometry(pad_length=0.026, pad_width=0.026, pad_thickness=0.002,
                               finger_base_z=0.087)
    scene = Scene(mesh, material, Grasp.from_pose(TOP_DOWN), Gripper(geometry, 2e-3),
                  gravity=np.zeros(3), platform=False)
    # Flat-on-flat tessellated contact converges linearly (docs/engine.md#contact-meshes): tight
    # tolerance.
    sim = Simulator(scene, SolverSettings(friction=0.0, residual_tolerance=1e-4,
                                          max_newton_iterations=300))
    sim.check_initial_configuration()
    sim.approach()
    sim.step(DisplacementDrive(0.087e-3))
    x, r = sim.state.positions, mesh.rest_positions
    tol = 1e-9

    def extent(axis):
        upper = r[:, axis] > side / 2 - tol
        lower = r[:, axis] < -side / 2 + tol
        return x[upper, axis].mean() - x[lower, axis].mean()

    axial = (side - extent(0)) / side
    lateral = (extent(1) - side) / side
    force = sim.contact_frame().grip_force
    assert 0.005 < axial < 0.015
    assert force / (material.youngs_modulus * side**2 * axial) == pytest.approx(1.0, abs=0.02)
    assert lateral / axial == pytest.approx(material.poisson_ratio, abs=0.01)
    assert (extent(2) - side) / side / axial == pytest.approx(material.poisson_ratio, abs=0.01)


def test_newtons_third_law_per_finger(squeezed_box):
    sim, trajectory = squeezed_box
    report = sim.contact_report()
    on_object = (report.finger_normal + report.finger_friction).sum(axis=1)   # (2, 3)
    scale = np.abs(report.finger_total).max()
    np.testing.assert_allclose(on_object, -report.finger_total, atol=1e-9 * scale)
    # The same through the ContactFrame (normals * normal forces + friction forces).
    frame = trajectory.frames[-1]
    for finger in (0, 1):
        mine = frame.finger_ids == finger
        total = (frame.normals[mine] * frame.normal_forces[mine, None]
                 + frame.friction_forces[mine]).sum(axis=0)
        np.testing.assert_allclose(total, -report.finger_total[finger], atol=1e-8 * scale)


def test_force_control_reaches_the_target(squeezed_box):
    sim, trajectory = squeezed_box
    assert trajectory.scalars["applied_force_n"][-1] == pytest.approx(4.0)
    # The generalised force on the closing DOF is the commanded one at equilibrium ...
    assert trajectory.scalars["closing_force_n"][-1] == pytest.approx(4.0, rel=0.005)
    assert sim.closing_force() == pytest.approx(4.0, rel=0.005)
    # ... and the barrier (normal) forces of both fingers sum to it within 2 %.
    assert 2 * trajectory.frames[-1].grip_force == pytest.approx(4.0, rel=0.02)
    np.testing.assert_allclose(2 * trajectory.grip_force, [4 / 3, 8 / 3, 4.0], rtol=0.02)


def test_trajectory_contents_and_round_trip(squeezed_box, tmp_path):
    sim, trajectory = squeezed_box
    assert len(trajectory) == 3
    frame = trajectory.frames[-1]
    left, right = frame.contact_counts()
    assert left > 0 and right > 0
    np.testing.assert_allclose(frame.closing_axis, [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(frame.lateral_axis, [0, -1, 0], atol=1e-12)
    # Normals point into the object: finger 0 (on -x) pushes along +x.
    assert (frame.normals[frame.finger_ids == 0, 0] > 0.9).all()
    assert (frame.normals[frame.finger_ids == 1, 0] < -0.9).all()
    assert frame.object_mass == pytest.approx(1000 * 0.02**3)
    vertex_count, tet_count = sim.mesh.vertex_count, sim.mesh.tet_count
    assert trajectory.fields["positions"].shape == (3, vertex_count, 3)
    assert trajectory.fields["von_mises"].shape == (3, tet_count)
    assert trajectory.fields["strain_energy"].shape == (3, tet_count)
    assert (trajectory.scalars["newton_iterations"] >= 1).all()
    assert np.all(np.diff(trajectory.scalars["closing_displacement_m"]) > 0)
    assert trajectory.torque_scale == pytest.approx(sim.mesh.max_radius)
    assert trajectory.metadata["versions"]["ipctk"] == "1.6.1"
    loaded = Trajectory.load(trajectory.save(tmp_path / "run.h5"))
    np.testing.assert_array_equal(loaded.grip_force, trajectory.grip_force)


def _cube_between_plates(youngs_modulus: float) -> Simulator:
    """The 2 cm cube of the linear-elasticity test between 26 mm plates: frictionless, no
    gravity, no platform (the rigid modes the plates leave free are held)."""
    mesh = box_tet_mesh([0.02] * 3, [5, 5, 5])
    geometry = GripperGeometry(pad_length=0.026, pad_width=0.026, pad_thickness=0.002,
                               finger_base_z=0.087)
    scene = Scene(mesh, Material(youngs_modulus, 0.3, 1000.0), Grasp.from_pose(TOP_DOWN),
                  Gripper(geometry, 2e-3), gravity=np.zeros(3), platform=False)
    return Simulator(scene, SolverSettings(friction=0.0))


@pytest.mark.parametrize("youngs_modulus", [1e4, 1e6, 1e8])
def test_force_control_on_a_stiff_or_soft_cube_matches_linear_elasticity(youngs_modulus):
    # Issue 15: at E = 1e7-1e9 Pa a squeeze used to stop with a force residual of about
    # stiffness x 1e-6 m (grip 1.14 N for 0.97 N commanded, a negative closing displacement).
    side, strain = 0.02, 0.01
    total = 2 * strain * youngs_modulus * side ** 2      # each finger: F / 2 = E A eps
    sim = _cube_between_plates(youngs_modulus)
    trajectory = ProtocolSqueeze(target_force=total, steps=2, settle=False).run(sim)
    x, r = sim.state.positions, sim.mesh.rest_positions
    upper, lower = r[:, 0] > side / 2 - 1e-9, r[:, 0] < -side / 2 + 1e-9
    axial = (side - (x[upper, 0].mean() - x[lower, 0].mean())) / side
    np.testing.assert_allclose(trajectory.scalars["closing_force_n"], [total / 2, total],
                               rtol=1e-3)
    np.testing.assert_allclose(2 * trajectory.grip_force, [total / 2, total], rtol=0.01)
    grip = trajectory.grip_force[-1]
    assert grip / (youngs_modulus * side ** 2 * axial) == pytest.approx(1.0, abs=0.02)
    # s counts from the barrier's onset; its compliance adds about 1 % here (engine.md).
    s = trajectory.scalars["closing_displacement_m"]
    assert s[-1] == pytest.approx(axial * side / 2, rel=0.02)


@pytest.fixture(scope="module")
def box_at_moduli(small_box):
    """The default squeeze (gravity, platform, friction 0.8) of the small box to 4 N at three
    moduli."""
    runs = {}
    for modulus in (1e4, 1e6, 1e8):
        scene = Scene(small_box, Material(modulus, 0.3, 1000.0), Grasp.from_pose(TOP_DOWN),
                      Gripper(pad_edge_length=3e-3))
        runs[modulus] = ProtocolSqueeze(target_force=4.0, steps=3).run(
            Simulator(scene, SolverSettings()))
    return runs


@pytest.mark.parametrize("youngs_modulus", [1e4, 1e6, 1e8])
def test_grip_force_is_half_the_commanded_total_for_any_modulus(box_at_moduli,
                                                                 youngs_modulus):
    trajectory = box_at_moduli[youngs_modulus]
    levels = [4 / 3, 8 / 3, 4.0]
    np.testing.assert_allclose(trajectory.scalars["closing_force_n"], levels, rtol=1e-3)
    np.testing.assert_allclose(2 * trajectory.grip_force, levels, rtol=0.01)
    s = trajectory.scalars["closing_displacement_m"]
    assert s[0] > 0 and np.all(np.diff(s) > 0)


def test_reusing_the_elastic_hessian_changes_the_cost_not_the_answer(small_box, monkeypatch):
    # The squeeze with the elastic Hessian reused within ELASTIC_HESSIAN_REUSE of where it was
    # computed, and with it recomputed at every iteration: the same converged states (to the
    # force tolerance), fewer Hessians.
    import importlib

    from softgrasp.fem.neohookean import ElasticModel

    step_module = importlib.import_module("softgrasp.sim.step")
    calls = []
    computed = ElasticModel.energy_gradient_hessian_data

    def counted(self, *args, **kwargs):
        calls.append(1)
        return computed(self, *args, **kwargs)

    monkeypatch.setattr(ElasticModel, "energy_gradient_hessian_data", counted)
    results = {}
    for reuse in (step_module.ELASTIC_HESSIAN_REUSE, 0.0):
        monkeypatch.setattr(step_module, "ELASTIC_HESSIAN_REUSE", reuse)
        calls.clear()
        sim = make_sim(small_box)
        protocol = ProtocolSqueeze(target_force=4.0, steps=4)
        trajectory = protocol.run(sim)
        results[reuse] = (len(calls), trajectory.scalars["closing_displacement_m"],
                          trajectory.grip_force, sim.state.positions)
    (reused, s1, grip1, x1), (fresh, s0, grip0, x0) = results.values()
    assert reused < fresh
    # Within the force tolerance (1e-4 of the load); measured: 5e-8 relative.
    np.testing.assert_allclose(s1, s0, rtol=1e-4)
    np.testing.assert_allclose(grip1, grip0, rtol=1e-4)
    assert np.abs(x1 - x0).max() < 1e-4 * small_box.edge_lengths().min()

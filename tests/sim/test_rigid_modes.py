"""Unsupported objects under frictionless contact (docs/engine.md#rigid-modes): the rigid modes
the pads do not fix are held, the squeeze converges in a few iterations per load step, and a
load the contact cannot carry is still no equilibrium."""

from __future__ import annotations

import numpy as np
import pytest

from softgrasp.errors import SolverDivergedError
from softgrasp.fem.material import Material
from softgrasp.geometry.gripper import GripperGeometry
from softgrasp.geometry.primitives import box_tet_mesh, cylinder_tet_mesh
from softgrasp.objects._gmsh import mesh_occ_solid
from softgrasp.sim import Grasp, Gripper, ModelSettings, ProtocolSqueeze, Scene, SimModel

from .conftest import TOP_DOWN

pytestmark = pytest.mark.sim


def _side_grasp() -> Grasp:
    X = np.eye(4)
    X[:3, :3] = np.column_stack([[1, 0, 0], [0, 0, -1], [0, 1, 0]])
    X[:3, 3] = [0, -0.10, 0]
    return Grasp(X)


CASES = {
    # 315 vertices; a faceted sphere between flat pads tends to roll onto a facet
    "sphere": lambda: (mesh_occ_solid(lambda occ: occ.addSphere(0, 0, 0, 0.03),
                                      edge_length=0.008), Grasp.from_pose(TOP_DOWN), Gripper()),
    # 421 vertices, side grasp: free to slide along its axis and across the pads
    "cylinder": lambda: (cylinder_tet_mesh(0.03, 0.10, edge_length=0.01), _side_grasp(),
                         Gripper()),
    # 216 vertices between plates larger than its faces
    "cube": lambda: (box_tet_mesh([0.02] * 3, [5, 5, 5]), Grasp.from_pose(TOP_DOWN),
                     Gripper(GripperGeometry(pad_length=0.026, pad_width=0.026,
                                             pad_thickness=0.002, finger_base_z=0.087), 2e-3)),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_frictionless_squeeze_without_support_converges(name):
    # Before: 100 iterations without convergence (sphere, cylinder) or 85 / 67 / 32 per step.
    mesh, grasp, gripper = CASES[name]()
    scene = Scene(mesh, Material(), grasp, gripper, gravity=np.zeros(3), platform=False)
    model = SimModel(scene, ModelSettings(friction=0.0))
    trajectory = ProtocolSqueeze(target_force=10.0, steps=5).squeeze(model).trajectory
    scalars = trajectory.scalars
    levels = np.arange(1, 6) * 2.0
    assert np.all(scalars["newton_iterations"] <= 15)
    np.testing.assert_allclose(scalars["closing_force_n"], levels, rtol=1e-3)
    np.testing.assert_allclose(2 * trajectory.grip_force, levels, rtol=0.01)
    # What holds the free modes is an artefact of the faceted contact, mostly a torque (a
    # measured 1.7-3.2 % of the squeeze force as a force sum); it does not enter the force
    # balance along the closing axis, so grip = F / 2 above.
    assert np.all(scalars["rigid_reaction_n"] < 0.05 * levels)
    assert np.all(np.diff(scalars["closing_displacement_m"]) > 0)


def test_frictionless_grasp_cannot_hold_the_weight():
    # Gravity along the pads with no friction and no platform: nothing carries the weight,
    # so the modes are not held and there is no equilibrium.
    mesh, grasp, gripper = CASES["cylinder"]()
    model = SimModel(Scene(mesh, Material(), grasp, gripper, platform=False),
                     ModelSettings(friction=0.0))
    with pytest.raises(SolverDivergedError):
        ProtocolSqueeze(target_force=10.0, steps=2, settle=False).squeeze(model)


def test_a_tilted_squeeze_that_pushes_the_object_out_has_no_equilibrium():
    # The closing axis turned by 4 degrees towards the cylinder's axis (about the approach
    # axis): without friction the pads turn and push the cylinder along its axis (a load, not
    # an artefact).
    mesh, grasp, gripper = CASES["cylinder"]()
    tilt = np.radians(4.0)
    turn = np.array([[np.cos(tilt), -np.sin(tilt), 0], [np.sin(tilt), np.cos(tilt), 0],
                     [0, 0, 1]])
    X = grasp.X_object_grasp.copy()
    X[:3, :3] = X[:3, :3] @ turn
    scene = Scene(mesh, Material(), Grasp(X), gripper, gravity=np.zeros(3), platform=False)
    model = SimModel(scene, ModelSettings(friction=0.0))
    with pytest.raises(SolverDivergedError, match="no equilibrium"):
        ProtocolSqueeze(target_force=10.0, steps=2).squeeze(model)


def test_frictionless_squeeze_on_a_frictionless_platform_converges():
    # Standing on the platform, side grasp, gravity on: the platform carries the weight, and
    # nothing resists sliding across the pads or turning about the vertical. Before, the mode
    # holding applied without the platform only, and this squeeze crept along those modes
    # (100 iterations without convergence in step 8 at 1418 vertices; 139 iterations, up to
    # 28 per step, at 421).
    mesh, grasp, gripper = CASES["cylinder"]()
    model = SimModel(Scene(mesh, Material(), grasp, gripper), ModelSettings(friction=0.0))
    steps = 10
    trajectory = ProtocolSqueeze(target_force=20.0, steps=steps).squeeze(model).trajectory
    scalars = trajectory.scalars
    levels = np.arange(1, steps + 1) * 20.0 / steps
    assert scalars["newton_iterations"].sum() <= 5 * steps
    np.testing.assert_allclose(scalars["closing_force_n"], levels, rtol=1e-3)
    np.testing.assert_allclose(2 * trajectory.grip_force, levels, rtol=0.01)
    assert np.all(scalars["rigid_reaction_n"] < 0.05 * levels)

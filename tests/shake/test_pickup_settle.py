"""The pickup's settle (``docs/ground-truth.md#pickup``): a grasp far from the centre of mass
has no equilibrium next to the squeezed state, swings down about the fingers and is held there
(DefGraspSim's dynamic pickup counts it as held while both fingers keep contact)."""

from __future__ import annotations

import numpy as np
import pytest

from softgrasp.fem import Material
from softgrasp.objects import load_object
from softgrasp.sim.model import SimModel
from softgrasp.sim.protocols import ProtocolSqueeze, defgraspsim_target_force
from softgrasp.sim.scene import Grasp, Gripper, Scene
from softgrasp.sim.settings import SolverSettings
from softgrasp.sim.shake import pickup

pytestmark = [pytest.mark.sim, pytest.mark.slow]

END_GRASP = (-0.03229079583016922, 0.0001511870329713166, 0.09619481566039703,
             0.0003244446503523069, 0.7283377439267618, -0.6852181452486228,
             0.0003448613938572305)
"""A capsule grasp near one end, fingers closing across it (the planning run's capsule-g000)."""


def centre_of_pressure(model: SimModel, state) -> np.ndarray:
    """Normal-force-weighted mean of the finger-loaded surface vertices [m], (3,)."""
    normal = np.linalg.norm(model.contact_report(state, platform=False).finger_normal,
                            axis=2).sum(axis=0)
    points = state.positions[model.surface_ids]
    return (normal[:, None] * points).sum(axis=0) / normal.sum()


def lever(model: SimModel, state, gravity: np.ndarray) -> float:
    """Distance of the centre of mass from the vertical line through the centre of pressure."""
    offset = model.mesh.center_of_mass(state.positions) - centre_of_pressure(model, state)
    down = gravity / np.linalg.norm(gravity)
    return float(np.linalg.norm(offset - (offset @ down) * down))


@pytest.fixture(scope="module")
def squeezed_end_grasp():
    mesh = load_object("capsule", "coarse")
    material = Material(youngs_modulus=2e5, poisson_ratio=0.3, density=1000.0)
    settings = SolverSettings(friction=0.8)
    model = SimModel(Scene(mesh, material, Grasp.from_pose(END_GRASP), Gripper()),
                     settings.model_settings)
    target = defgraspsim_target_force(mesh, material, 0.8)
    squeezed = ProtocolSqueeze(target_force=target, steps=20).squeeze(
        model, model.initial_state(), options=settings.solve_options)
    return model, squeezed, settings.solve_options


def test_an_end_grasp_swings_down_about_the_fingers_and_is_held_there(squeezed_end_grasp):
    model, squeezed, options = squeezed_end_grasp
    kwargs = dict(squeeze_force=squeezed.force, control=squeezed.control, options=options)
    strict = pickup(model, squeezed.state, settle=False, **kwargs).result
    assert not strict.success and strict.reason == "diverged"

    outcome = pickup(model, squeezed.state, **kwargs)
    held = outcome.result
    assert held.success and held.reason == "settled"
    assert min(held.contact_counts) > 0
    gravity = np.asarray(squeezed.control.body_acceleration, dtype=float)
    before, after = lever(model, squeezed.state, gravity), lever(model, outcome.state, gravity)
    # Statics: the weight's torque about the contact patch must fall to what the patch's
    # friction can hold, so the centre of mass has swung (most of the way) under the fingers.
    assert before > 0.02
    assert after < 0.25 * before
    assert held.sag > 0.02  # a swing of centimetres, not the sag of a hold
    # The settled state is an equilibrium: the quasi-static pickup alone holds from it.
    again = pickup(model, outcome.state, settle=False, **kwargs).result
    assert again.success and again.reason == "ok"

"""The engine's values: settings split, model/state/control, a pure step, no process-wide side
effects, and the Simulator wrapper agreeing with the value API."""

from __future__ import annotations

import dataclasses
import os
import sys

import numpy as np
import pytest

from softgrasp.errors import InvalidConfigError, SolverDivergedError
from softgrasp.fem.material import Material
from softgrasp.sim import (
    Control,
    DisplacementDrive,
    ForceDrive,
    Grasp,
    Gripper,
    ModelSettings,
    ProtocolSqueeze,
    Scene,
    SimModel,
    SolveOptions,
    SolverSettings,
    _ipc,
    configure_threads,
    step,
)

from .conftest import TOP_DOWN, make_sim

pytestmark = pytest.mark.sim


def box_scene(mesh, **options) -> Scene:
    return Scene(mesh, Material(), Grasp.from_pose(TOP_DOWN), Gripper(pad_edge_length=3e-3),
                 **options)


@pytest.fixture(scope="module")
def squeezed(small_box):
    """A model and the squeezed values of a 3-step squeeze to 4 N."""
    model = SimModel(box_scene(small_box))
    return model, ProtocolSqueeze(target_force=4.0, steps=3).squeeze(model)


def same_result(a, b) -> None:
    assert a.iterations == b.iterations
    np.testing.assert_array_equal(a.state.positions, b.state.positions)
    assert a.state.closing == b.state.closing
    np.testing.assert_array_equal(a.state.force_history.increment,
                                  b.state.force_history.increment)


# ---------------------------------------------------------------------- settings split
def test_solver_settings_split_into_build_time_and_per_solve_parts():
    settings = SolverSettings(dhat=1e-4, friction=0.5, residual_tolerance=1e-5,
                              friction_lag_passes=3, max_motion=0.01)
    assert settings.model_settings == ModelSettings(dhat=1e-4, friction=0.5)
    assert settings.solve_options == SolveOptions(residual_tolerance=1e-5, friction_lag_passes=3,
                                                  max_motion=0.01)
    assert SolverSettings.combine(settings.model_settings, settings.solve_options) == settings


def test_a_build_time_setting_cannot_be_changed_on_a_built_simulator(small_box):
    sim = make_sim(small_box)
    sim.settings = dataclasses.replace(sim.settings, residual_tolerance=1e-5)   # per solve: fine
    assert sim.options.residual_tolerance == 1e-5
    with pytest.raises(InvalidConfigError, match="dhat.*build-time"):
        sim.settings = dataclasses.replace(sim.settings, dhat=1e-4)
    assert sim.model.settings.dhat is None


@pytest.mark.parametrize("options, name", [
    ({"time_step": 1e-3, "time_increment": 1.0}, "time_increment"),
    ({"max_newton_iterations": 0}, "max_newton_iterations"),
    ({"max_motion": -1.0}, "max_motion"),
    ({"max_patch_slip": 0.0}, "max_patch_slip"),
    ({"friction_lag_passes": True}, "friction_lag_passes"),
])
def test_bad_solve_options(options, name):
    with pytest.raises(InvalidConfigError, match=name):
        SolveOptions(**options)


def test_extrapolation_needs_a_force_drive(squeezed):
    model, values = squeezed
    control = dataclasses.replace(values.control, drive=DisplacementDrive(values.state.closing))
    with pytest.raises(InvalidConfigError, match="extrapolate needs a ForceDrive"):
        step(model, values.state, control, SolveOptions(extrapolate=True))


# ---------------------------------------------------------------------- control
def test_control_validates_its_values(small_box):
    model = SimModel(box_scene(small_box, platform=False))
    with pytest.raises(InvalidConfigError, match="body acceleration"):
        Control(None, [0.0, np.nan, 0.0], False)
    with pytest.raises(InvalidConfigError, match=r"\(125, 3\)"):
        model.control(body_acceleration=np.zeros((7, 3)))
    with pytest.raises(InvalidConfigError, match="no platform|has none"):
        model.control(platform=True)
    with pytest.raises(InvalidConfigError, match="finite"):
        ForceDrive(float("inf"))
    assert model.control().platform is False


# ---------------------------------------------------------------------- a pure step
def test_the_same_arguments_give_the_same_step_whatever_ran_before(small_box, squeezed):
    model, values = squeezed
    control = dataclasses.replace(values.control, drive=ForceDrive(4.5))
    options = SolveOptions(extrapolate=True)
    first = step(model, values.state, control, options)
    # Unrelated work on the same model: platform off, anchored friction, other drives and
    # options, a per-vertex load, and a failed solve.
    other = dataclasses.replace(control, platform=False, friction_anchor=values.state,
                                body_acceleration=np.full((small_box.vertex_count, 3), 2.0))
    step(model, values.state, other, SolveOptions(friction_lag_passes=2))
    step(model, first.state, dataclasses.replace(control, drive=DisplacementDrive(1e-4)))
    with pytest.raises(SolverDivergedError):
        step(model, values.state, dataclasses.replace(control, drive=ForceDrive(500.0)),
             SolveOptions(max_newton_iterations=1))
    again = step(model, values.state, control, options)
    same_result(first, again)
    # A fresh model (its own solver, no caches) agrees to the last bit.
    fresh = SimModel(box_scene(small_box))
    assert fresh.solver is not model.solver and fresh.solver.inner is not model.solver.inner
    same_result(first, step(fresh, values.state, control, options))
    # The inputs are values: nothing was changed in place.
    assert not values.state.positions.flags.writeable
    np.testing.assert_array_equal(values.trajectory.fields["positions"][-1],
                                  values.state.positions)


def test_platform_is_a_control_flag_not_a_removal(small_box, squeezed):
    model, values = squeezed
    on = dataclasses.replace(values.control, drive=DisplacementDrive(values.state.closing))
    off = dataclasses.replace(on, platform=False, friction_anchor=values.state)
    ground = model.contact_report(values.state, platform=True).ground_normal.sum(axis=0)[2]
    assert ground > 0
    lifted = step(model, values.state, off, SolveOptions(friction_lag_passes=2))
    assert model.contact_report(lifted.state, platform=False).ground_normal.sum() == 0.0
    # Back on: the same answer as before the platform was switched off.
    same = step(model, values.state, on)
    again = step(model, values.state, on)
    np.testing.assert_array_equal(same.state.positions, again.state.positions)
    assert model.contact_report(values.state, platform=True).ground_normal.sum(axis=0)[2] \
        == ground


def test_step_reports_friction_of_its_own_linearisation(squeezed):
    model, values = squeezed
    with_friction = model.contact_report(values.state, friction=values.friction)
    without = model.contact_report(values.state)
    np.testing.assert_array_equal(with_friction.finger_normal, without.finger_normal)
    assert np.abs(with_friction.finger_friction).max() > 0
    assert np.abs(without.finger_friction).max() == 0
    # At the force-controlled equilibrium the closing force is the commanded 4 N.
    assert model.closing_force(with_friction) == pytest.approx(4.0, rel=0.005)


# ---------------------------------------------------------------------- wrapper = values
def test_simulator_wrapper_gives_the_value_api_numbers(small_box, squeezed):
    model, values = squeezed
    sim = make_sim(small_box)
    trajectory = ProtocolSqueeze(target_force=4.0, steps=3).run(sim)
    for name in ("grip_force_n", "closing_displacement_m", "newton_iterations",
                 "closing_force_n"):
        np.testing.assert_array_equal(trajectory.scalars[name],
                                      values.trajectory.scalars[name])
    np.testing.assert_array_equal(sim.state.positions, values.state.positions)
    report = model.contact_report(values.state, friction=values.friction)
    assert sim.closing_force() == model.closing_force(report)
    assert sum(sim.timings.values()) > 0


# ---------------------------------------------------------------------- no side effects
def test_building_a_model_changes_no_process_wide_setting(small_box):
    saved = os.environ.get("MKL_NUM_THREADS")
    try:
        configure_threads(ipc_threads=2, mkl_threads=2)
        os.environ.pop("MKL_NUM_THREADS")
        SimModel(box_scene(small_box))
        assert _ipc.get_threads() == 2
        assert "MKL_NUM_THREADS" not in os.environ
        assert "PYPARDISO_MKL_RT" not in os.environ
    finally:
        if saved is not None:
            os.environ["MKL_NUM_THREADS"] = saved
        configure_threads()
    assert _ipc.get_threads() == 1
    assert os.environ["MKL_NUM_THREADS"] == (saved or "1")
    pypardiso = sys.modules.get("pypardiso")
    if pypardiso is not None:  # loaded by the model's solver: MKL itself was told
        assert pypardiso.ps.libmkl.MKL_Get_Max_Threads() == int(saved or "1")


def test_configure_threads_rejects_bad_counts():
    with pytest.raises(InvalidConfigError, match="ipc_threads"):
        configure_threads(ipc_threads=0)
    with pytest.raises(InvalidConfigError, match="MKL"):
        configure_threads(mkl_threads=-1)

"""The friction lag's relaxation (``docs/engine.md#lag-relaxation``): the Aitken (Irons-Tuck)
update against the linear maps whose best relaxation is known in closed form, its settings, and
the lag a hold uses."""

from __future__ import annotations

import dataclasses
import importlib

import numpy as np
import pytest

from softgrasp.errors import InvalidConfigError
from softgrasp.sim import DisplacementDrive, SolveOptions, step
from softgrasp.sim.settings import LAG_RELAXATION_FLOOR, LagUpdate
from softgrasp.sim.shake import SHAKE_LAG_TOLERANCE, SHAKE_LAG_UPDATE, shake_options

pytestmark = pytest.mark.sim

_step = importlib.import_module("softgrasp.sim.step")


def _residuals(slope: float, relaxation: float, rng) -> tuple[np.ndarray, np.ndarray]:
    """The lag residuals r = F(p) - p of two passes of the affine map F(p) = slope p + b,
    the second lagged at p0 + relaxation r0."""
    b = rng.normal(size=(7, 3))
    p0 = rng.normal(size=(7, 3))
    r0 = slope * p0 + b - p0
    p1 = p0 + relaxation * r0
    return r0, slope * p1 + b - p1


@pytest.mark.parametrize("slope", [-1.0, -3.0, -0.25, 0.3, -100.0])
@pytest.mark.parametrize("relaxation", [1.0, 0.5])
def test_aitken_picks_the_relaxation_that_solves_a_linear_map_in_one_pass(slope, relaxation, rng):
    # For F(p) = a p + b the update p + w r lands on the fixed point iff w = 1 / (1 - a):
    # 1/2 for the period-2 oscillation (a = -1), 1/4 where plain lagging diverges (a = -3);
    # above 1 (a > 0) and below the floor it is clipped.
    r0, r1 = _residuals(slope, relaxation, rng)
    expected = min(max(1.0 / (1.0 - slope), LAG_RELAXATION_FLOOR), 1.0)
    assert _step._aitken_relaxation(relaxation, r0, r1) == pytest.approx(expected, rel=1e-12)


def test_aitken_lands_on_the_fixed_point(rng):
    slope = -1.0  # plain lagging oscillates for ever: p, F(p), p, ...
    b = rng.normal(size=(5, 3))
    fixed = b / (1.0 - slope)
    p, w, last = rng.normal(size=(5, 3)), 1.0, None
    for _ in range(3):
        r = slope * p + b - p
        w = _step._aitken_relaxation(w, last, r)
        p, last = p + w * r, r
    np.testing.assert_allclose(p, fixed, rtol=1e-12, atol=1e-12)


def test_aitken_keeps_the_relaxation_without_a_secant(rng):
    r = rng.normal(size=(4, 3))
    assert _step._aitken_relaxation(0.7, None, r) == 0.7      # the first update
    assert _step._aitken_relaxation(0.7, r, r.copy()) == 0.7  # no change of the residual


def test_lag_update_option():
    assert SolveOptions().friction_lag_update is LagUpdate.FIXED
    assert SolveOptions(friction_lag_update="aitken").friction_lag_update is LagUpdate.AITKEN
    with pytest.raises(InvalidConfigError, match="friction_lag_update.*'fixed', 'aitken'"):
        SolveOptions(friction_lag_update="secant")


def test_holds_use_aitken_unless_the_caller_fixed_a_relaxation():
    default = shake_options(SolveOptions())
    assert default.friction_lag_update is SHAKE_LAG_UPDATE is LagUpdate.AITKEN
    assert default.friction_lag_relaxation == 1.0
    assert default.friction_lag_tolerance == SHAKE_LAG_TOLERANCE
    v2 = shake_options(SolveOptions(friction_lag_relaxation=0.5))  # ground truth v2's lag
    assert v2.friction_lag_update is LagUpdate.FIXED and v2.friction_lag_relaxation == 0.5
    chosen = shake_options(SolveOptions(friction_lag_relaxation=0.8,
                                        friction_lag_update=LagUpdate.AITKEN))
    assert chosen.friction_lag_update is LagUpdate.AITKEN
    assert chosen.friction_lag_relaxation == 0.8


def test_aitken_converges_a_hold_in_fewer_passes_to_the_same_equilibrium(squeezed_box):
    # The squeezed small box held by locked fingers under 40 m/s^2 across the pads: a lag
    # that converges at once unrelaxed, which a fixed relaxation of 1/2 only halves per pass.
    sim, _ = squeezed_box
    model, state = sim.model, sim.state
    control = dataclasses.replace(sim.control, drive=DisplacementDrive(state.closing),
                                  friction_anchor=state, platform=False,
                                  body_acceleration=[0.0, 40.0, 0.0])
    options = SolveOptions(friction_lag_passes=12, friction_lag_tolerance=1e-2,
                           max_newton_iterations=40)
    fixed = step(model, state, control, dataclasses.replace(options, friction_lag_relaxation=0.5))
    aitken = step(model, state, control,
                  dataclasses.replace(options, friction_lag_update=LagUpdate.AITKEN))
    assert fixed.lag_converged and aitken.lag_converged
    assert aitken.lag_passes < fixed.lag_passes
    assert aitken.iterations < fixed.iterations
    assert aitken.lag_change < fixed.lag_change
    moved_fixed = fixed.state.positions - state.positions
    moved_aitken = aitken.state.positions - state.positions
    assert np.abs(moved_aitken - moved_fixed).max() <= 0.02 * np.abs(moved_fixed).max()


def test_an_unconverged_lag_is_bracketed_to_the_default_width_of_its_load():
    shake = importlib.import_module("softgrasp.sim.shake")
    linear = shake._Linear(np.array([0.0, 0.0, 1.0]))
    angular = shake._Angular(np.array([1.0, 0.0, 0.0]), np.zeros(3))
    unconverged = shake.FailureMode.LAG_UNCONVERGED
    assert shake._failure_width(linear, unconverged, 4.0) == shake.DEFAULT_RESOLUTION
    assert shake._failure_width(linear, unconverged, 40.0) == pytest.approx(
        shake.DEFAULT_RELATIVE_RESOLUTION * 40.0)
    # The twist's levels are angular accelerations: its own default, not the shake's m/s^2.
    assert shake._failure_width(angular, unconverged, 40.0) == shake.DEFAULT_ANGULAR_RESOLUTION
    for mode in (shake.FailureMode.NO_EQUILIBRIUM, shake.FailureMode.SLID_OUT,
                 shake.FailureMode.CONTACT_LOST):
        assert shake._failure_width(linear, mode, 4.0) == float("inf")

"""Pickup and the shake test against closed forms of rigid-body friction and contact loss;
the canonical load path (order, first level and worker count do not move an answer), mirror
symmetry, censoring and the contact-loss criterion."""

import dataclasses
import multiprocessing
import time

import numpy as np
import pytest

from softgrasp.fem import Material
from softgrasp.geometry.directions import gravity_directions
from softgrasp.geometry.primitives import cylinder_tet_mesh
from softgrasp.io.ground_truth import read_shake_result
from softgrasp.sim.protocols import ProtocolSqueeze
from softgrasp.sim.scene import Grasp, Gripper, Scene
from softgrasp.sim.settings import SolverSettings
from softgrasp.sim.shake import run_dynamic_shake, run_pickup, run_shake, run_twist
from softgrasp.sim.simulator import Simulator

pytestmark = [pytest.mark.sim, pytest.mark.slow]


def side_grasp() -> Grasp:
    """Approach along +y at mid-height, fingers closing along x (object frame)."""
    X = np.eye(4)
    X[:3, :3] = np.column_stack([[1, 0, 0], [0, 0, -1], [0, 1, 0]])
    X[:3, 3] = [0, -0.10, 0]
    return Grasp(X)


@pytest.fixture(scope="module")
def cylinder():
    return cylinder_tet_mesh(0.03, 0.10, edge_length=0.01)  # 421 vertices, 0.28 kg


def squeezed(mesh, *, youngs_modulus=2e5, force=10.0, friction=0.8, steps=5) -> Simulator:
    sim = Simulator(Scene(mesh, Material(youngs_modulus=youngs_modulus), side_grasp(),
                          Gripper()), SolverSettings(friction=friction))
    ProtocolSqueeze(target_force=force, steps=steps).run(sim)
    return sim


def test_failure_acceleration_in_the_pad_plane_matches_coulomb(cylinder):
    # A stiff object: the normal force barely changes once the fingers are locked.
    sim = squeezed(cylinder, youngs_modulus=2e6, force=10.0)
    result = run_shake(sim, squeeze_force=10.0, directions=[[0.0, 0.0, 1.0]],
                       max_acceleration=60.0, resolution=1.0)
    frame = sim.contact_frame()
    normal_force = 0.5 * (frame.finger_force(0) + frame.finger_force(1))
    coulomb = 2 * 0.8 * normal_force / frame.object_mass
    assert result.pickup.success and result.statuses == ("failed",)
    assert result.failure_accelerations[0] == pytest.approx(coulomb, rel=0.10)
    assert result.failure_modes == ("no_equilibrium",) and result.lag_unconverged[0] == 0


def test_twist_about_the_closing_axis_matches_the_friction_torque(cylinder):
    # Torque capacity mu * sum_i lambda_i rho_i of the two patches against the Euler load
    # I alpha about the closing axis through the grasp centre.
    sim = squeezed(cylinder, youngs_modulus=2e6, force=10.0)
    axis = np.array([1.0, 0.0, 0.0])
    result = run_twist(sim, squeeze_force=10.0, directions=[axis], resolution=10.0)
    frame = sim.contact_frame()
    centre = sim.scene.grasp.X_object_grasp[:3, 3] + 0.10 * sim.scene.grasp.X_object_grasp[:3, 2]
    arm = np.linalg.norm(np.cross(axis, frame.points - centre), axis=1)
    capacity = 0.8 * frame.normal_forces @ arm
    inertia = sim.masses @ np.linalg.norm(np.cross(axis, sim.state.positions - centre), axis=1) ** 2
    assert result.kind == "angular" and result.statuses == ("failed",)
    assert result.failure_accelerations[0] == pytest.approx(capacity / inertia, rel=0.10)
    assert "angular_instability_rad_s2" in result.as_dict()


def test_weak_grasp_fails_pickup_and_records_zeros(cylinder):
    # Capacity 2 mu F_N = 2 * 0.2 * 0.5 N = 0.2 N, far below the 2.7 N weight.
    sim = squeezed(cylinder, force=1.0, friction=0.2, steps=3)
    pickup = run_pickup(sim, squeeze_force=1.0)
    assert not pickup.success and pickup.reason in ("diverged", "lost_contact")
    for workers in (1, 2):  # with 2 the forked chain has started: the failed pickup stops it
        sim = squeezed(cylinder, force=1.0, friction=0.2, steps=3)
        result = run_shake(sim, squeeze_force=1.0, workers=workers)
        assert not result.pickup_success
        np.testing.assert_array_equal(result.failure_accelerations, np.zeros(16))
        assert set(result.statuses) == {"no_grasp"} and result.mean == 0.0
    assert not multiprocessing.active_children()


def test_a_grasp_that_fails_at_once_records_zero_and_is_deterministic(cylinder):
    # 1 N: the fingers keep about 0.37 N each once gravity is off (the weight's Poisson bulge
    # relaxes; at 0.2 N they lose contact and there is no grasp to test), so the friction
    # capacity 2 mu F_N ~ 0.15 N holds 0.5 m/s^2 at most, below the first level asked.
    values = []
    for _ in range(2):
        sim = squeezed(cylinder, force=1.0, friction=0.2, steps=2)
        result = run_shake(sim, squeeze_force=1.0, pickup=False, directions=[[0.0, 0.0, 1.0]],
                           max_acceleration=10.0, resolution=2.0)
        values.append(result)
    first, second = values
    assert first.failure_accelerations[0] == 0.0 and first.statuses == ("failed",)
    np.testing.assert_array_equal(first.failure_accelerations, second.failure_accelerations)
    np.testing.assert_array_equal(first.iterations, second.iterations)


def test_cli_shake_prints_sixteen_directions_and_saves_both_files(tmp_path, capsys):
    from softgrasp.cli import main

    out = tmp_path / "grasp.h5"
    side = ["0", "0.1", "0", str(np.sqrt(0.5)), str(np.sqrt(0.5)), "0", "0"]
    code = main(["shake", "builtin:cylinder", "--pose", *side, "--steps", "3",
                 "--max-acceleration", "10", "--resolution", "5", "--out", str(out),
                 "--no-progress"])
    assert code == 0
    text = capsys.readouterr().out
    assert "linear instability (mean)" in text
    assert sum(line.strip().split()[0].isdigit() for line in text.splitlines()
               if line.startswith("  ")) == 16
    result = read_shake_result(tmp_path / "grasp.shake.json")
    assert result.failure_accelerations.shape == (16,) and out.exists()
    assert (result.failure_accelerations <= 10).all() and result.pickup.success


def test_parallel_direction_chains_give_the_same_answers(cylinder):
    directions = gravity_directions(16)[::4]  # two chains of two directions
    results, reported, own_cpu = [], [], []
    for workers in (1, 2):
        sim = squeezed(cylinder, force=8.0)
        seen: list[tuple[int, float]] = []
        start = time.process_time()
        results.append(run_shake(sim, squeeze_force=8.0, directions=directions,
                                 workers=workers, progress=lambda j, a, seen=seen:
                                 seen.append((j, a))))
        own_cpu.append(time.process_time() - start)
        reported.append(sorted(seen))
    serial, parallel = results
    assert np.array_equal(serial.failure_accelerations, parallel.failure_accelerations)
    assert serial.statuses == parallel.statuses
    assert np.array_equal(serial.iterations, parallel.iterations)
    assert reported[0] == reported[1] and [j for j, _ in reported[1]] == [0, 1, 2, 3]
    # The forked process's CPU time is counted: the parallel result's CPU time exceeds what the
    # parent alone spent (the pickup, then the directions the child had not taken) by the
    # child's share. Compared within the same run, not with the serial run, whose CPU time
    # moves with the machine's load.
    assert parallel.cpu_time_s > 1.2 * own_cpu[1]


def test_a_grasp_that_holds_at_the_cap_is_censored(cylinder):
    sim = squeezed(cylinder, youngs_modulus=2e6, force=10.0)
    result = run_shake(sim, squeeze_force=10.0, pickup=False, directions=[[0.0, 0.0, 1.0]],
                       max_acceleration=5.0)  # the capacity is about 40 m/s^2
    assert result.statuses == ("censored",) and result.failure_accelerations[0] == 5.0
    assert result.censored.tolist() == [True] and result.mean_censored
    assert result.failure_modes == ("",) and result.levels[0] == 1
    row = result.as_dict()
    assert row["shake_censored_count"] == 1 and row["linear_instability_censored"] is True


def test_patch_slip_is_the_translation_of_the_patch_on_its_pad_not_its_rotation(cylinder):
    from softgrasp.sim.shake import patch_slip

    sim = squeezed(cylinder, force=5.0, steps=2)
    model, anchor = sim.model, sim.state
    normal = model.contact_report(anchor, platform=False).finger_normal
    axis = model.closing_axis
    shift = np.array([0.4, 1.0e-3, -2.0e-3])  # along the closing axis it does not count
    moved = dataclasses.replace(anchor, positions=anchor.positions + shift)
    np.testing.assert_allclose(patch_slip(model, moved, anchor, normal),
                               np.linalg.norm(shift - (shift @ axis) * axis), rtol=1e-12)
    # A rotation about the closing axis through finger 0's centre of pressure: that patch has
    # not slid (it pivots); finger 1's, whose centre is near the same axis, hardly.
    weights = np.linalg.norm(normal[0], axis=1)
    centre = weights @ anchor.positions[model.surface_ids] / weights.sum()
    angle = 0.2
    c, s = np.cos(angle), np.sin(angle)
    turn = np.eye(3) * c + s * np.cross(np.eye(3), axis) + (1 - c) * np.outer(axis, axis)
    turned = dataclasses.replace(anchor, positions=(anchor.positions - centre) @ turn.T + centre)
    slides = patch_slip(model, turned, anchor, normal)
    motion = np.linalg.norm(turned.positions - anchor.positions, axis=1).max()
    assert slides[0] < 1e-9 * motion and slides[1] < 0.1 * motion


def test_a_level_that_runs_away_stops_at_the_patch_slip_cut_off_and_a_hold_is_unchanged(
        cylinder):
    # SolveOptions.max_patch_slip (the shake's early stop of a level without equilibrium):
    # far above the friction capacity the patch slides past it and the solve stops there; a
    # level that holds never comes near it and is solved bit for bit as without it.
    from softgrasp.errors import SolverDivergedError
    from softgrasp.sim.model import DisplacementDrive
    from softgrasp.sim.shake import SHAKE_NEWTON_ITERATIONS, shake_options
    from softgrasp.sim.step import step

    sim = squeezed(cylinder, youngs_modulus=2e6, force=10.0)
    model, anchor = sim.model, sim.state
    frame = sim.contact_frame()
    coulomb = 2 * 0.8 * 0.5 * (frame.finger_force(0) + frame.finger_force(1)) / frame.object_mass
    locked = dataclasses.replace(sim.control, drive=DisplacementDrive(anchor.closing),
                                 platform=False, friction_anchor=anchor)
    options = shake_options(sim.options)
    watched = dataclasses.replace(options, max_patch_slip=0.0105)
    up = np.array([0.0, 0.0, 1.0])
    held = dataclasses.replace(locked, body_acceleration=-0.5 * coulomb * up)
    plain, cut = step(model, anchor, held, options), step(model, anchor, held, watched)
    np.testing.assert_array_equal(plain.state.positions, cut.state.positions)
    assert plain.iterations == cut.iterations
    away = dataclasses.replace(locked, body_acceleration=-3.0 * coulomb * up)
    with pytest.raises(SolverDivergedError, match="contact patch slides") as error:
        step(model, anchor, away, watched)
    assert error.value.iterations < SHAKE_NEWTON_ITERATIONS


def test_closing_axis_failure_is_contact_loss_at_the_preload_quasi_static_and_dynamic(cylinder):
    # Along the closing axis the load pushes the object away from one finger, whose normal
    # force N falls by half the load until it is gone: a = 2 N / m (both fingers equally
    # compliant). DefGraspSim's ramp with inertia loses the contact a little later: the
    # response lags the load (measured 18.6 against 17.7 quasi-static and 16.8 for a = 2 N / m;
    # 18.6 / 18.6 / 18.45 at time steps of 2 / 1 / 0.5 ms: docs/ground-truth.md#contact-loss).
    closing = gravity_directions(16)[[4]]
    sim = squeezed(cylinder, force=5.0)
    quasi = run_shake(sim, squeeze_force=5.0, pickup=False, directions=closing)
    report = sim.model.contact_report(sim.state, platform=False)  # the base state
    preload = np.linalg.norm(report.finger_normal, axis=2).sum(axis=1)
    unloaded = 1 if closing[0] @ sim.model.closing_axis > 0 else 0
    expected = 2 * preload[unloaded] / sim.model.object_mass
    assert quasi.failure_modes == ("contact_lost",)
    assert quasi.failure_accelerations[0] == pytest.approx(expected, rel=0.10)
    dynamic = run_shake(squeezed(cylinder, force=5.0), squeeze_force=5.0, pickup=False,
                        directions=closing, criterion="contact-loss")
    assert dynamic.criterion == "contact-loss" and dynamic.failure_modes == ("contact_lost",)
    assert quasi.failure_accelerations[0] <= dynamic.failure_accelerations[0] \
        <= 1.10 * quasi.failure_accelerations[0]
    run = run_dynamic_shake(sim, direction=closing[0])  # from the base state, the same ramp
    assert run.mode == "contact_lost" and run.level == dynamic.failure_accelerations[0]


MIRROR_PAIRS = ((0, 2), (5, 7))
"""Directions that x -> -x maps onto each other: an oblique one in the pad plane's upper half
and a horizontal one between the closing and the approach axis."""


def test_mirror_symmetric_directions_of_a_symmetric_grasp_agree(symmetric_cylinder):
    dirs = gravity_directions(16)
    for a, b in MIRROR_PAIRS:
        np.testing.assert_allclose(dirs[a] * [-1.0, 1.0, 1.0], dirs[b], atol=1e-12)
    sim = squeezed(symmetric_cylinder, force=5.0)
    order = [j for pair in MIRROR_PAIRS for j in pair]
    result = run_shake(sim, squeeze_force=5.0, pickup=False, directions=dirs[order])
    levels = dict(zip(order, result.failure_accelerations, strict=True))
    for a, b in MIRROR_PAIRS:
        assert levels[a] == pytest.approx(levels[b], rel=0.03), (a, b, levels)


def test_answers_do_not_depend_on_order_first_level_or_workers(symmetric_cylinder):
    dirs = gravity_directions(16)[[1, 12]]
    first = run_shake(squeezed(symmetric_cylinder, force=5.0), squeeze_force=5.0,
                      pickup=False, directions=dirs)
    other = run_shake(squeezed(symmetric_cylinder, force=5.0), squeeze_force=5.0,
                      pickup=False, directions=dirs[::-1], guess_scale=0.6, workers=2)
    np.testing.assert_allclose(other.failure_accelerations[::-1], first.failure_accelerations,
                               rtol=0.02)
    assert (first.levels > 1).all()  # real ramps, not a lucky first level


def test_a_ladder_reaches_the_levels_the_search_reaches(cylinder):
    """The ladder asks its levels directly and searches between two of them only where the
    upper one failed in a way that may hold from closer by: each direction reaches exactly the
    levels at or below the searched failure level, and records at most that level."""
    directions = [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]  # pad plane (about 27), closing axis (36)
    searched = run_shake(squeezed(cylinder, youngs_modulus=2e6, force=10.0), squeeze_force=10.0,
                         pickup=False, directions=directions, max_acceleration=60.0,
                         resolution=0.5)
    # 5 -> 20 on the closing axis fails on the jump (the lag does not converge) but holds
    # when approached from closer by; 30 -> 50 there, and 20 -> 30 in the pad plane, fail
    rungs = (5.0, 20.0, 30.0, 50.0)
    ladder = run_shake(squeezed(cylinder, youngs_modulus=2e6, force=10.0), squeeze_force=10.0,
                       pickup=False, directions=directions, ladder=rungs, resolution=0.5)
    assert ladder.max_acceleration == 50.0 and ladder.statuses == ("failed", "failed")
    for level, found in zip(searched.failure_accelerations, ladder.failure_accelerations,
                            strict=True):
        assert all(abs(level - r) > 0.5 + 0.01 * level for r in rungs)  # no rung in doubt
        assert [r <= found for r in rungs] == [r <= level for r in rungs]
        assert found <= level + 0.5 + 0.01 * level
    # the pad plane's 30 has no equilibrium, so its ladder ends at 20; the closing axis's 50
    # loses contact, which can hold from closer by, so the search below 50 finds its level
    assert ladder.failure_accelerations[0] == 20.0
    assert ladder.failure_accelerations[1] == pytest.approx(
        searched.failure_accelerations[1], abs=0.5 + 0.01 * searched.failure_accelerations[1])

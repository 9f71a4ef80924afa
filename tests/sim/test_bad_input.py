"""Bad input raises specific errors that name the problem; divergence reports its numbers."""

from __future__ import annotations

import numpy as np
import pytest

from softgrasp.errors import (
    InvalidConfigError,
    InvalidGraspError,
    InvalidMaterialError,
    SolverDivergedError,
)
from softgrasp.fem.material import Material
from softgrasp.geometry.primitives import box_tet_mesh
from softgrasp.sim import ForceDrive, Grasp, ProtocolSqueeze, SolverSettings

from .conftest import make_sim

pytestmark = pytest.mark.sim


def test_gripper_starting_inside_the_object():
    big = box_tet_mesh([0.12, 0.04, 0.04], [3, 1, 1])          # wider than the 80 mm opening
    with pytest.raises(InvalidGraspError, match="inside the object"):
        ProtocolSqueeze(target_force=2.0, steps=1).run(make_sim(big))


def test_pose_that_never_touches(small_box):
    far = (0.5, 0.0, 0.1, 0.0, 1.0, 0.0, 0.0)                   # grasp centre 0.5 m away
    with pytest.raises(InvalidGraspError, match="without touching"):
        ProtocolSqueeze(target_force=2.0, steps=1).run(make_sim(small_box, pose=far))


@pytest.mark.parametrize("pose", [(np.nan, 0, 0.1, 0, 1, 0, 0), (0, 0, 0.1, 0, 0, 0, 0),
                                  (0, 0, 0.1, 1, 0, 0)])
def test_bad_pose(pose):
    with pytest.raises(InvalidGraspError, match="pose|quaternion"):
        Grasp.from_pose(pose)


@pytest.mark.parametrize("options, name", [({"youngs_modulus": -1.0}, "youngs_modulus"),
                                           ({"youngs_modulus": 0.0}, "youngs_modulus"),
                                           ({"density": 0.0}, "density"),
                                           ({"poisson_ratio": 0.5}, "poisson_ratio")])
def test_non_positive_material(options, name):
    with pytest.raises(InvalidMaterialError, match=name):
        Material(**options)


@pytest.mark.parametrize("options, name", [({"dhat": -1e-4}, "dhat"), ({"friction": -0.1},
                                            "friction"), ({"max_newton_iterations": 0},
                                                          "max_newton_iterations")])
def test_bad_settings(options, name):
    with pytest.raises(InvalidConfigError, match=name):
        SolverSettings(**options)


@pytest.mark.parametrize("options", [{"steps": 0}, {"target_force": -1.0},
                                     {"levels": [1.0, float("nan")]}])
def test_bad_protocol(options):
    with pytest.raises(InvalidConfigError):
        ProtocolSqueeze(**options)


def test_provoked_non_convergence_reports_its_numbers(small_box):
    sim = make_sim(small_box, settings=SolverSettings(max_newton_iterations=2))
    sim.approach()
    with pytest.raises(SolverDivergedError) as info:
        sim.step(ForceDrive(50.0), step_index=4)
    error = info.value
    assert error.step == 4
    assert error.iterations == 2
    assert np.isfinite(error.residual) and error.residual > 0
    assert "step 4" in str(error)


def _recording(distance):
    samples = []

    def at(travelled):
        found = distance(travelled)
        samples.append((travelled, found))
        return found
    return at, samples


@pytest.mark.parametrize("name, distance", [
    # A slanted face: closing by the distance gains only 5 % of it per query (the plain
    # iteration would need about 100 queries).
    ("slanted", lambda m: max(0.0, 4e-3 - 0.05 * m)),
    # A corner: the distance falls twice as fast as the travel, so the plain step overshoots
    # by as much as it corrects and cycles.
    ("corner", lambda m: max(0.0, 2.0 * (3e-3 - m))),
])
def test_bracketed_approach_reaches_the_gap_where_closing_by_the_distance_does_not(name,
                                                                                  distance):
    from softgrasp.sim.model import _bracketed_approach

    gap, tolerance = 4e-4, 1e-5
    at, samples = _recording(distance)
    moved = 0.0
    for _ in range(3):                # the plain iteration's first queries
        moved += at(moved) - gap
    travelled, found = _bracketed_approach(at, samples, gap, tolerance, travel=0.08)
    assert abs(found - gap) < tolerance
    assert found == distance(travelled)
    assert len(samples) < 3 + 40


def test_bracketed_approach_gives_up_when_closing_does_not_change_the_distance():
    from softgrasp.sim.model import _bracketed_approach

    at, samples = _recording(lambda m: 4e-5)   # a finger's side runs along the object
    at(0.0)
    _, found = _bracketed_approach(at, samples, 4e-4, 1e-5, travel=0.08)
    assert found == 4e-5              # the caller names this case ("its side ... faces")


def test_bracketed_approach_stops_short_where_the_distance_jumps_across_the_gap():
    from softgrasp.sim.model import _bracketed_approach

    gap, tolerance, jump = 4e-4, 1e-6, 3.6e-3

    def distance(m):                  # a new face comes into reach at the jump
        return 4e-3 - m if m < jump - 1e-5 else (gap + 5e-6 if m < jump else gap - 5e-6)

    at, samples = _recording(distance)
    moved = 0.0
    for _ in range(3):
        moved += at(moved) - gap
    travelled, found = _bracketed_approach(at, samples, gap, tolerance, travel=0.08)
    assert found == gap + 5e-6        # the farther side: short of the gap, never through it
    assert jump - 1e-8 < travelled < jump

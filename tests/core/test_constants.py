"""One value per constant (``softgrasp.constants``): the simulator, the ground truth, the metrics,
the experiments and the command line agree on gravity and on every shared default."""

import ast
import inspect
from pathlib import Path

import numpy as np
import pytest

import softgrasp
from softgrasp import constants

PACKAGE = Path(softgrasp.__file__).parent


def test_simulated_weight_and_metric_weight_are_the_same():
    """The FEM body load of a mesh (lumped masses x the simulator's gravity) equals the m g the
    gravity metric caps at, and the one DefGraspSim's target force uses."""
    from softgrasp.fem.inertia import STANDARD_GRAVITY, gravity_gradient, lumped_masses
    from softgrasp.geometry.primitives import box_tet_mesh
    from softgrasp.metrics import STANDARD_GRAVITY as METRIC_GRAVITY
    from softgrasp.sim.protocols import DEFGRASPSIM_GRAVITY
    from softgrasp.sim.scene import Scene

    mesh = box_tet_mesh((0.04, 0.03, 0.05), (3, 3, 3))
    masses = lumped_masses(mesh, 1000.0)
    simulated = -gravity_gradient(masses, STANDARD_GRAVITY).reshape(-1, 3).sum(axis=0)
    mass = 1000.0 * mesh.volume
    np.testing.assert_allclose(simulated, [0.0, 0.0, -mass * METRIC_GRAVITY], rtol=1e-12)
    assert DEFGRASPSIM_GRAVITY == METRIC_GRAVITY == constants.GRAVITY == 9.81
    assert Scene.__dataclass_fields__["gravity"].default_factory().tolist() == [0, 0, -9.81]
    with pytest.raises(ValueError):
        constants.GRAVITY_VECTOR[2] = -9.80665  # read-only


def test_shared_defaults_have_one_value():
    from softgrasp.experiments.config import MaterialConfig, MetricsConfig, ShakeConfig
    from softgrasp.fem.material import Material
    from softgrasp.geometry.directions import gravity_directions
    from softgrasp.sampling import sample_antipodal_grasps
    from softgrasp.sim import shake
    from softgrasp.sim.settings import ModelSettings, SolverSettings
    from softgrasp.wrench import DEFAULT_EDGE_COUNT, DEFAULT_FRICTION

    frictions = {DEFAULT_FRICTION, MetricsConfig().friction, SolverSettings().friction,
                 ModelSettings().friction,
                 inspect.signature(sample_antipodal_grasps).parameters["friction"].default}
    assert frictions == {constants.FRICTION}
    assert DEFAULT_EDGE_COUNT == MetricsConfig().edge_count == constants.CONE_EDGE_COUNT
    assert (shake.DEFAULT_MAX_ACCELERATION, shake.DEFAULT_RESOLUTION,
            shake.DEFAULT_RELATIVE_RESOLUTION, shake.DYNAMIC_TIME_STEP) == \
        (ShakeConfig().max_acceleration, ShakeConfig().resolution,
         ShakeConfig().relative_resolution, ShakeConfig().time_step) == \
        (constants.SHAKE_MAX_ACCELERATION, constants.SHAKE_RESOLUTION,
         constants.SHAKE_RELATIVE_RESOLUTION, constants.SHAKE_TIME_STEP)
    material = (constants.YOUNGS_MODULUS, constants.POISSON_RATIO, constants.DENSITY)
    assert (Material().youngs_modulus, Material().poisson_ratio, Material().density) == \
        (MaterialConfig().youngs_modulus, MaterialConfig().poisson_ratio,
         MaterialConfig().density) == material
    assert gravity_directions().shape == (constants.DIRECTION_COUNT, 3)


@pytest.mark.parametrize("command, option, value", [
    ("squeeze", "friction", constants.FRICTION), ("squeeze", "density", constants.DENSITY),
    ("squeeze", "youngs_modulus", constants.YOUNGS_MODULUS),
    ("squeeze", "poisson_ratio", constants.POISSON_RATIO),
    ("plan", "friction", constants.FRICTION), ("sample", "friction", constants.FRICTION),
    ("metrics", "friction", constants.FRICTION), ("metrics", "edges", constants.CONE_EDGE_COUNT),
    ("shake", "max_acceleration", constants.SHAKE_MAX_ACCELERATION),
    ("shake", "resolution", constants.SHAKE_RESOLUTION),
    ("shake", "relative_resolution", constants.SHAKE_RELATIVE_RESOLUTION),
    ("shake", "time_step", constants.SHAKE_TIME_STEP),
    ("objects", "resolution", "coarse"),
])
def test_command_line_defaults_are_the_constants(command, option, value):
    import argparse
    import importlib

    parser = argparse.ArgumentParser()
    importlib.import_module(f"softgrasp.cli._{command}").add_args(parser)
    assert parser.get_default(option) == value


def test_gravity_is_written_once():
    """No other module of softgrasp spells g as a number (9.81 or 9.80665)."""
    offenders = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.name == "constants.py" and path.parent == PACKAGE:
            continue
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Constant) and type(node.value) is float \
                    and abs(abs(node.value) - 9.81) < 0.01:
                offenders.append(f"{path.relative_to(PACKAGE)}:{node.lineno}: {node.value}")
    assert not offenders, "use softgrasp.constants.GRAVITY:\n" + "\n".join(offenders)

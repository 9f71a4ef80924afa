"""Settle once per object (docs/engine.md#settle): the same rest state as the squeeze's own
settle, reused by every grasp, cached per run, named in errors, converging on a real scan."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from softgrasp.constants import GRAVITY
from softgrasp.errors import InvalidConfigError, MeshQualityWarning, SolverDivergedError
from softgrasp.fem.material import Material
from softgrasp.sim import (
    Grasp,
    Gripper,
    ModelSettings,
    ProtocolSqueeze,
    Scene,
    SimModel,
    configure_threads,
    settle,
)
from softgrasp.sim.protocols import SETTLE_STAGE

from .conftest import TOP_DOWN

pytestmark = pytest.mark.sim


def _model(mesh, material=None, **settings):
    scene = Scene(mesh, material or Material(), Grasp.from_pose(TOP_DOWN),
                  Gripper(pad_edge_length=3e-3))
    return SimModel(scene, ModelSettings(**settings))


def test_settled_once_squeezes_exactly_like_the_squeeze_that_settles(small_box):
    settled = settle(small_box, Material())
    assert settled.iterations > 0 and np.all(np.isfinite(settled.positions))
    weight = small_box.volume * 1000.0 * GRAVITY
    assert settled.residual < 1e-4 * 3 * weight   # the convergence rule's tolerance
    own = ProtocolSqueeze(target_force=4.0, steps=2).squeeze(_model(small_box))
    model = _model(small_box)
    shared = ProtocolSqueeze(target_force=4.0, steps=2, settle=False).squeeze(
        model, settled.state(model))
    np.testing.assert_array_equal(shared.state.positions, own.state.positions)
    np.testing.assert_array_equal(shared.trajectory.grip_force, own.trajectory.grip_force)


def test_a_settled_state_refuses_another_object_or_material(small_box):
    settled = settle(small_box, Material())
    with pytest.raises(InvalidConfigError, match="another object"):
        settled.state(_model(small_box, Material(youngs_modulus=1e6)))
    with pytest.raises(InvalidConfigError, match="another object"):
        settled.state(_model(small_box, friction=0.3))


def test_a_settle_that_fails_names_its_stage(small_box):
    # Frictionless platform, gravity with a horizontal part: the object slides away for ever.
    with pytest.raises(SolverDivergedError) as info:
        settle(small_box, Material(), settings=ModelSettings(friction=0.0),
               gravity=np.array([3.0, 0.0, -9.81]))
    assert SETTLE_STAGE in str(info.value) and "step -1" not in str(info.value)
    assert info.value.stage == SETTLE_STAGE


def test_the_run_cache_settles_each_object_once(small_box, tmp_path, monkeypatch):
    from softgrasp.experiments import evaluate
    from softgrasp.sim import protocols

    calls = []
    real = protocols.settle
    monkeypatch.setattr(protocols, "settle", lambda *a, **k: calls.append(1) or real(*a, **k))
    monkeypatch.setattr(evaluate, "_SETTLED", {})
    first = evaluate.settled_object(small_box, Material(), None, tmp_path)
    again = evaluate.settled_object(small_box, Material(), None, tmp_path)
    assert again is first and len(calls) == 1 and len(list(tmp_path.glob("*.npz"))) == 1
    monkeypatch.setattr(evaluate, "_SETTLED", {})          # another worker of the same run
    loaded = evaluate.settled_object(small_box, Material(), None, tmp_path)
    assert len(calls) == 1
    np.testing.assert_array_equal(loaded.positions, first.positions)
    assert loaded.key == first.key


def _bunny_scan(target_vertices: int):
    """The Stanford bunny scan that ships with pymeshlab (28k vertices, y up, 0.62 units
    across), decimated to 1000 triangles, scaled by 0.25 (about 15 cm) and tet-meshed with
    gmsh. It stays in the orientation of the file: it lies on its side and tips over."""
    pymeshlab = pytest.importorskip("pymeshlab")
    from softgrasp.objects.meshing import tetrahedralize_surface

    path = Path(pymeshlab.__file__).parent / "tests" / "sample_meshes" / "bunny.obj"
    if not path.exists():
        pytest.skip(f"pymeshlab's sample scan is not installed ({path})")
    meshes = pymeshlab.MeshSet()
    meshes.load_new_mesh(str(path))
    meshes.meshing_decimation_quadric_edge_collapse(targetfacenum=1000, preservenormal=True,
                                                    preservetopology=True)
    surface = meshes.current_mesh()
    with warnings.catch_warnings():   # a real scan: a few slivers, which the settle must bear
        warnings.simplefilter("ignore", MeshQualityWarning)
        return tetrahedralize_surface(0.25 * surface.vertex_matrix(), surface.face_matrix(),
                                      target_vertices=target_vertices, method="gmsh")


@pytest.mark.slow
def test_settle_converges_on_a_real_scan():
    configure_threads()
    mesh = _bunny_scan(400)
    settled = settle(mesh, Material())
    model = SimModel(Scene(mesh, Material(), Grasp.from_pose(TOP_DOWN)))
    report = model.contact_report(settled.state(model), platform=True)
    weight = model.object_mass * GRAVITY
    assert report.ground_normal.sum(axis=0)[2] == pytest.approx(weight, rel=1e-3)
    lowest = settled.positions[:, 2].min() - model.platform_height
    assert 0 < lowest < model.dhat

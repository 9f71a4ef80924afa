"""ContactFrame validation and Trajectory save/load round trips."""

import numpy as np
import pytest

from softgrasp.contacts import ContactFrame, Trajectory
from softgrasp.errors import InvalidContactsError, TrajectoryFormatError


def make_frame(time=0.0, k=4, seed=0, **overrides):
    rng = np.random.default_rng(seed)
    normals = rng.normal(size=(k, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    fields = dict(
        time=time,
        points=rng.normal(scale=0.01, size=(k, 3)),
        normals=normals,
        normal_forces=rng.uniform(0.1, 2.0, size=k),
        finger_ids=np.arange(k) % 2,
        object_com=np.zeros(3),
        object_mass=0.25,
        grip_force=1.5,
    )
    fields.update(overrides)
    return ContactFrame(**fields)


def test_frame_is_frozen_and_read_only():
    frame = make_frame()
    with pytest.raises(AttributeError):
        frame.time = 1.0
    with pytest.raises(ValueError):
        frame.points[0, 0] = 1.0
    assert frame.finger_ids.dtype == np.int8
    assert frame.contact_counts() == (2, 2)
    assert frame.finger_force(0) == pytest.approx(frame.normal_forces[[0, 2]].sum())


def test_empty_frame_is_valid():
    frame = ContactFrame(0.0, np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0),
                         np.zeros(3), 1.0)
    assert frame.contact_count == 0


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"points": np.zeros((4, 2))}, "points"),
        ({"normals": np.ones((4, 3))}, "normals"),
        ({"normal_forces": np.array([1.0, -0.5, 1.0, 1.0])}, "normal_forces"),
        ({"normal_forces": np.array([1.0, np.nan, 1.0, 1.0])}, "normal_forces"),
        ({"finger_ids": np.array([0, 1, 2, 0])}, "finger_ids"),
        ({"object_mass": 0.0}, "object_mass"),
        ({"object_com": np.array([0.0, np.inf, 0.0])}, "object_com"),
        ({"grip_force": -1.0}, "grip_force"),
        ({"friction_forces": np.zeros((3, 3))}, "friction_forces"),
        ({"closing_axis": np.array([2.0, 0.0, 0.0])}, "closing_axis"),
        ({"time": float("nan")}, "time"),
    ],
)
def test_bad_frames_name_the_field(overrides, field):
    with pytest.raises(InvalidContactsError, match=field):
        make_frame(**overrides)


def test_invalid_contacts_error_is_a_value_error():
    with pytest.raises(ValueError):
        make_frame(object_mass=-1.0)


def make_trajectory(steps=3):
    frames = tuple(
        make_frame(time=0.1 * i, k=2 + i, seed=i,
                   friction_forces=None if i == 0 else np.full((2 + i, 3), 0.01 * i),
                   closing_axis=np.array([1.0, 0.0, 0.0]) if i else None,
                   lateral_axis=np.array([0.0, 1.0, 0.0]))
        for i in range(steps)
    )
    return Trajectory(
        frames=frames,
        torque_scale=0.05,
        scalars={"newton_iterations": np.arange(steps), "residual_m": np.linspace(0, 1, steps)},
        fields={"positions": np.random.default_rng(1).normal(size=(steps, 5, 3))},
        metadata={"object": "test", "seed": 3, "youngs_modulus_pa": 2e5},
    )


@pytest.mark.parametrize("suffix", [".npz", ".h5"])
def test_trajectory_round_trip(tmp_path, suffix):
    original = make_trajectory()
    path = original.save(tmp_path / f"traj{suffix}")
    loaded = Trajectory.load(path)
    assert len(loaded) == len(original)
    assert loaded.torque_scale == original.torque_scale
    assert dict(loaded.metadata) == dict(original.metadata)
    for a, b in zip(original.frames, loaded.frames, strict=True):
        for name in ("points", "normals", "normal_forces", "finger_ids", "object_com"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
        for name in ("friction_forces", "closing_axis", "lateral_axis"):
            if getattr(a, name) is None:
                assert getattr(b, name) is None
            else:
                np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
        assert (a.time, a.object_mass, a.grip_force) == (b.time, b.object_mass, b.grip_force)
    np.testing.assert_array_equal(loaded.scalars["newton_iterations"],
                                  original.scalars["newton_iterations"])
    np.testing.assert_array_equal(loaded.fields["positions"], original.fields["positions"])
    assert not list(tmp_path.glob(".*tmp*")), "temporary file left behind"


def test_trajectory_rejects_unordered_frames_and_bad_series():
    a, b = make_frame(time=1.0), make_frame(time=0.5)
    with pytest.raises(InvalidContactsError, match="time order"):
        Trajectory(frames=(a, b), torque_scale=0.1)
    with pytest.raises(InvalidContactsError, match="leading axis"):
        Trajectory(frames=(b, a), torque_scale=0.1, scalars={"x": np.zeros(3)})
    with pytest.raises(InvalidContactsError, match="torque_scale"):
        Trajectory(frames=(b, a), torque_scale=0.0)


def test_frame_at_force():
    frames = tuple(make_frame(time=i, grip_force=f) for i, f in enumerate([0.0, 1.0, 2.5, 2.0]))
    trajectory = Trajectory(frames=frames, torque_scale=0.1)
    assert trajectory.frame_at_force(2.0) == 2
    assert trajectory.frame_at_force(3.0) is None


@pytest.mark.parametrize("content", [b"", b"not a zip file at all"])
def test_corrupt_files_raise_format_error(tmp_path, content):
    path = tmp_path / "bad.npz"
    path.write_bytes(content)
    with pytest.raises(TrajectoryFormatError, match="bad.npz"):
        Trajectory.load(path)


def test_missing_and_foreign_files(tmp_path):
    with pytest.raises(TrajectoryFormatError, match="no trajectory file"):
        Trajectory.load(tmp_path / "missing.h5")
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(TrajectoryFormatError, match="not a softgrasp trajectory"):
        Trajectory.load(tmp_path / "other.npz")
    with pytest.raises(TrajectoryFormatError, match="extension"):
        make_trajectory().save(tmp_path / "x.txt")

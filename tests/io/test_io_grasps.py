"""DefGraspSim grasp files (HDF5 ``poses``) and JSON: round trips, foreign files, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from softgrasp.errors import InvalidGraspError, InvalidInputError
from softgrasp.geometry.transforms import rotation_about_axis
from softgrasp.io.grasps import matrices_to_poses, poses_to_matrices, read_grasps, write_grasps


def random_poses(count: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    quaternions = rng.normal(size=(count, 4))
    quaternions /= np.linalg.norm(quaternions, axis=1, keepdims=True)
    quaternions[quaternions[:, 0] < 0] *= -1
    return np.hstack([rng.uniform(-0.1, 0.1, size=(count, 3)), quaternions])


@pytest.mark.parametrize("suffix", [".h5", ".hdf5", ".json"])
@pytest.mark.parametrize("seed", [0, 1])
def test_round_trip(tmp_path, suffix, seed):
    poses = random_poses(7, seed)
    path = tmp_path / f"grasps{suffix}"
    write_grasps(path, poses)
    np.testing.assert_array_equal(read_grasps(path), poses)
    assert [p.name for p in tmp_path.iterdir()] == [path.name]


def test_matrices_in_and_out(tmp_path):
    poses = random_poses(5, 2)
    X = poses_to_matrices(poses)
    assert X.shape == (5, 4, 4)
    np.testing.assert_allclose(matrices_to_poses(X), poses, atol=1e-12)
    write_grasps(tmp_path / "m.h5", X)
    np.testing.assert_allclose(read_grasps(tmp_path / "m.h5"), poses, atol=1e-12)


def test_defgraspsim_file_is_read(tmp_path):
    """A file as DefGraspSim's sampler writes it: only a ``poses`` dataset (plus others)."""
    import h5py

    poses = random_poses(3, 3)
    path = tmp_path / "rectangle_grasps.h5"
    with h5py.File(path, "w") as handle:
        handle["poses"] = poses
        handle["widths"] = np.zeros(3)
    np.testing.assert_array_equal(read_grasps(path), poses)
    with h5py.File(tmp_path / "ours.h5", "w"):
        pass
    write_grasps(tmp_path / "ours.h5", poses)
    with h5py.File(tmp_path / "ours.h5", "r") as handle:
        assert list(handle.keys()) == ["poses"]
        assert handle["poses"].shape == (3, 7) and handle["poses"].dtype == np.float64


def test_json_is_for_people(tmp_path):
    poses = random_poses(2, 4)
    write_grasps(tmp_path / "g.json", poses)
    document = json.loads((tmp_path / "g.json").read_text())
    assert document["format"] == "softgrasp.grasps" and "qw" in document["convention"]
    (tmp_path / "bare.json").write_text(json.dumps(poses.tolist()))
    np.testing.assert_array_equal(read_grasps(tmp_path / "bare.json"), poses)
    (tmp_path / "empty.json").write_text("[]")
    assert read_grasps(tmp_path / "empty.json").shape == (0, 7)


def test_bad_grasps(tmp_path):
    xyzw = random_poses(2, 5)
    xyzw[:, 3:] *= 2.0
    with pytest.raises(InvalidGraspError, match="norm"):
        write_grasps(tmp_path / "g.h5", xyzw)
    with pytest.raises(InvalidGraspError, match=r"\(N, 7\)"):
        write_grasps(tmp_path / "g.h5", np.zeros((3, 6)))
    nan = random_poses(2, 6)
    nan[1, 0] = np.nan
    with pytest.raises(InvalidGraspError, match="row 1"):
        write_grasps(tmp_path / "g.h5", nan)
    with pytest.raises(InvalidInputError, match="suffix"):
        write_grasps(tmp_path / "g.csv", random_poses(1, 0))
    assert not list(tmp_path.iterdir())


def test_bad_files(tmp_path):
    import h5py

    with pytest.raises(InvalidInputError, match="no such file"):
        read_grasps(tmp_path / "missing.h5")
    with h5py.File(tmp_path / "other.h5", "w") as handle:
        handle["grasps"] = np.zeros((2, 7))
    with pytest.raises(InvalidInputError, match="no 'poses' dataset"):
        read_grasps(tmp_path / "other.h5")
    (tmp_path / "junk.h5").write_bytes(b"not hdf5")
    with pytest.raises(InvalidInputError, match="HDF5"):
        read_grasps(tmp_path / "junk.h5")
    (tmp_path / "junk.json").write_text("{")
    with pytest.raises(InvalidInputError, match="JSON"):
        read_grasps(tmp_path / "junk.json")
    (tmp_path / "future.json").write_text(json.dumps({"version": 99, "poses": []}))
    with pytest.raises(InvalidInputError, match="version 99"):
        read_grasps(tmp_path / "future.json")


def test_rotation_helpers_keep_w_nonnegative():
    X = np.eye(4)
    X[:3, :3] = rotation_about_axis([0, 0, 1], 3.0)
    pose = matrices_to_poses(X[None])[0]
    assert pose[3] >= 0
    np.testing.assert_allclose(poses_to_matrices(pose[None])[0], X, atol=1e-12)

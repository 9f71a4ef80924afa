"""Grasp files: DefGraspSim's HDF5 ``poses`` dataset, and JSON for people.

A grasp pose is one row ``[px, py, pz, qw, qx, qy, qz]``: the position of the grasp (hand)
frame origin [m] and its orientation as a scalar-first unit quaternion, both in the object frame
(z up). The grasp frame follows :mod:`softgrasp.geometry.gripper` (+z approach, fingers close
along x); the grasp centre is ``standoff`` (0.10 m) along +z from the origin.

- ``.h5`` / ``.hdf5``: dataset ``poses``, shape (N, 7), float64, exactly as DefGraspSim's
  ``<object>_grasps.h5`` (extra datasets in a file are ignored on reading). softgrasp adds the
  attributes ``format``, ``version`` and ``convention``; DefGraspSim ignores them.
- ``.json``: ``{"format": "softgrasp.grasps", "version": 1, "convention": ..., "poses":
  [[px, py, pz, qw, qx, qy, qz], ...]}``; a bare list of rows is also read.

Writes are atomic (temporary file + ``os.replace``).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from softgrasp._files import atomic_path
from softgrasp.errors import InvalidGraspError, InvalidInputError
from softgrasp.geometry.transforms import check_rigid, matrix_to_pose, pose_to_matrix

FILE_FORMAT = "softgrasp.grasps"
FILE_VERSION = 1
CONVENTION = ("rows [px, py, pz, qw, qx, qy, qz]: grasp-frame origin [m] and scalar-first "
              "quaternion in the object frame (z up); grasp frame +z approach, fingers close "
              "along x, grasp centre at z = standoff")
GRASP_SUFFIXES = (".h5", ".hdf5", ".json")


def poses_to_matrices(poses: ArrayLike) -> NDArray[np.float64]:
    """4x4 transforms ``X_object_grasp``, shape (N, 4, 4), of pose rows (N, 7)."""
    poses = _check_poses(poses)
    return np.stack([pose_to_matrix(row) for row in poses]) if len(poses) else np.zeros((0, 4, 4))


def matrices_to_poses(X_object_grasp: ArrayLike) -> NDArray[np.float64]:
    """Pose rows (N, 7) of rigid transforms (N, 4, 4); quaternions have w >= 0."""
    X = np.asarray(X_object_grasp, dtype=float)
    if X.ndim != 3 or X.shape[1:] != (4, 4):
        raise InvalidGraspError(f"transforms must have shape (N, 4, 4), got {X.shape}")
    return np.stack([matrix_to_pose(check_rigid(x)) for x in X]) if len(X) else np.zeros((0, 7))


def _check_poses(poses: ArrayLike) -> NDArray[np.float64]:
    poses = np.asarray(poses, dtype=float)
    if poses.ndim == 3 and poses.shape[1:] == (4, 4):
        return matrices_to_poses(poses)
    if poses.ndim != 2 or poses.shape[1] != 7:
        raise InvalidGraspError(
            f"grasp poses must have shape (N, 7) [px py pz qw qx qy qz] or (N, 4, 4), got "
            f"{poses.shape}")
    if not np.isfinite(poses).all():
        row = int(np.flatnonzero(~np.isfinite(poses).all(axis=1))[0])
        raise InvalidGraspError(f"grasp pose row {row} has NaN or inf: {poses[row].tolist()}")
    for row in poses:
        pose_to_matrix(row)  # raises on a quaternion that is not unit (wrong order, scaled)
    return poses


def write_grasps(path: str | os.PathLike, poses: ArrayLike) -> None:
    """Write grasp poses atomically to ``.h5``/``.hdf5`` (DefGraspSim) or ``.json``.

    Args:
        path: Output file; the suffix picks the format.
        poses: Pose rows (N, 7) [m, unit quaternion w-x-y-z] or transforms (N, 4, 4).

    Raises:
        InvalidGraspError: bad shape, non-finite values or a non-unit quaternion.
        InvalidInputError: unknown suffix.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in GRASP_SUFFIXES:
        raise InvalidInputError(f"{path}: unknown grasp-file suffix {suffix!r}; expected one of "
                                f"{', '.join(GRASP_SUFFIXES)}")
    poses = _check_poses(poses)
    with atomic_path(path) as temporary:
        if suffix == ".json":
            document = {"format": FILE_FORMAT, "version": FILE_VERSION, "convention": CONVENTION,
                        "poses": poses.tolist()}
            temporary.write_text(json.dumps(document, indent=1) + "\n", encoding="utf-8")
        else:
            import h5py

            with h5py.File(temporary, "w") as handle:
                handle.create_dataset("poses", data=poses, dtype="f8")
                handle.attrs["format"] = FILE_FORMAT
                handle.attrs["version"] = FILE_VERSION
                handle.attrs["convention"] = CONVENTION


def read_grasps(path: str | os.PathLike) -> NDArray[np.float64]:
    """Read grasp poses (N, 7) from ``.h5``/``.hdf5`` (dataset ``poses``) or ``.json``.

    Use :func:`poses_to_matrices` for the (N, 4, 4) transforms ``X_object_grasp``.

    Raises:
        InvalidInputError: missing file, unknown suffix, no ``poses`` dataset, corrupt file.
        InvalidGraspError: bad shape or a non-unit quaternion (e.g. x-y-z-w order).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in GRASP_SUFFIXES:
        raise InvalidInputError(f"{path}: unknown grasp-file suffix {suffix!r}; expected one of "
                                f"{', '.join(GRASP_SUFFIXES)}")
    if path.is_dir():
        raise InvalidInputError(f"{path}: is a folder, not a grasp file")
    if not path.is_file():
        raise InvalidInputError(f"{path}: no such file")
    poses = _read_json(path) if suffix == ".json" else _read_hdf5(path)
    if poses.size == 0:
        return np.zeros((0, 7))
    try:
        return _check_poses(poses)
    except InvalidGraspError as error:
        raise InvalidGraspError(f"{path}: {error}") from error


def _read_json(path: Path) -> NDArray[np.float64]:
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise InvalidInputError(f"{path}: not valid JSON: {error}") from error
    except OSError as error:
        raise InvalidInputError(f"{path}: cannot be read ({error.strerror or error})") from error
    if isinstance(document, dict):
        if "poses" not in document:
            raise InvalidInputError(f"{path}: JSON object has no 'poses' key")
        version = document.get("version", FILE_VERSION)
        if isinstance(version, bool) or version != FILE_VERSION:
            raise InvalidInputError(f"{path}: grasp-file version {version!r} is not supported "
                                    f"(this softgrasp reads version {FILE_VERSION})")
        document = document["poses"]
    try:
        return np.asarray(document, dtype=float)
    except (TypeError, ValueError) as error:
        raise InvalidGraspError(f"{path}: 'poses' must be rows of 7 numbers: {error}") from error


def _read_hdf5(path: Path) -> NDArray[np.float64]:
    import h5py

    try:
        with h5py.File(path, "r") as handle:
            if "poses" not in handle:
                raise InvalidInputError(
                    f"{path}: no 'poses' dataset (found: {', '.join(handle.keys()) or 'none'})"
                    f"; DefGraspSim grasp files store poses (N, 7)")
            item = handle["poses"]
            if not isinstance(item, h5py.Dataset):
                raise InvalidInputError(f"{path}: 'poses' is a group, not a dataset; "
                                        f"DefGraspSim grasp files store poses (N, 7) float64")
            if item.dtype.kind not in "fiu":
                raise InvalidGraspError(f"{path}: 'poses' holds {item.dtype} values, not "
                                        f"numbers; it must be (N, 7) float64")
            version = handle.attrs.get("version")
            if handle.attrs.get("format") is not None and version is not None:
                try:
                    number = float(np.asarray(version).item())
                except (TypeError, ValueError):
                    number = math.nan
                if number != FILE_VERSION:
                    raise InvalidInputError(
                        f"{path}: grasp-file version {version!r} is not supported (this "
                        f"softgrasp reads version {FILE_VERSION})")
            return np.asarray(item[()], dtype=float)
    except (OSError, KeyError) as error:  # KeyError: a dangling link
        raise InvalidInputError(f"{path}: not a readable HDF5 file: {error}") from error

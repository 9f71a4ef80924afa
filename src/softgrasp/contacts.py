"""Contact data: the seam between any simulator (or log) and the metrics.

A :class:`ContactFrame` is one time step of a grasp: the finger-object contacts on the object side,
in the object frame, plus the few object quantities the metrics need. A :class:`Trajectory` is the
ordered frames of one grasp with per-step scalars and fields; it saves to HDF5 (``.h5``) or
``.npz`` and loads back exactly.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from softgrasp._arrays import readonly
from softgrasp._files import atomic_path
from softgrasp.errors import InvalidContactsError, TrajectoryFormatError

UNIT_NORMAL_TOL = 1e-6
"""Allowed deviation of |normal| from 1."""

FINGER_LEFT, FINGER_RIGHT = 0, 1
FILE_FORMAT = "softgrasp.trajectory"
FILE_VERSION = 1



def _check_finite(name: str, values: NDArray) -> None:
    if values.dtype.kind == "f" and not np.isfinite(values).all():
        bad = np.argwhere(~np.isfinite(values))[0]
        raise InvalidContactsError(
            f"ContactFrame.{name} contains NaN or inf (first at index {tuple(bad.tolist())}: "
            f"{values[tuple(bad)]}); drop or repair that contact"
        )


@dataclass(frozen=True, eq=False)
class ContactFrame:
    """Finger-object contacts at one instant, object side, object frame (z up).

    Attributes:
        time: Simulation time [s].
        points: Contact points on the object [m], shape (contact_count, 3).
        normals: Unit contact normals pointing into the object (the direction of the force the
            finger applies to the object), shape (contact_count, 3).
        normal_forces: Normal force magnitudes [N], shape (contact_count,), >= 0.
        finger_ids: Finger of each contact, 0 = left, 1 = right, shape (contact_count,), int8.
        object_com: Object centre of mass [m], shape (3,).
        object_mass: Object mass [kg], > 0.
        grip_force: Squeeze force of the gripper at this instant [N], >= 0
            (the mean of the two fingers' normal forces, ``docs/metrics.md#inputs``).
        friction_forces: Tangential (friction) force vectors on the object [N],
            shape (contact_count, 3), or None when the source does not report them.
        closing_axis: Unit closing direction of the left finger (finger 0 moves along
            +closing_axis, finger 1 along -closing_axis), shape (3,), or None. Used to orient
            normals (``docs/metrics.md#inputs``).
        lateral_axis: Unit lateral axis of the gripper, fixes the friction-cone tangent frame
            (``docs/metrics.md#cones``), shape (3,), or None (fall back to the world axis least
            aligned with n).

    Raises:
        InvalidContactsError: on a wrong shape, NaN/inf, a non-unit normal, a negative force, a
            finger id other than 0/1, or a non-positive mass. The message names the field.
    """

    time: float
    points: NDArray[np.float64]
    normals: NDArray[np.float64]
    normal_forces: NDArray[np.float64]
    finger_ids: NDArray[np.int8]
    object_com: NDArray[np.float64]
    object_mass: float
    grip_force: float = 0.0
    friction_forces: NDArray[np.float64] | None = None
    closing_axis: NDArray[np.float64] | None = None
    lateral_axis: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        points = np.asarray(self.points, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3:
            if points.size == 0:
                points = points.reshape(0, 3)
            else:
                raise InvalidContactsError(
                    f"ContactFrame.points must have shape (k, 3), got {points.shape}"
                )
        k = len(points)
        expected: dict[str, tuple[tuple[int, ...], Any]] = {
            "points": ((k, 3), np.float64),
            "normals": ((k, 3), np.float64),
            "normal_forces": ((k,), np.float64),
            "finger_ids": ((k,), np.int8),
            "object_com": ((3,), np.float64),
        }
        optional = {"friction_forces": (k, 3), "closing_axis": (3,), "lateral_axis": (3,)}
        for name, (shape, dtype) in expected.items():
            raw = np.asarray(getattr(self, name))
            if raw.size == 0 and shape[0] == 0:
                raw = raw.reshape(shape)
            if raw.shape != shape:
                raise InvalidContactsError(
                    f"ContactFrame.{name} must have shape {shape}, got {raw.shape}"
                )
            if name == "finger_ids":
                if raw.size and not np.isin(raw, (FINGER_LEFT, FINGER_RIGHT)).all():
                    bad = raw[~np.isin(raw, (FINGER_LEFT, FINGER_RIGHT))][0]
                    raise InvalidContactsError(
                        f"ContactFrame.finger_ids must be 0 (left) or 1 (right), got {bad}"
                    )
            values = readonly(raw, dtype)
            _check_finite(name, values)
            object.__setattr__(self, name, values)
        for name, shape in optional.items():
            raw = getattr(self, name)
            if raw is None:
                continue
            raw = np.asarray(raw, dtype=float)
            if raw.size == 0 and shape[0] == 0:
                raw = raw.reshape(shape)
            if raw.shape != shape:
                raise InvalidContactsError(
                    f"ContactFrame.{name} must have shape {shape} or be None, got {raw.shape}"
                )
            values = readonly(raw, np.float64)
            _check_finite(name, values)
            object.__setattr__(self, name, values)
        for name in ("closing_axis", "lateral_axis"):
            axis = getattr(self, name)
            if axis is not None and abs(np.linalg.norm(axis) - 1.0) > UNIT_NORMAL_TOL:
                raise InvalidContactsError(
                    f"ContactFrame.{name} must be a unit vector, got |{name}| = "
                    f"{np.linalg.norm(axis):.6g}"
                )
        lengths = np.linalg.norm(self.normals, axis=1)
        off = np.flatnonzero(np.abs(lengths - 1.0) > UNIT_NORMAL_TOL)
        if off.size:
            raise InvalidContactsError(
                f"ContactFrame.normals must be unit vectors; contact {off[0]} has |n| = "
                f"{lengths[off[0]]:.6g} ({off.size} of {k} off by more than {UNIT_NORMAL_TOL:g})"
            )
        negative = np.flatnonzero(self.normal_forces < 0)
        if negative.size:
            raise InvalidContactsError(
                f"ContactFrame.normal_forces must be >= 0; contact {negative[0]} has "
                f"{self.normal_forces[negative[0]]:.6g} N"
            )
        for name in ("time", "object_mass", "grip_force"):
            value = getattr(self, name)
            try:
                value = float(value)
            except (TypeError, ValueError) as error:
                raise InvalidContactsError(
                    f"ContactFrame.{name} must be a number, got {value!r}"
                ) from error
            if not np.isfinite(value):
                raise InvalidContactsError(f"ContactFrame.{name} must be finite, got {value}")
            object.__setattr__(self, name, value)
        if not self.object_mass > 0:
            raise InvalidContactsError(
                f"ContactFrame.object_mass must be > 0 kg, got {self.object_mass}"
            )
        if self.grip_force < 0:
            raise InvalidContactsError(
                f"ContactFrame.grip_force must be >= 0 N, got {self.grip_force}"
            )

    @property
    def contact_count(self) -> int:
        """Number of contacts."""
        return len(self.points)

    def finger_force(self, finger: int) -> float:
        """Sum of the normal forces of one finger's contacts [N]."""
        return float(self.normal_forces[self.finger_ids == finger].sum())

    def contact_counts(self) -> tuple[int, int]:
        """Contacts on the (left, right) finger."""
        return (int(np.count_nonzero(self.finger_ids == FINGER_LEFT)),
                int(np.count_nonzero(self.finger_ids == FINGER_RIGHT)))


_FRAME_ARRAYS = ("points", "normals", "normal_forces", "finger_ids")
_FRAME_SCALARS = ("time", "object_mass", "grip_force")
_FRAME_OPTIONAL = ("friction_forces", "closing_axis", "lateral_axis")


@dataclass(frozen=True, eq=False)
class Trajectory:
    """The ordered contact frames of one grasp, with per-step scalars and fields.

    Attributes:
        frames: One :class:`ContactFrame` per load/time step, in order.
        torque_scale: Torque scale L [m], fixed per object (``docs/metrics.md#wrenches``: the
            largest distance from the rest centre of mass to a rest vertex), > 0.
        scalars: Per-step scalar series, each shape (step_count,), e.g. ``newton_iterations``,
            ``residual``, ``finger_force_left_n``. Names carry their unit as a suffix.
        fields: Per-step arrays with a leading step axis, e.g. ``positions`` (T, n, 3) [m],
            ``von_mises`` (T, m) [Pa], ``strain_energy`` (T, m) [J].
        metadata: JSON-serialisable facts about the run (object name, material, grasp pose,
            seed, library versions, status).

    Raises:
        InvalidContactsError: when frames are not in time order, or a series has the wrong length.
    """

    frames: tuple[ContactFrame, ...]
    torque_scale: float
    scalars: Mapping[str, NDArray] = field(default_factory=dict)
    fields: Mapping[str, NDArray] = field(default_factory=dict)
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        frames = tuple(self.frames)
        for i, frame in enumerate(frames):
            if not isinstance(frame, ContactFrame):
                raise InvalidContactsError(
                    f"Trajectory.frames[{i}] must be a ContactFrame, got {type(frame).__name__}"
                )
        object.__setattr__(self, "frames", frames)
        times = np.array([f.time for f in frames])
        if len(times) > 1 and np.any(np.diff(times) < 0):
            i = int(np.flatnonzero(np.diff(times) < 0)[0])
            raise InvalidContactsError(
                f"Trajectory.frames must be in time order; frame {i + 1} (t = {times[i + 1]}) "
                f"comes before frame {i} (t = {times[i]})"
            )
        scale = float(self.torque_scale)
        if not (np.isfinite(scale) and scale > 0):
            raise InvalidContactsError(f"Trajectory.torque_scale must be > 0 m, got {scale}")
        object.__setattr__(self, "torque_scale", scale)
        for attr in ("scalars", "fields"):
            checked = {}
            for name, values in dict(getattr(self, attr)).items():
                array = readonly(values, None if np.asarray(values).dtype.kind in "iub" else float)
                if array.ndim == 0 or len(array) != len(frames):
                    raise InvalidContactsError(
                        f"Trajectory.{attr}[{name!r}] must have a leading axis of length "
                        f"{len(frames)} (one per frame), got shape {array.shape}"
                    )
                if attr == "scalars" and array.ndim != 1:
                    raise InvalidContactsError(
                        f"Trajectory.scalars[{name!r}] must be 1-D, got shape {array.shape}"
                    )
                checked[name] = array
            object.__setattr__(self, attr, MappingProxyType(checked))
        metadata = dict(self.metadata)
        try:
            json.dumps(metadata)
        except TypeError as error:
            raise InvalidContactsError(
                f"Trajectory.metadata must be JSON-serialisable: {error}") from error
        object.__setattr__(self, "metadata", MappingProxyType(metadata))

    def __len__(self) -> int:
        return len(self.frames)

    @property
    def time(self) -> NDArray[np.float64]:
        """Time of each frame [s], shape (step_count,)."""
        return np.array([f.time for f in self.frames])

    @property
    def grip_force(self) -> NDArray[np.float64]:
        """Grip force of each frame [N], shape (step_count,)."""
        return np.array([f.grip_force for f in self.frames])

    def frame_at_force(self, target_force: float) -> int | None:
        """Index of the first frame whose grip force reaches ``target_force`` [N], else None."""
        reached = np.flatnonzero(self.grip_force >= target_force)
        return int(reached[0]) if reached.size else None

    # ------------------------------------------------------------------ saving and loading
    def save(self, path: str | os.PathLike) -> Path:
        """Write the trajectory atomically to ``path`` (``.h5``/``.hdf5`` or ``.npz``).

        The file is written to a temporary name in the same folder and renamed, so a crash never
        leaves a half-written file under ``path``.
        """
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix not in (".h5", ".hdf5", ".npz"):
            raise TrajectoryFormatError(
                f"unknown trajectory extension {path.suffix!r} for {path}; use .h5 or .npz"
            )
        flat = self._to_flat()
        with atomic_path(path) as temporary:
            if suffix == ".npz":
                with open(temporary, "wb") as stream:
                    # numpy's stub fears a key named allow_pickle; ours are fixed names
                    np.savez_compressed(stream, **flat)  # type: ignore[arg-type]
            else:
                import h5py

                with h5py.File(temporary, "w") as h5:
                    for name, values in flat.items():
                        if values.dtype.kind == "U":  # h5py stores text as variable-length str
                            h5.create_dataset(name, data=str(values.item()),
                                              dtype=h5py.string_dtype())
                            continue
                        options = {"compression": "gzip"} if values.size > 64 else {}
                        h5.create_dataset(name, data=values, **options)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> Trajectory:
        """Read a trajectory written by :meth:`save`.

        Raises:
            TrajectoryFormatError: if the file is missing, not a trajectory, or corrupt.
        """
        path = Path(path)
        if not path.is_file():
            raise TrajectoryFormatError(f"no trajectory file at {path}")
        suffix = path.suffix.lower()
        try:
            if suffix == ".npz":
                with np.load(path, allow_pickle=False) as data:
                    flat = {name: data[name] for name in data.files}
            elif suffix in (".h5", ".hdf5"):
                import h5py

                with h5py.File(path, "r") as h5:
                    flat = {}
                    h5.visititems(lambda name, item: flat.__setitem__(name, item[()])
                                  if isinstance(item, h5py.Dataset) else None)
            else:
                raise TrajectoryFormatError(
                    f"unknown trajectory extension {path.suffix!r} for {path}; use .h5 or .npz"
                )
        except TrajectoryFormatError:
            raise
        except Exception as error:  # corrupt files raise many types (OSError, zipfile, ValueError)
            raise TrajectoryFormatError(f"cannot read {path}: {error}") from error
        try:
            return cls._from_flat(flat, path)
        except TrajectoryFormatError:
            raise
        except (ValueError, TypeError, IndexError, KeyError, AttributeError) as error:
            # a damaged file (non-numeric version, short datasets, bad metadata JSON, frames
            # that fail ContactFrame's checks): name the file, not the array
            raise TrajectoryFormatError(
                f"{path} is not a valid softgrasp trajectory ({type(error).__name__}: "
                f"{error}); write it again with Trajectory.save or `softgrasp squeeze`") \
                from error

    def _to_flat(self) -> dict[str, NDArray]:
        counts = np.array([f.contact_count for f in self.frames], dtype=np.int64)
        flat: dict[str, NDArray] = {
            "format": np.array(FILE_FORMAT),
            "version": np.array(FILE_VERSION),
            "torque_scale": np.array(self.torque_scale),
            "metadata_json": np.array(json.dumps(dict(self.metadata), sort_keys=True)),
            "frames/contact_counts": counts,
            "frames/object_com": np.array([f.object_com for f in self.frames]).reshape(-1, 3),
        }
        for name in _FRAME_SCALARS:
            flat[f"frames/{name}"] = np.array([getattr(f, name) for f in self.frames], dtype=float)
        for name in _FRAME_ARRAYS:
            parts = [getattr(f, name) for f in self.frames]
            width = (3,) if name in ("points", "normals") else ()
            dtype = np.int8 if name == "finger_ids" else float
            flat[f"frames/{name}"] = (np.concatenate(parts) if parts
                                      else np.zeros((0, *width), dtype=dtype)).astype(dtype)
        for name in _FRAME_OPTIONAL:
            present = np.array([getattr(f, name) is not None for f in self.frames], dtype=bool)
            flat[f"frames/has_{name}"] = present
            if name == "friction_forces":
                parts = [f.friction_forces if f.friction_forces is not None
                         else np.zeros((f.contact_count, 3)) for f in self.frames]
                flat[f"frames/{name}"] = np.concatenate(parts) if parts else np.zeros((0, 3))
            else:
                flat[f"frames/{name}"] = np.array(
                    [getattr(f, name) if getattr(f, name) is not None else np.zeros(3)
                     for f in self.frames]).reshape(-1, 3)
        for name, values in self.scalars.items():
            flat[f"scalars/{name}"] = np.asarray(values)
        for name, values in self.fields.items():
            flat[f"fields/{name}"] = np.asarray(values)
        return flat

    @classmethod
    def _from_flat(cls, flat: Mapping[str, NDArray], path: Path) -> Trajectory:
        def need(name: str) -> NDArray:
            if name not in flat:
                raise TrajectoryFormatError(f"{path} is not a softgrasp trajectory: no {name!r}")
            return np.asarray(flat[name])

        raw = need("format")
        fmt = raw.item().decode() if isinstance(raw.item(), bytes) else str(raw.item())
        if fmt != FILE_FORMAT:
            raise TrajectoryFormatError(f"{path} has format {fmt!r}, expected {FILE_FORMAT!r}")
        version = int(need("version"))
        if version > FILE_VERSION:
            raise TrajectoryFormatError(
                f"{path} has version {version}; this softgrasp reads up to {FILE_VERSION}, upgrade"
            )
        text = need("metadata_json").item()
        metadata = json.loads(text.decode() if isinstance(text, bytes) else text)
        counts = need("frames/contact_counts").astype(np.int64)
        offsets = np.concatenate([[0], np.cumsum(counts)])
        arrays = {name: need(f"frames/{name}") for name in (*_FRAME_ARRAYS, *_FRAME_OPTIONAL)}
        scalars = {name: need(f"frames/{name}") for name in _FRAME_SCALARS}
        present = {name: need(f"frames/has_{name}") for name in _FRAME_OPTIONAL}
        com = need("frames/object_com")
        if len(arrays["points"]) != offsets[-1] or len(com) != len(counts):
            raise TrajectoryFormatError(f"{path} is corrupt: contact counts do not match arrays")
        frames = []
        for i in range(len(counts)):
            rows = slice(offsets[i], offsets[i + 1])
            frames.append(ContactFrame(
                time=float(scalars["time"][i]),
                points=arrays["points"][rows],
                normals=arrays["normals"][rows],
                normal_forces=arrays["normal_forces"][rows],
                finger_ids=arrays["finger_ids"][rows],
                object_com=com[i],
                object_mass=float(scalars["object_mass"][i]),
                grip_force=float(scalars["grip_force"][i]),
                friction_forces=(arrays["friction_forces"][rows]
                                 if present["friction_forces"][i] else None),
                closing_axis=arrays["closing_axis"][i] if present["closing_axis"][i] else None,
                lateral_axis=arrays["lateral_axis"][i] if present["lateral_axis"][i] else None,
            ))
        prefix_values = {
            prefix: {name[len(prefix) + 1:]: np.asarray(values) for name, values in flat.items()
                     if name.startswith(prefix + "/")}
            for prefix in ("scalars", "fields")
        }
        return cls(frames=tuple(frames), torque_scale=float(need("torque_scale")),
                   scalars=prefix_values["scalars"], fields=prefix_values["fields"],
                   metadata=metadata)


"""Contact wrenches and the grasp wrench space (``metrics-spec.md`` §1–§3)."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from softgrasp._arrays import readonly
from softgrasp.contacts import FINGER_LEFT, ContactFrame
from softgrasp.errors import ContactDataWarning, InvalidInputError
from softgrasp.tolerances import DEFAULT_TOLERANCES, Tolerances
from softgrasp.wrench.cones import DEFAULT_EDGE_COUNT, DEFAULT_FRICTION, friction_cone_edges

BUDGETS = ("B0", "B1", "B2", "B3")
"""Cone scalings of spec §2.2: unit, measured (L1), total force (L1), measured (L-infinity)."""

REFERENCES = ("contacts", "com", "pressure")
"""Torque reference points: contact centroid (paper), centre of mass, force-weighted centroid."""



def _finite_array(name: str, values: ArrayLike, shape: tuple[int | None, ...]) -> NDArray:
    array = np.asarray(values, dtype=float)
    if array.size == 0 and len(shape) == 2 and array.ndim < 2 and shape[1] is not None:
        array = array.reshape(0, shape[1])
    if array.ndim != len(shape) or any(
            s is not None and s != a for s, a in zip(shape, array.shape, strict=True)):
        raise InvalidInputError(f"{name} must have shape {shape}, got {array.shape}")
    if not np.isfinite(array).all():
        bad = tuple(np.argwhere(~np.isfinite(array))[0].tolist())
        raise InvalidInputError(f"{name} contains NaN or inf (first at index {bad})")
    return array


def check_torque_scale(torque_scale: float) -> float:
    """Return L as a float, raising :class:`InvalidInputError` unless it is finite and > 0 [m]."""
    value = float(torque_scale)
    if not (math.isfinite(value) and value > 0):
        raise InvalidInputError(f"torque_scale L must be finite and > 0 m, got {torque_scale}")
    return value


@dataclass(frozen=True, eq=False)
class PreparedContacts:
    """Contacts after the preprocessing of spec §1 (drop, normalise, orient).

    Attributes:
        points: Contact points [m], shape (contact_count, 3).
        normals: Unit inward normals, shape (contact_count, 3).
        normal_forces: Normal forces [N], shape (contact_count,), all > lambda_min.
        finger_ids: 0 = left, 1 = right, shape (contact_count,).
        dropped_count: Contacts removed for a tiny force or a degenerate normal.
        flipped_count: Normals reversed to point along their finger's closing direction.
    """

    points: NDArray[np.float64]
    normals: NDArray[np.float64]
    normal_forces: NDArray[np.float64]
    finger_ids: NDArray[np.int8]
    dropped_count: int
    flipped_count: int

    @property
    def contact_count(self) -> int:
        """Number of kept contacts."""
        return len(self.points)

    @property
    def finger_count(self) -> int:
        """Number of distinct fingers among the kept contacts (0, 1 or 2)."""
        return int(np.unique(self.finger_ids).size)


def prepare_contacts(
    frame: ContactFrame, *, tolerances: Tolerances = DEFAULT_TOLERANCES
) -> PreparedContacts:
    """Apply spec §1 preprocessing to a frame (NaN/inf were already rejected by ContactFrame).

    1. Drop contacts with lambda_i <= max(lambda_min_abs, lambda_min_rel * max lambda).
    2. Drop contacts whose normal is shorter than ``normal_min``; normalise the rest.
    3. If ``frame.closing_axis`` is set, flip normals with n . a_j < 0, where a_0 = closing_axis
       and a_1 = -closing_axis.

    Dropping or flipping emits one :class:`~softgrasp.errors.ContactDataWarning`.
    """
    forces = frame.normal_forces
    lambda_min = max(tolerances.lambda_min_abs,
                     tolerances.lambda_min_rel * (float(forces.max()) if forces.size else 0.0))
    lengths = np.linalg.norm(frame.normals, axis=1)
    keep = (forces > lambda_min) & (lengths >= tolerances.normal_min)
    normals = frame.normals[keep] / lengths[keep, None]
    finger_ids = frame.finger_ids[keep]
    flipped = 0
    if frame.closing_axis is not None:
        closing = np.where((finger_ids == FINGER_LEFT)[:, None], frame.closing_axis,
                           -frame.closing_axis)
        wrong = np.einsum("ij,ij->i", normals, closing) < 0
        normals[wrong] *= -1.0
        flipped = int(np.count_nonzero(wrong))
    dropped = int(np.count_nonzero(~keep))
    if dropped or flipped:
        warnings.warn(
            f"contact preprocessing at t = {frame.time:g} s: dropped {dropped} of "
            f"{frame.contact_count} contacts (lambda <= {lambda_min:.3g} N or |n| < "
            f"{tolerances.normal_min:g}), flipped {flipped} normals against the closing axis",
            ContactDataWarning, stacklevel=2)
    return PreparedContacts(
        points=readonly(frame.points[keep], np.float64),
        normals=readonly(normals, np.float64),
        normal_forces=readonly(forces[keep], np.float64),
        finger_ids=readonly(finger_ids, np.int8),
        dropped_count=dropped,
        flipped_count=flipped,
    )


def reference_point_of(
    points: NDArray, normal_forces: NDArray, com: NDArray, reference: str
) -> NDArray[np.float64]:
    """Torque reference point p [m], shape (3,) (spec §1 item 5, §3.2).

    ``"contacts"``: unweighted contact centroid (paper); ``"com"``: the centre of mass;
    ``"pressure"``: force-weighted centroid. With no contacts every choice falls back to the COM.
    """
    if reference not in REFERENCES:
        raise InvalidInputError(f"reference must be one of {REFERENCES}, got {reference!r}")
    if reference == "com" or len(points) == 0:
        return np.asarray(com, dtype=float).copy()
    if reference == "contacts":
        return points.mean(axis=0)
    return normal_forces @ points / normal_forces.sum()


@dataclass(frozen=True, eq=False)
class WrenchSpace:
    """Primitive contact wrenches spanning a grasp wrench space (spec §3).

    Row r is w_r = [f_r ; (x_i - p) x f_r / L] with f_r = s_i g_ik (+ torsion rows, spec §2.3).
    For ``"B0"``, ``"B1"`` and ``"B2"`` the GWS is conv(rows) (L1 union). For ``"B3"`` the rows are
    scaled like B1 and the GWS is the Minkowski sum of conv({0} U rows of contact i) over contacts,
    i.e. per-owner budgets (used only through LPs).

    Attributes:
        wrenches: Primitive wrenches [N, N (torque / L)], shape (row_count, 6).
        owner: Contact index of each row, shape (row_count,), int64.
        reference_point: Torque reference point p [m], shape (3,).
        torque_scale: Torque scale L [m].
        budget: One of :data:`BUDGETS`.
        contact_count: Number of contacts (owners).
    """

    wrenches: NDArray[np.float64]
    owner: NDArray[np.int64]
    reference_point: NDArray[np.float64]
    torque_scale: float
    budget: str
    contact_count: int

    def __post_init__(self) -> None:
        wrenches = _finite_array("WrenchSpace.wrenches", self.wrenches, (None, 6))
        owner = np.asarray(self.owner, dtype=np.int64).reshape(-1)
        if len(owner) != len(wrenches):
            raise InvalidInputError(
                f"WrenchSpace.owner must have one entry per wrench ({len(wrenches)}), "
                f"got {len(owner)}")
        if self.budget not in BUDGETS:
            raise InvalidInputError(f"budget must be one of {BUDGETS}, got {self.budget!r}")
        object.__setattr__(self, "wrenches", readonly(wrenches, np.float64))
        object.__setattr__(self, "owner", readonly(owner, np.int64))
        object.__setattr__(self, "reference_point", readonly(
            _finite_array("WrenchSpace.reference_point", self.reference_point, (3,)), np.float64))
        object.__setattr__(self, "torque_scale", check_torque_scale(self.torque_scale))
        object.__setattr__(self, "contact_count", int(self.contact_count))

    @property
    def row_count(self) -> int:
        """Number of primitive wrenches M."""
        return len(self.wrenches)

    @property
    def forces(self) -> NDArray[np.float64]:
        """Force parts of the primitive wrenches [N], shape (row_count, 3)."""
        return self.wrenches[:, :3]


def contact_wrenches(
    points: ArrayLike,
    normals: ArrayLike,
    normal_forces: ArrayLike,
    *,
    torque_scale: float,
    reference_point: ArrayLike | None = None,
    friction: float = DEFAULT_FRICTION,
    edge_count: int = DEFAULT_EDGE_COUNT,
    budget: str = "B1",
    lateral_axis: ArrayLike | None = None,
    circumscribed: bool = False,
    torsion_length: float | None = None,
) -> WrenchSpace:
    """Build the primitive wrenches of a set of contacts (spec §2–§3), vectorised.

    No preprocessing happens here (see :func:`prepare_contacts`); every given contact is used.

    Args:
        points: Contact points x_i [m], shape (contact_count, 3).
        normals: Inward normals n_i, shape (contact_count, 3); normalised here.
        normal_forces: Measured normal forces lambda_i [N], shape (contact_count,), >= 0.
        torque_scale: Torque scale L [m], > 0.
        reference_point: Torque reference p [m], shape (3,); None = unweighted contact centroid.
        friction: Friction coefficient mu.
        edge_count: Cone edges K.
        budget: ``"B0"`` (s_i = 1), ``"B1"`` (s_i = lambda_i), ``"B2"`` (s_i = sum lambda),
            ``"B3"`` (s_i = lambda_i with per-contact budgets).
        lateral_axis: Gripper lateral axis for the tangent frames, shape (3,), or None.
        circumscribed: Use the circumscribed cone (mu / cos(pi / K)).
        torsion_length: Soft-finger torsional friction length gamma [m] (spec §2.3); None = off.
            Appends two rows per contact: force s_i n_i with extra torque +-gamma s_i n_i / L.

    Returns:
        The :class:`WrenchSpace`, rows ordered contact-major (K edges, then torsion rows).

    Raises:
        InvalidInputError: on shape mismatches, NaN/inf, negative forces, L <= 0, an unknown
            budget or a negative torsion length.
    """
    x = _finite_array("points", points, (None, 3))
    k = len(x)
    n = _finite_array("normals", normals, (k, 3))
    lam = _finite_array("normal_forces", normal_forces, (k,))
    if (lam < 0).any():
        raise InvalidInputError(f"normal_forces must be >= 0, got {lam.min():.6g} N")
    length = check_torque_scale(torque_scale)
    if budget not in BUDGETS:
        raise InvalidInputError(f"budget must be one of {BUDGETS}, got {budget!r}")
    if reference_point is None:
        p = x.mean(axis=0) if k else np.zeros(3)
    else:
        p = _finite_array("reference_point", reference_point, (3,))
    if k == 0:
        return WrenchSpace(np.zeros((0, 6)), np.zeros(0, np.int64), p, length, budget, 0)
    n = n / np.linalg.norm(n, axis=1)[:, None]
    scale = {"B0": np.ones(k), "B2": np.full(k, lam.sum())}.get(budget, lam)
    forces = scale[:, None, None] * friction_cone_edges(
        n, friction=friction, edge_count=edge_count, lateral_axis=lateral_axis,
        circumscribed=circumscribed)                                   # (k, K, 3)
    arm = x - p
    torques = np.cross(arm[:, None, :], forces) / length
    if torsion_length is not None:
        if not (math.isfinite(torsion_length) and torsion_length >= 0):
            raise InvalidInputError(
                f"torsion_length must be finite and >= 0 m, got {torsion_length}")
        normal_force = scale[:, None] * n                              # (k, 3)
        base = np.cross(arm, normal_force) / length
        spin = torsion_length * normal_force / length
        forces = np.concatenate([forces, np.stack([normal_force, normal_force], axis=1)], axis=1)
        torques = np.concatenate([torques, np.stack([base + spin, base - spin], axis=1)], axis=1)
    per_contact = forces.shape[1]
    wrenches = np.concatenate([forces, torques], axis=2).reshape(-1, 6)
    owner = np.repeat(np.arange(k, dtype=np.int64), per_contact)
    return WrenchSpace(wrenches, owner, p, length, budget, k)


def frame_wrench_space(
    frame: ContactFrame,
    *,
    torque_scale: float,
    friction: float = DEFAULT_FRICTION,
    edge_count: int = DEFAULT_EDGE_COUNT,
    budget: str = "B1",
    reference: str = "contacts",
    circumscribed: bool = False,
    torsion_length: float | None = None,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
) -> tuple[WrenchSpace, PreparedContacts]:
    """Preprocess a :class:`ContactFrame` and build its wrench space (spec §1–§3).

    The tangent frames follow ``frame.lateral_axis`` (or the world-axis fallback).

    Returns:
        The wrench space and the preprocessed contacts it was built from.
    """
    prepared = prepare_contacts(frame, tolerances=tolerances)
    p = reference_point_of(prepared.points, prepared.normal_forces, frame.object_com, reference)
    space = contact_wrenches(
        prepared.points, prepared.normals, prepared.normal_forces, torque_scale=torque_scale,
        reference_point=p, friction=friction, edge_count=edge_count, budget=budget,
        lateral_axis=frame.lateral_axis, circumscribed=circumscribed,
        torsion_length=torsion_length)
    return space, prepared

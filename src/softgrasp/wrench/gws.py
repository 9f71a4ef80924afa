"""Contact wrenches and the grasp wrench space (``docs/metrics.md#inputs``)."""

from __future__ import annotations

import enum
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


class Budget(enum.StrEnum):
    """How far each contact's friction cone is scaled (``docs/metrics.md#budgets``).

    A string enum, so ``Budget.B1 == "B1"`` and the values go into files as they are.
    """

    B0 = "B0"
    """s_i = 1: geometry only (L1 union)."""
    B1 = "B1"
    """s_i = lambda_i, the measured normal force (L1 union): the paper's budget. Scales like
    F / n with the contact count n, so it is not mesh-converged."""
    B2 = "B2"
    """s_i = Lambda = sum lambda (L1 union): any redistribution of the total normal force."""
    B3 = "B3"
    """beta_i <= lambda_i for every contact at once (L-infinity, Minkowski sum; LPs only)."""
    BN = "BN"
    """s_i = n lambda_i (L1 union): exactly n times B1, the mean utilisation
    sum_i beta_i / lambda_i <= n. Scale-free in n, but not mesh-converged (nodal areas)."""
    BF = "BF"
    """s_i = F_j sqrt(lambda_i / mean_j lambda) (L1 union), F_j the total normal force of the
    contact's finger j (:func:`finger_scales`). The default: mesh-converged, and ranks grasps
    at least as well as B1."""


BUDGETS = tuple(Budget)
"""Every budget, in the order of :class:`Budget`."""

DEFAULT_BUDGET = Budget.BF
"""The budget of every metric unless one is named (``docs/metrics.md#default-budget`` says why)."""


def check_budget(budget: str) -> Budget:
    """``budget`` as a :class:`Budget`, raising :class:`InvalidInputError` for anything else."""
    try:
        return Budget(budget)
    except (ValueError, TypeError):
        raise InvalidInputError(
            f"budget must be one of {[b.value for b in Budget]}, got {budget!r}") from None


def finger_scales(normal_forces: ArrayLike, finger_ids: ArrayLike | None = None
                  ) -> NDArray[np.float64]:
    """Cone scales s_i of budget BF [N], shape (contact_count,) (``docs/metrics.md#budgets``).

    Per finger j (all contacts together if ``finger_ids`` is None), with its n_j contacts and
    total force F_j: s_i = F_j sqrt(lambda_i / (F_j / n_j)) = sqrt(F_j n_j lambda_i), the
    geometric mean of the finger's force (B2 per finger: no mesh noise, no pressure) and of
    n_j lambda_i (BN per finger: the pressure, and the nodal-area noise). A nodal force is
    pressure times nodal area, so the noise enters with half its amplitude.

    Args:
        normal_forces: lambda_i [N], shape (contact_count,), >= 0.
        finger_ids: Finger of each contact, shape (contact_count,), or None.
    """
    lam = np.asarray(normal_forces, dtype=float).reshape(-1)
    groups = np.zeros(len(lam), np.int64) if finger_ids is None else np.asarray(finger_ids)
    scales = np.zeros(len(lam))
    for finger in np.unique(groups):
        mine = groups == finger
        top = float(lam[mine].max())
        if top > 0:
            share = lam[mine] / top                 # scaled: huge forces cannot overflow
            total = float(share.sum())
            scales[mine] = top * total * np.sqrt(share * np.count_nonzero(mine) / total)
    return scales


def b1_multiple(budget: str, contact_count: int) -> float | None:
    """c with s_i = c lambda_i for the budgets that rescale B1 (B1: 1, BN: n), else None.

    Such a GWS is exactly c times the B1 one, so every metric follows from B1's hull: epsilon and
    Q times c, volume times c^6 (``docs/metrics.md#budgets``).
    """
    budget = check_budget(budget)
    if budget is Budget.B1:
        return 1.0
    if budget is Budget.BN:
        return float(max(contact_count, 1))
    return None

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
    """Contacts after the preprocessing of docs/metrics.md#inputs (drop, normalise, orient).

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
    """Preprocess a frame as docs/metrics.md#inputs says (ContactFrame already refused NaN/inf).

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
    """Torque reference point p [m], shape (3,) (docs/metrics.md#wrenches).

    ``"contacts"``: unweighted contact centroid (paper); ``"com"``: the centre of mass;
    ``"pressure"``: force-weighted centroid. With no contacts every choice falls back to the COM.
    """
    if reference not in REFERENCES:
        raise InvalidInputError(f"reference must be one of {REFERENCES}, got {reference!r}")
    if reference == "com" or len(points) == 0:
        return np.asarray(com, dtype=float).copy()
    if reference == "contacts":
        return points.mean(axis=0)
    weights = normal_forces / normal_forces.max()  # scaled, so that huge forces cannot overflow
    return weights @ points / weights.sum()


@dataclass(frozen=True, eq=False)
class WrenchSpace:
    """Primitive contact wrenches spanning a grasp wrench space (docs/metrics.md#wrenches).

    Row r is w_r = [f_r ; (x_i - p) x f_r / L] with f_r = s_i g_ik (+ torsion rows,
    docs/metrics.md#torsion).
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
        object.__setattr__(self, "budget", check_budget(self.budget))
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
    budget: str = DEFAULT_BUDGET,
    lateral_axis: ArrayLike | None = None,
    circumscribed: bool = False,
    torsion_length: float | None = None,
    finger_ids: ArrayLike | None = None,
) -> WrenchSpace:
    """Build the primitive wrenches of a set of contacts (``docs/metrics.md#budgets``), vectorised.

    No preprocessing happens here (see :func:`prepare_contacts`); every given contact is used.

    Args:
        points: Contact points x_i [m], shape (contact_count, 3).
        normals: Inward normals n_i, shape (contact_count, 3); normalised here.
        normal_forces: Measured normal forces lambda_i [N], shape (contact_count,), >= 0.
        torque_scale: Torque scale L [m], > 0.
        reference_point: Torque reference p [m], shape (3,); None = unweighted contact centroid.
        friction: Friction coefficient mu.
        edge_count: Cone edges K.
        budget: A :class:`Budget`: ``"B0"`` (s_i = 1), ``"B1"`` (s_i = lambda_i, the paper),
            ``"B2"`` (s_i = sum lambda), ``"B3"`` (s_i = lambda_i with per-contact budgets) or
            ``"BN"`` (s_i = n lambda_i for the n contacts given) or ``"BF"`` (the default,
            s_i = :func:`finger_scales`).
        lateral_axis: Gripper lateral axis for the tangent frames, shape (3,), or None.
        circumscribed: Use the circumscribed cone (mu / cos(pi / K)).
        torsion_length: Soft-finger torsional friction length gamma [m]
            (docs/metrics.md#torsion); None = off.
            Appends two rows per contact: force s_i n_i with extra torque +-gamma s_i n_i / L.
        finger_ids: Finger of each contact, shape (contact_count,): the groups of budget BF
            (None: one group). The other budgets ignore it.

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
    budget = check_budget(budget)
    if reference_point is None:
        p = x.mean(axis=0) if k else np.zeros(3)
    else:
        p = _finite_array("reference_point", reference_point, (3,))
    if k == 0:
        return WrenchSpace(np.zeros((0, 6)), np.zeros(0, np.int64), p, length, budget, 0)
    n = n / np.linalg.norm(n, axis=1)[:, None]
    edges = friction_cone_edges(n, friction=friction, edge_count=edge_count,
                                lateral_axis=lateral_axis, circumscribed=circumscribed)
    if torsion_length is not None and not (math.isfinite(torsion_length)
                                           and torsion_length >= 0):
        raise InvalidInputError(f"torsion_length must be finite and >= 0 m, got {torsion_length}")
    with np.errstate(over="ignore", invalid="ignore"):  # checked below, with a clear message
        if budget is Budget.BF:
            if finger_ids is not None and np.shape(finger_ids) != (k,):
                raise InvalidInputError(
                    f"finger_ids must have shape ({k},), got {np.shape(finger_ids)}")
            scale = finger_scales(lam, finger_ids)
        else:
            scale = {Budget.B0: np.ones(k), Budget.B2: np.full(k, lam.sum()),
                     Budget.BN: k * lam}.get(budget, lam)
        forces = scale[:, None, None] * edges                          # (k, K, 3)
        arm = x - p
        torques = np.cross(arm[:, None, :], forces) / length
        if torsion_length is not None:
            normal_force = scale[:, None] * n                          # (k, 3)
            base = np.cross(arm, normal_force) / length
            spin = torsion_length * normal_force / length
            forces = np.concatenate([forces, np.stack([normal_force, normal_force], axis=1)],
                                    axis=1)
            torques = np.concatenate([torques, np.stack([base + spin, base - spin], axis=1)],
                                     axis=1)
    per_contact = forces.shape[1]
    wrenches = np.concatenate([forces, torques], axis=2).reshape(-1, 6)
    if not np.isfinite(wrenches).all():
        raise InvalidInputError(
            f"the contact wrenches overflow the float range (normal forces up to "
            f"{float(lam.max()):.3g} N, lever arms up to {float(np.abs(arm).max()):.3g} m, "
            f"L = {length:.3g} m); give forces in N and lengths in m of a physical size")
    owner = np.repeat(np.arange(k, dtype=np.int64), per_contact)
    return WrenchSpace(wrenches, owner, p, length, budget, k)


def frame_wrench_space(
    frame: ContactFrame,
    *,
    torque_scale: float,
    friction: float = DEFAULT_FRICTION,
    edge_count: int = DEFAULT_EDGE_COUNT,
    budget: str = DEFAULT_BUDGET,
    reference: str = "contacts",
    circumscribed: bool = False,
    torsion_length: float | None = None,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
) -> tuple[WrenchSpace, PreparedContacts]:
    """Preprocess a :class:`ContactFrame` and build its wrench space (docs/metrics.md#inputs).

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
        torsion_length=torsion_length, finger_ids=prepared.finger_ids)
    return space, prepared

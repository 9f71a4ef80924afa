"""Linearised friction cones (``docs/metrics.md#cones``), vectorised over contacts and edges."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from softgrasp.constants import CONE_EDGE_COUNT, FRICTION
from softgrasp.errors import InvalidInputError

DEFAULT_FRICTION = FRICTION
"""Coulomb friction coefficient mu of the paper (docs/metrics.md#inputs)."""

DEFAULT_EDGE_COUNT = CONE_EDGE_COUNT
"""Edges K of the polyhedral cone (docs/metrics.md#cones)."""

_PARALLEL_TOL = 1e-6
"""Below this |e_g - (e_g . n) n| the lateral axis is treated as parallel to n."""


def _unit_rows(name: str, values: ArrayLike) -> NDArray[np.float64]:
    array = np.asarray(values, dtype=float)
    if array.ndim != 2 or array.shape[1] != 3:
        raise InvalidInputError(f"{name} must have shape (k, 3), got {array.shape}")
    if not np.isfinite(array).all():
        raise InvalidInputError(f"{name} contains NaN or inf")
    lengths = np.linalg.norm(array, axis=1)
    if array.size and lengths.min() <= 0.0:
        raise InvalidInputError(f"{name} has a zero-length row (row {int(np.argmin(lengths))})")
    return array / lengths[:, None]


def tangent_frames(
    normals: ArrayLike, *, lateral_axis: ArrayLike | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Right-handed tangent bases (t1, t2) with t1 x t2 = n (docs/metrics.md#cones).

    t1 = normalize(e_g - (e_g . n) n) for the gripper lateral axis e_g, so that the cone
    discretisation follows the gripper and does not jitter between steps. Where e_g is missing or
    (nearly) parallel to n, e_g is the world axis least aligned with n (first of x, y, z on ties).
    t2 = n x t1.

    Args:
        normals: Contact normals, shape (contact_count, 3); normalised here.
        lateral_axis: Gripper lateral axis e_g, shape (3,), or None.

    Returns:
        t1, t2: Unit tangents, each shape (contact_count, 3).
    """
    n = _unit_rows("normals", normals)
    world = np.eye(3)[np.argmin(np.abs(n), axis=1)]
    if lateral_axis is None:
        reference = world
    else:
        axis = np.asarray(lateral_axis, dtype=float)
        if axis.shape != (3,) or not np.isfinite(axis).all() or np.linalg.norm(axis) == 0:
            raise InvalidInputError(
                f"lateral_axis must be a finite non-zero (3,) vector, got {axis}")
        reference = np.broadcast_to(axis / np.linalg.norm(axis), n.shape)
    t1 = reference - np.einsum("ij,ij->i", reference, n)[:, None] * n
    parallel = np.linalg.norm(t1, axis=1) < _PARALLEL_TOL
    if parallel.any():
        fallback, n_parallel = world[parallel], n[parallel]
        t1[parallel] = fallback - np.einsum("ij,ij->i", fallback, n_parallel)[:, None] * n_parallel
    t1 /= np.linalg.norm(t1, axis=1)[:, None]
    return t1, np.cross(n, t1)


def friction_cone_edges(
    normals: ArrayLike,
    *,
    friction: float = DEFAULT_FRICTION,
    edge_count: int = DEFAULT_EDGE_COUNT,
    lateral_axis: ArrayLike | None = None,
    circumscribed: bool = False,
) -> NDArray[np.float64]:
    """Edges g_ik = n_i + mu (cos th_k t1_i + sin th_k t2_i) for unit normal force
    (docs/metrics.md#cones).

    The edges are not normalised: the normal component is 1 and |g_ik| = sqrt(1 + mu^2)
    (GraspIt!/dex-net convention). The inscribed cone (default) lies inside the circular cone; the
    circumscribed one uses mu / cos(pi / K) instead.

    Args:
        normals: Inward contact normals, shape (contact_count, 3).
        friction: Friction coefficient mu >= 0.
        edge_count: Number of edges K >= 3.
        lateral_axis: Gripper lateral axis fixing the tangent frame (see :func:`tangent_frames`).
        circumscribed: Use the circumscribed cone.

    Returns:
        Edge directions, shape (contact_count, edge_count, 3).

    Raises:
        InvalidInputError: for mu < 0 or non-finite, K < 3, or bad normals.
    """
    if not (math.isfinite(friction) and friction >= 0):
        raise InvalidInputError(f"friction must be finite and >= 0, got {friction}")
    if int(edge_count) != edge_count or edge_count < 3:
        raise InvalidInputError(f"edge_count must be an integer >= 3, got {edge_count}")
    edge_count = int(edge_count)
    n = _unit_rows("normals", normals)
    t1, t2 = tangent_frames(n, lateral_axis=lateral_axis)
    mu = friction / math.cos(math.pi / edge_count) if circumscribed else friction
    theta = 2.0 * math.pi * np.arange(edge_count) / edge_count
    tangent = (np.cos(theta)[None, :, None] * t1[:, None, :]
               + np.sin(theta)[None, :, None] * t2[:, None, :])
    return n[:, None, :] + mu * tangent

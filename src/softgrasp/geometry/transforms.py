"""Rigid transforms as 4x4 arrays, and DefGraspSim's position + w-x-y-z quaternion poses.

Naming follows Drake's monogram notation: ``X_a_b`` is the pose of frame b in frame a, so it maps
b-coordinates to a-coordinates, and ``X_a_b @ X_b_c == X_a_c``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from softgrasp.errors import InvalidGraspError

QUATERNION_NORM_TOL = 1e-3
"""A pose quaternion whose norm differs from 1 by more than this is rejected, not normalised."""


def quaternion_wxyz_to_matrix(quaternion: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrix (3, 3) of a scalar-first unit quaternion (w, x, y, z)."""
    q = np.asarray(quaternion, dtype=float)
    if q.shape != (4,) or not np.isfinite(q).all():
        raise InvalidGraspError(f"quaternion must be 4 finite numbers (w, x, y, z), got {q}")
    norm = np.linalg.norm(q)
    if abs(norm - 1.0) > QUATERNION_NORM_TOL:
        raise InvalidGraspError(
            f"quaternion (w, x, y, z) = {q.tolist()} has norm {norm:.6g}, expected 1; "
            f"check the component order (DefGraspSim files are scalar-first)"
        )
    w, x, y, z = q / norm
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def matrix_to_quaternion_wxyz(rotation: ArrayLike) -> NDArray[np.float64]:
    """Scalar-first unit quaternion (w, x, y, z) of a rotation matrix, with w >= 0."""
    R = np.asarray(rotation, dtype=float)
    trace = np.trace(R)
    if trace > 0:
        s = 2.0 * np.sqrt(trace + 1.0)
        q = np.array([0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s,
                      (R[1, 0] - R[0, 1]) / s])
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = np.zeros(4)
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    q = np.asarray(q, dtype=float)
    q /= np.linalg.norm(q)
    return -q if q[0] < 0 else q


def pose_to_matrix(pose: ArrayLike) -> NDArray[np.float64]:
    """4x4 transform of a DefGraspSim pose row: position [m] (3) then quaternion w-x-y-z (4)."""
    p = np.asarray(pose, dtype=float)
    if p.shape != (7,):
        raise InvalidGraspError(f"a pose must have 7 numbers (px py pz qw qx qy qz), got {p.shape}")
    X = np.eye(4)
    X[:3, :3] = quaternion_wxyz_to_matrix(p[3:])
    X[:3, 3] = p[:3]
    return X


def matrix_to_pose(X: ArrayLike) -> NDArray[np.float64]:
    """DefGraspSim pose row (7,) of a rigid 4x4 transform."""
    X = np.asarray(X, dtype=float)
    check_rigid(X)
    return np.concatenate([X[:3, 3], matrix_to_quaternion_wxyz(X[:3, :3])])


def check_rigid(X: ArrayLike, *, tol: float = 1e-6) -> NDArray[np.float64]:
    """Return ``X`` as float (4, 4) after checking it is a proper rigid transform."""
    X = np.asarray(X, dtype=float)
    if X.shape != (4, 4) or not np.isfinite(X).all():
        raise InvalidGraspError(f"a pose must be a finite (4, 4) matrix, got shape {X.shape}")
    R = X[:3, :3]
    if np.abs(R.T @ R - np.eye(3)).max() > tol or np.linalg.det(R) < 0:
        raise InvalidGraspError(
            f"pose rotation is not orthonormal with det +1 (det = {np.linalg.det(R):.6g}); "
            f"re-orthonormalise it"
        )
    if np.abs(X[3] - [0, 0, 0, 1]).max() > tol:
        raise InvalidGraspError(f"pose last row must be [0, 0, 0, 1], got {X[3].tolist()}")
    return X


def invert(X: ArrayLike) -> NDArray[np.float64]:
    """Inverse of a rigid 4x4 transform."""
    X = np.asarray(X, dtype=float)
    out = np.eye(4)
    out[:3, :3] = X[:3, :3].T
    out[:3, 3] = -X[:3, :3].T @ X[:3, 3]
    return out


def apply(X: ArrayLike, points: ArrayLike) -> NDArray[np.float64]:
    """Map points (n, 3) by the rigid transform ``X`` (4, 4)."""
    X = np.asarray(X, dtype=float)
    return np.asarray(points, dtype=float) @ X[:3, :3].T + X[:3, 3]


def rotation_about_axis(axis: ArrayLike, angle: float) -> NDArray[np.float64]:
    """Rotation matrix (3, 3) of ``angle`` [rad] about the unit ``axis`` (Rodrigues)."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K

"""The resting pose of a user's object on the platform: which way is up, where the origin is.

Built-in objects are made in their resting pose. A scan comes in whatever frame the scanner used
(the Stanford bunny is y-up), so before sampling and simulating it is turned so that ``up``
becomes +z, or, by default, into its most probable stable pose on a plane
(:func:`stable_facets`: the quasi-static drop probabilities of the convex hull's faces about the
centre of mass, uniform density; the method of trimesh's ``compute_stable_poses``, written here
without its networkx dependency). Then the origin is moved to the centre of
mass, the convention of the object frame (``softgrasp.objects``): the simulator puts the platform
under the lowest vertex.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from softgrasp.errors import InvalidInputError
from softgrasp.geometry.mesh import TetMesh
from softgrasp.geometry.surface import boundary_surface


class UpAxis(StrEnum):
    """Which input axis points up (becomes +z); ``STABLE``: the most probable resting pose."""

    X = "x"
    Y = "y"
    Z = "z"
    NEG_X = "-x"
    NEG_Y = "-y"
    NEG_Z = "-z"
    STABLE = "stable"


UP_CHOICES = tuple(axis.value for axis in UpAxis)
"""The accepted ``--up`` values."""

_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


@dataclass(frozen=True)
class RestingPose:
    """A rigid placement ``x_new = rotation @ x + translation`` of an object on the platform.

    Attributes:
        rotation: Rotation matrix, shape (3, 3).
        translation: Translation [m], shape (3,): the rotated centre of mass goes to the origin.
        up: How it was chosen.
        probability: Drop probability of the chosen stable pose (None for an explicit axis).
        stable_count: Stable poses found on the convex hull (0 for an explicit axis).
    """

    rotation: NDArray[np.float64]
    translation: NDArray[np.float64]
    up: UpAxis
    probability: float | None = None
    stable_count: int = 0

    def apply(self, positions: ArrayLike) -> NDArray[np.float64]:
        """Placed positions [m], shape (n, 3)."""
        return np.asarray(positions, dtype=float) @ self.rotation.T + self.translation

    def describe(self) -> str:
        """One line for people."""
        if self.up is UpAxis.STABLE:
            up = self.rotation.T @ np.array([0.0, 0.0, 1.0])   # input direction now +z
            return (f"stable resting pose (the most probable of {self.stable_count} on the "
                    f"convex hull, drop probability {self.probability:.2f}; input direction "
                    f"({up[0]:+.2f}, {up[1]:+.2f}, {up[2]:+.2f}) is up), origin at the centre "
                    f"of mass; pass --up to choose the axis instead")
        return f"input {self.up.value} axis up, origin at the centre of mass"


def _check_up(up: UpAxis | str) -> UpAxis:
    try:
        return UpAxis(up)
    except ValueError:
        raise InvalidInputError(f"up must be one of {', '.join(UP_CHOICES)}, got {up!r}") from None


def _rotation_to_z(direction: NDArray) -> NDArray:
    """The smallest rotation taking the unit vector ``direction`` to +z."""
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(direction, z)
    sine, cosine = float(np.linalg.norm(axis)), float(direction @ z)
    if sine < 1e-12:
        return np.eye(3) if cosine > 0 else np.diag([1.0, -1.0, -1.0])   # half turn about x
    k = axis / sine
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + sine * K + (1 - cosine) * K @ K


def resting_pose(vertices: ArrayLike, faces: ArrayLike, *, up: UpAxis | str = UpAxis.STABLE,
                 center_of_mass: ArrayLike | None = None) -> RestingPose:
    """The placement of a closed surface on the platform (see the module docstring).

    Args:
        vertices: Surface positions [m], shape (v, 3).
        faces: Outward triangles, shape (f, 3).
        up: An input axis to point up, or ``"stable"``.
        center_of_mass: Centre of mass [m], shape (3,); the volume centroid of the surface when
            None (uniform density).

    Raises:
        InvalidInputError: unknown ``up``.
    """
    import trimesh

    up = _check_up(up)
    vertices = np.asarray(vertices, dtype=float)
    surface = trimesh.Trimesh(vertices, np.asarray(faces, dtype=np.int64), process=False)
    com = (np.asarray(surface.center_mass, dtype=float) if center_of_mass is None
           else np.asarray(center_of_mass, dtype=float))
    if up is not UpAxis.STABLE:
        sign = -1.0 if up.value.startswith("-") else 1.0
        rotation = _rotation_to_z(sign * np.asarray(_AXES[up.value[-1]]))
        return RestingPose(rotation, -rotation @ com, up)
    facets = stable_facets(vertices, com)
    normal, probability = facets[0][0], facets[0][1]
    rotation = _rotation_to_z(-normal)   # that face down, on the platform
    return RestingPose(rotation, -rotation @ com, up, probability=probability,
                       stable_count=len(facets))


def stable_facets(vertices: ArrayLike, center_of_mass: ArrayLike
                  ) -> list[tuple[NDArray[np.float64], float, float]]:
    """Stable resting faces of the convex hull and their quasi-static drop probabilities.

    The hull's coplanar triangles are merged into facets. A facet is stable when the centre of
    mass projects inside it. A body dropped in a random orientation first touches the facet whose
    solid angle (seen from the centre of mass) contains the downward direction; on an unstable
    facet it tips over the facet's boundary edge nearest that projection onto the neighbouring
    facet, until it reaches a stable one (the potential energy drops on every tip). A stable
    facet's probability is the solid angle draining into it over 4 pi.

    Args:
        vertices: Points of the object [m], shape (n, 3).
        center_of_mass: [m], shape (3,), inside the hull.

    Returns:
        (outward unit normal (3,), probability, height of the centre of mass above that facet
        [m]) of every stable facet, most probable first (ties: lower centre of mass first).
    """
    from scipy.spatial import ConvexHull

    points = np.asarray(vertices, dtype=float)
    com = np.asarray(center_of_mass, dtype=float)
    hull = ConvexHull(points)
    simplices, equations = hull.simplices, hull.equations
    size = float(np.ptp(points, axis=0).max())
    keys = np.round(np.column_stack([equations[:, :3], equations[:, 3] / size]), 6)
    _, facet_of = np.unique(keys, axis=0, return_inverse=True)
    facet_of = facet_of.ravel()
    facet_count = int(facet_of.max()) + 1
    corners = points[simplices] - com                                     # (T, 3, 3)
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    la, lb, lc = (np.linalg.norm(x, axis=1) for x in (a, b, c))
    numerator = np.abs(np.einsum("td,td->t", a, np.cross(b, c)))
    denominator = (la * lb * lc + np.einsum("td,td->t", a, b) * lc
                   + np.einsum("td,td->t", a, c) * lb + np.einsum("td,td->t", b, c) * la)
    solid = 2.0 * np.arctan2(numerator, denominator)                     # Van Oosterom-Strackee
    facet_solid = np.bincount(facet_of, weights=solid, minlength=facet_count)
    first = np.zeros(facet_count, dtype=np.int64)
    first[facet_of[::-1]] = np.arange(len(simplices))[::-1]
    normals = equations[first, :3]
    heights = -(equations[first, :3] @ com + equations[first, 3])         # >= 0 inside
    projections = com + heights[:, None] * normals                        # onto each plane
    inside = np.zeros(facet_count, dtype=bool)
    for t, f in enumerate(facet_of.tolist()):   # hull triangles: 3276 on the 28k bunny
        inside[f] |= _in_triangle(projections[f], points[simplices[t]], tolerance=1e-9 * size)
    drain = np.arange(facet_count)
    for f in np.flatnonzero(~inside).tolist():
        drain[f] = _tip_neighbour(f, facet_of, simplices, hull.neighbors, points,
                                  projections[f])
    sink = np.arange(facet_count)
    for f in range(facet_count):
        seen: list[int] = []
        g = f
        while not inside[g] and g not in seen:
            seen.append(g)
            g = int(drain[g])
        if not inside[g]:   # a cycle of numerically unstable facets: the lowest of them
            g = min(seen, key=lambda k: heights[k])
            inside[g] = True
        sink[f] = g
    probability = np.bincount(sink, weights=facet_solid, minlength=facet_count) / (4 * np.pi)
    stable = [f for f in range(facet_count) if sink[f] == f and inside[f]]
    stable.sort(key=lambda f: (-round(float(probability[f]), 9), float(heights[f])))
    return [(normals[f], float(probability[f]), float(heights[f])) for f in stable]


def _in_triangle(point: NDArray, triangle: NDArray, *, tolerance: float) -> bool:
    a, b, c = triangle
    v0, v1, v2 = b - a, c - a, point - a
    d00, d01, d11 = v0 @ v0, v0 @ v1, v1 @ v1
    d20, d21 = v2 @ v0, v2 @ v1
    denominator = d00 * d11 - d01 * d01
    if denominator <= 0:
        return False
    v = (d11 * d20 - d01 * d21) / denominator
    w = (d00 * d21 - d01 * d20) / denominator
    slack = tolerance / max(float(np.sqrt(max(d00, d11))), 1e-300)
    return bool(v >= -slack and w >= -slack and v + w <= 1 + slack)


def _tip_neighbour(facet: int, facet_of: NDArray, simplices: NDArray, neighbours: NDArray,
                   points: NDArray, projection: NDArray) -> int:
    """The facet across ``facet``'s boundary edge nearest to ``projection``."""
    best, best_distance = facet, np.inf
    for t in np.flatnonzero(facet_of == facet):
        for k in range(3):   # neighbours[t][k] is across the edge opposite vertex k
            other = int(neighbours[t][k])
            if facet_of[other] == facet:
                continue
            i, j = (simplices[t][m] for m in range(3) if m != k)
            start, end = points[i], points[j]
            direction = end - start
            u = np.clip((projection - start) @ direction / (direction @ direction), 0.0, 1.0)
            distance = float(np.linalg.norm(start + u * direction - projection))
            if distance < best_distance:
                best, best_distance = int(facet_of[other]), distance
    return best


def placed_mesh(mesh: TetMesh, up: UpAxis | str = UpAxis.STABLE) -> tuple[TetMesh, RestingPose]:
    """``mesh`` in its resting pose, origin at its centre of mass (uniform density)."""
    vertices, faces = boundary_surface(mesh)
    pose = resting_pose(vertices, faces, up=up, center_of_mass=mesh.center_of_mass())
    return TetMesh(pose.apply(mesh.rest_positions), mesh.tets), pose

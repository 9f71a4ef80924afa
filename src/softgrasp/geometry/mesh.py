"""The tetrahedral mesh at rest: a frozen, validated, read-only core type."""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from softgrasp._arrays import readonly
from softgrasp.errors import InvalidMeshError

# A tet whose volume is below this fraction of the mean tet volume is called degenerate.
DEGENERATE_VOLUME_FRACTION = 1e-10

# The local faces of a tet (a, b, c, d), each ordered so that its normal points away from the
# opposite vertex when the tet has positive volume.
_TET_FACES = np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]], dtype=np.int64)

# A point is strictly inside a tet when every barycentric coordinate exceeds this; points on a
# shared face or edge of a conforming mesh have a coordinate of 0 (up to rounding).
INSIDE_BARYCENTRIC = 1e-7

@dataclass(frozen=True, eq=False)
class TetMesh:
    """Tetrahedral mesh at rest, in the object frame.

    Attributes:
        rest_positions: Vertex positions [m], shape (vertex_count, 3), float64.
        tets: Vertex ids of each tetrahedron, shape (tet_count, 4), int64, positively oriented
            (``det([b - a, c - a, d - a]) > 0``).

    Raises:
        InvalidMeshError: on wrong shapes, non-finite positions, out-of-range ids, repeated ids in
            a tet, inverted or degenerate tets, a face shared by more than two tets (non-manifold),
            or vertices that no tet uses.
    """

    rest_positions: NDArray[np.float64]
    tets: NDArray[np.int64]

    def __post_init__(self) -> None:
        positions = np.asarray(self.rest_positions)
        tets = np.asarray(self.tets)
        if positions.ndim != 2 or positions.shape[1] != 3:
            raise InvalidMeshError(f"rest_positions must have shape (n, 3), got {positions.shape}")
        if not np.issubdtype(positions.dtype, np.number) or not np.isfinite(positions).all():
            bad = int(np.count_nonzero(~np.isfinite(positions.astype(float)).all(axis=1)))
            raise InvalidMeshError(f"rest_positions has {bad} vertices with NaN or inf coordinates")
        if tets.ndim != 2 or tets.shape[1] != 4 or len(tets) == 0:
            raise InvalidMeshError(f"tets must have shape (m, 4) with m >= 1, got {tets.shape}")
        if not np.issubdtype(tets.dtype, np.integer):
            raise InvalidMeshError(f"tets must hold integer vertex ids, got dtype {tets.dtype}")
        if tets.min() < 0 or tets.max() >= len(positions):
            raise InvalidMeshError(
                f"tets must be vertex ids in [0, {len(positions)}), got range "
                f"[{tets.min()}, {tets.max()}]"
            )
        object.__setattr__(self, "rest_positions", readonly(positions, np.float64))
        object.__setattr__(self, "tets", readonly(tets, np.int64))
        sorted_ids = np.sort(self.tets, axis=1)
        repeated = np.flatnonzero((sorted_ids[:, 1:] == sorted_ids[:, :-1]).any(axis=1))
        if repeated.size:
            raise InvalidMeshError(
                f"{repeated.size} tets repeat a vertex id (first: tet {repeated[0]} = "
                f"{self.tets[repeated[0]].tolist()}); remove collapsed tets"
            )
        volumes = self.rest_volumes
        inverted = np.flatnonzero(volumes < 0)
        if inverted.size:
            raise InvalidMeshError(
                f"{inverted.size} of {len(volumes)} tets are inverted (first: tet {inverted[0]}, "
                f"volume {volumes[inverted[0]]:.3e} m^3); swap two vertices of each inverted tet, "
                f"or use TetMesh.from_unoriented()"
            )
        scale = float(np.abs(volumes).mean())
        degenerate = np.flatnonzero(volumes <= DEGENERATE_VOLUME_FRACTION * scale)
        if degenerate.size:
            raise InvalidMeshError(
                f"{degenerate.size} tets are degenerate (volume <= {DEGENERATE_VOLUME_FRACTION:g} "
                f"x mean; first: tet {degenerate[0]}, volume {volumes[degenerate[0]]:.3e} m^3); "
                f"remesh the object"
            )
        _, counts = np.unique(np.sort(self._all_faces, axis=1), axis=0, return_counts=True)
        if (counts > 2).any():
            raise InvalidMeshError(
                f"{int((counts > 2).sum())} faces are shared by more than two tets "
                f"(non-manifold mesh); remesh the object"
            )
        used = np.zeros(len(self.rest_positions), dtype=bool)
        used[self.tets.ravel()] = True
        if not used.all():
            raise InvalidMeshError(
                f"{int((~used).sum())} vertices belong to no tet; drop them "
                f"(e.g. with TetMesh.from_unoriented(..., drop_unused=True))"
            )

    @classmethod
    def from_unoriented(cls, rest_positions: ArrayLike, tets: ArrayLike, *,
                        drop_unused: bool = True) -> TetMesh:
        """Build a mesh from tets of either orientation, flipping the negative ones.

        Args:
            rest_positions: Vertex positions [m], shape (n, 3).
            tets: Vertex ids, shape (m, 4), either orientation.
            drop_unused: Remove vertices no tet references (and renumber).
        """
        positions = np.asarray(rest_positions, dtype=float)
        tets = np.array(tets, dtype=np.int64)
        if positions.ndim == 2 and tets.ndim == 2 and tets.shape[1] == 4 and len(tets):
            if tets.min() >= 0 and tets.max() < len(positions):
                corners = positions[tets]
                det = np.linalg.det(corners[:, 1:] - corners[:, :1])
                flip = det < 0
                tets[flip, 2], tets[flip, 3] = tets[flip, 3].copy(), tets[flip, 2].copy()
                if drop_unused:
                    used = np.unique(tets)
                    remap = np.full(len(positions), -1, dtype=np.int64)
                    remap[used] = np.arange(len(used))
                    positions, tets = positions[used], remap[tets]
        return cls(positions, np.asarray(tets))

    @property
    def vertex_count(self) -> int:
        """Number of vertices."""
        return len(self.rest_positions)

    @property
    def tet_count(self) -> int:
        """Number of tetrahedra."""
        return len(self.tets)

    @cached_property
    def rest_volumes(self) -> NDArray[np.float64]:
        """Signed rest volume of each tet [m^3], shape (tet_count,)."""
        corners = self.rest_positions[self.tets]
        volumes = np.linalg.det(corners[:, 1:] - corners[:, :1]) / 6.0
        volumes.flags.writeable = False
        return volumes

    @cached_property
    def volume(self) -> float:
        """Total rest volume [m^3]."""
        return float(self.rest_volumes.sum())

    @cached_property
    def _all_faces(self) -> NDArray[np.int64]:
        return self.tets[:, _TET_FACES].reshape(-1, 3)

    @cached_property
    def surface_faces(self) -> NDArray[np.int64]:
        """Boundary triangles, outward oriented, shape (face_count, 3), vertex ids of this mesh."""
        faces = self._all_faces
        keys = np.sort(faces, axis=1)
        _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
        boundary = faces[counts[inverse.ravel()] == 1]
        boundary.flags.writeable = False
        return boundary

    @cached_property
    def surface_vertex_ids(self) -> NDArray[np.int64]:
        """Sorted ids of the vertices on the boundary, shape (surface_vertex_count,)."""
        ids = np.unique(self.surface_faces)
        ids.flags.writeable = False
        return ids

    @cached_property
    def lumped_vertex_volumes(self) -> NDArray[np.float64]:
        """Volume lumped to each vertex (a quarter of each adjacent tet) [m^3], shape (n,)."""
        lumped = np.zeros(self.vertex_count)
        np.add.at(lumped, self.tets.ravel(), np.repeat(self.rest_volumes / 4.0, 4))
        lumped.flags.writeable = False
        return lumped

    @cached_property
    def rest_center_of_volume(self) -> NDArray[np.float64]:
        """Volume-weighted centroid of the tets at rest [m], shape (3,)."""
        centroids = self.rest_positions[self.tets].mean(axis=1)
        center = self.rest_volumes @ centroids / self.volume
        center.flags.writeable = False
        return center

    @cached_property
    def max_radius(self) -> float:
        """Largest distance from the rest centroid to a vertex [m] (the torque scale L)."""
        return float(np.linalg.norm(self.rest_positions - self.rest_center_of_volume, axis=1).max())

    def mass(self, density: float) -> float:
        """Object mass [kg] at ``density`` [kg/m^3]."""
        return float(density) * self.volume

    def center_of_mass(self, positions: ArrayLike | None = None) -> NDArray[np.float64]:
        """Centre of mass of a uniform-density body [m], shape (3,).

        Args:
            positions: Deformed vertex positions [m], shape (vertex_count, 3); rest if None.
                The element masses are the rest masses (mass is conserved per element).
        """
        x = self.rest_positions if positions is None else np.asarray(positions, dtype=float)
        return self.rest_volumes @ x[self.tets].mean(axis=1) / self.volume

    @cached_property
    def edges(self) -> NDArray[np.int64]:
        """Unique tet edges, shape (edge_count, 2)."""
        pairs = self.tets[:, [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]]].reshape(-1, 2)
        unique = np.unique(np.sort(pairs, axis=1), axis=0)
        unique.flags.writeable = False
        return unique

    def edge_lengths(self) -> NDArray[np.float64]:
        """Rest length of every unique edge [m], shape (edge_count,)."""
        a, b = self.rest_positions[self.edges[:, 0]], self.rest_positions[self.edges[:, 1]]
        return np.linalg.norm(b - a, axis=1)

    def translated(self, offset: ArrayLike) -> TetMesh:
        """Return a copy moved by ``offset`` [m], shape (3,)."""
        return replace(self, rest_positions=self.rest_positions + np.asarray(offset, float))

    def scaled(self, factor: float) -> TetMesh:
        """Return a copy scaled uniformly about the origin by ``factor`` (> 0)."""
        if not factor > 0:
            raise InvalidMeshError(f"scale factor must be > 0, got {factor}")
        return replace(self, rest_positions=self.rest_positions * float(factor))

    def transformed(self, X_new_old: ArrayLike) -> TetMesh:
        """Return a copy with positions mapped by the rigid 4x4 transform ``X_new_old``."""
        X = np.asarray(X_new_old, dtype=float)
        if X.shape != (4, 4):
            raise InvalidMeshError(f"transform must have shape (4, 4), got {X.shape}")
        return replace(self, rest_positions=self.rest_positions @ X[:3, :3].T + X[:3, 3])


def body_labels(mesh: TetMesh) -> NDArray[np.int64]:
    """Connected body of each tet (tets sharing a vertex are connected), shape (tet_count,).

    Labels are 0, 1, ... in order of each body's first tet.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    tets = mesh.tets
    rows = np.repeat(tets[:, 0], 3)
    cols = tets[:, 1:].ravel()
    graph = coo_matrix((np.ones(len(rows)), (rows, cols)),
                       shape=(mesh.vertex_count, mesh.vertex_count))
    _, vertex_labels = connected_components(graph, directed=False)
    labels = vertex_labels[tets[:, 0]]
    _, first, inverse = np.unique(labels, return_index=True, return_inverse=True)
    order = np.argsort(np.argsort(first))  # renumber by first appearance
    return order[inverse.ravel()].astype(np.int64)


def _folded_faces(mesh: TetMesh) -> NDArray[np.int64]:
    """Pairs of tets (k, 2) that share a face and lie on the same side of it (they overlap).

    Two positively oriented tets on opposite sides of a shared face list it with opposite
    windings; on the same side, with the same winding.
    """
    faces = mesh._all_faces
    smallest = np.argmin(faces, axis=1)
    rows = np.arange(len(faces))
    second, third = faces[rows, (smallest + 1) % 3], faces[rows, (smallest + 2) % 3]
    winding = second < third
    keys = np.sort(faces, axis=1)
    order = np.lexsort(keys.T[::-1])
    keys, winding = keys[order], winding[order]
    same_key = (keys[1:] == keys[:-1]).all(axis=1)
    folded = np.flatnonzero(same_key & (winding[1:] == winding[:-1]))
    owners = order // 4
    return np.stack([owners[folded], owners[folded + 1]], axis=1)


def _points_inside_tets(mesh: TetMesh, points: NDArray[np.float64], skip: NDArray[np.int64]
                        ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """(point index, tet index) pairs with the point strictly inside the tet.

    ``skip`` (p,) is a tet index to ignore for each point (its own tet, or -1).
    """
    from scipy.spatial import cKDTree

    corners = mesh.rest_positions[mesh.tets]                         # (m, 4, 3)
    centroids = corners.mean(axis=1)
    radii = np.linalg.norm(corners - centroids[:, None], axis=2).max(axis=1)
    pairs = cKDTree(points).sparse_distance_matrix(
        cKDTree(centroids), float(radii.max()) * (1 + 1e-9), output_type="ndarray")
    p, t = pairs["i"].astype(np.int64), pairs["j"].astype(np.int64)
    keep = (pairs["v"] <= radii[t] * (1 + 1e-9)) & (t != skip[p])
    p, t = p[keep], t[keep]
    if not len(p):
        return p, t
    edges = corners[:, 1:] - corners[:, :1]                          # (m, 3, 3) rows b-a ...
    inverse = np.linalg.inv(np.transpose(edges, (0, 2, 1)))          # columns b-a, c-a, d-a
    local = np.einsum("kij,kj->ki", inverse[t], points[p] - corners[t, 0])
    barycentric = np.concatenate([1.0 - local.sum(axis=1, keepdims=True), local], axis=1)
    inside = (barycentric > INSIDE_BARYCENTRIC).all(axis=1)
    return p[inside], t[inside]


def check_solid(mesh: TetMesh, *, allow_disconnected: bool = False, source: str = "mesh"
                ) -> None:
    """Check that ``mesh`` is one solid body whose tets do not overlap.

    Finds tets that fold over a shared face and vertices or tet centroids that lie strictly
    inside another tet (the volume there is counted twice). A crossing of two tets with no
    vertex and no centroid inside the other is not found (rare; it needs slivers).

    Args:
        mesh: The mesh.
        allow_disconnected: Accept several separate bodies (the simulator then squeezes them as
            one object; overlaps are still errors).
        source: Name used in messages (the file).

    Raises:
        InvalidMeshError: overlapping tets, or more than one body (naming the bodies' sizes).
    """
    folded = _folded_faces(mesh)
    if len(folded):
        a, b = folded[0]
        raise InvalidMeshError(
            f"{source}: {len(folded)} pairs of tets overlap across a shared face (first: tets "
            f"{a} and {b}), so their volume is counted twice; remesh the object")
    vertex_ids = np.arange(mesh.vertex_count)
    points = np.concatenate([mesh.rest_positions, mesh.rest_positions[mesh.tets].mean(axis=1)])
    skip = np.concatenate([np.full(mesh.vertex_count, -1), np.arange(mesh.tet_count)])
    inside_point, inside_tet = _points_inside_tets(mesh, points, skip)
    if len(inside_point):
        point = int(inside_point[0])
        what = (f"vertex {vertex_ids[point]}" if point < mesh.vertex_count
                else f"the centre of tet {point - mesh.vertex_count}")
        raise InvalidMeshError(
            f"{source}: overlapping tets: {len(np.unique(inside_tet))} tets contain another "
            f"tet's vertex or centre (first: {what} lies inside tet {int(inside_tet[0])}), so "
            f"the volume there is counted twice (volume {mesh.volume * 1e6:.3f} cm^3); remesh "
            f"the object, or merge the overlapping parts into one surface first")
    labels = body_labels(mesh)
    count = int(labels.max()) + 1
    if count > 1 and not allow_disconnected:
        volumes = np.bincount(labels, weights=mesh.rest_volumes)
        sizes = np.bincount(labels)
        shown = ", ".join(f"{sizes[k]} tets / {volumes[k] * 1e6:.3g} cm^3"
                          for k in np.argsort(-volumes)[:4])
        raise InvalidMeshError(
            f"{source}: {count} disconnected bodies ({shown}{', ...' if count > 4 else ''}); "
            f"softgrasp grasps one object: keep one body per file, or, if the pieces are "
            f"meant to be squeezed together, pass allow_disconnected=True in Python "
            f"(softgrasp mesh, sample, squeeze and shake: --allow-disconnected; plan and run "
            f"accept one body only)")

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

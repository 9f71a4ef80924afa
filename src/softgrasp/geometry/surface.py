"""Closed triangle surfaces: watertightness, manifoldness, outward orientation, components.

Surfaces are plain arrays: vertices (v, 3) [m] float64 and faces (f, 3) int64 vertex ids. scipy's
sparse graphs do the connectivity work (imported inside the functions).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from softgrasp.errors import InvalidMeshError
from softgrasp.geometry.mesh import TetMesh

REPAIR_HINT = ("repair it first (MeshLab: Filters > Cleaning and Repairing; Blender: 3D-Print "
               "toolbox) or reconstruct it from points")


def boundary_surface(mesh: TetMesh) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The boundary of ``mesh`` as a compact surface: vertices (v, 3) [m], outward faces (f, 3)."""
    ids = mesh.surface_vertex_ids
    remap = np.full(mesh.vertex_count, -1, dtype=np.int64)
    remap[ids] = np.arange(len(ids))
    return mesh.rest_positions[ids].copy(), remap[mesh.surface_faces]


def surface_volume(vertices: ArrayLike, faces: ArrayLike) -> float:
    """Signed volume enclosed by a closed, outward surface [m^3] (divergence theorem)."""
    corners = np.asarray(vertices, dtype=float)[np.asarray(faces)]
    return float(np.einsum("fd,fd->", corners[:, 0],
                           np.cross(corners[:, 1], corners[:, 2])) / 6.0)


def boundary_edge_count(faces: ArrayLike) -> int:
    """Edges used by exactly one face (the rims of holes)."""
    faces = np.asarray(faces, dtype=np.int64)
    edges = np.sort(faces[:, [[0, 1], [1, 2], [2, 0]]].reshape(-1, 2), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    return int((counts == 1).sum())


OPEN_SCAN_RIM_FRACTION = 1.0
"""A hole whose rim is longer than this fraction of the object's size (largest bounding-box side)
is no defect to patch: the surface is open on one side, like a single-view range scan."""


def hole_rims(vertices: ArrayLike, faces: ArrayLike) -> NDArray[np.float64]:
    """Length of each hole's rim [m], longest first, shape (hole_count,) (empty when closed).

    A rim is a connected set of boundary edges (edges used by one face).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    vertices = np.asarray(vertices, dtype=float)
    faces = np.asarray(faces, dtype=np.int64)
    edges = np.sort(faces[:, [[0, 1], [1, 2], [2, 0]]].reshape(-1, 2), axis=1)
    unique, counts = np.unique(edges, axis=0, return_counts=True)
    rim = unique[counts == 1]
    if len(rim) == 0:
        return np.zeros(0)
    graph = coo_matrix((np.ones(len(rim)), (rim[:, 0], rim[:, 1])),
                       shape=(len(vertices), len(vertices)))
    _, labels = connected_components(graph, directed=False)
    lengths = np.linalg.norm(vertices[rim[:, 1]] - vertices[rim[:, 0]], axis=1)
    per_rim = np.bincount(labels[rim[:, 0]], weights=lengths)
    return np.sort(per_rim[per_rim > 0])[::-1].astype(np.float64)


def _open_surface_message(vertices: NDArray, faces: NDArray, source: str) -> str:
    rims = hole_rims(vertices, faces)
    size = float(np.ptp(vertices[np.unique(faces)], axis=0).max())
    text = (f"{source}: not watertight: {boundary_edge_count(faces)} boundary edges around "
            f"{len(rims)} holes (longest rim {rims[0]:.4g} m, the object is {size:.4g} m across)")
    if rims[0] > OPEN_SCAN_RIM_FRACTION * size:
        return (f"{text}. One hole is as large as the object: this looks like a single-view "
                f"range scan, which shows one side only. Scan the object from all sides and merge "
                f"the views into a closed surface (MeshLab: Align, then Screened Poisson "
                f"reconstruction), or pass the merged points as a point cloud")
    return (f"{text}; fill small holes with --close-holes N (holes of up to N edges; library: "
            f"close_holes=N, needs pymeshlab) or {REPAIR_HINT}")


def check_surface(vertices: ArrayLike, faces: ArrayLike, *, source: str = "surface"
                  ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Check that a triangle surface is closed and manifold; return it outward-oriented.

    Args:
        vertices: Positions [m], shape (v, 3).
        faces: Vertex ids, shape (f, 3).
        source: Name used in messages.

    Raises:
        InvalidMeshError: with the count of open or non-manifold edges, or zero volume, and how
            to repair it.
    """
    vertices = np.asarray(vertices, dtype=float)
    faces = np.asarray(faces, dtype=np.int64)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or faces.ndim != 2 or faces.shape[1] != 3:
        raise InvalidMeshError(f"{source}: expected vertices (v, 3) and faces (f, 3), got "
                               f"{vertices.shape} and {faces.shape}")
    if len(faces) < 4 or faces.min() < 0 or faces.max() >= len(vertices):
        raise InvalidMeshError(f"{source}: needs at least 4 faces with ids in [0, {len(vertices)})")
    directed = faces[:, [[0, 1], [1, 2], [2, 0]]].reshape(-1, 2)
    edges = np.sort(directed, axis=1)
    _, inverse, counts = np.unique(edges, axis=0, return_inverse=True, return_counts=True)
    if (counts == 1).any():
        raise InvalidMeshError(_open_surface_message(vertices, faces, source))
    if (counts > 2).any():
        raise InvalidMeshError(f"{source}: non-manifold: {int((counts > 2).sum())} edges shared "
                               f"by more than two faces; {REPAIR_HINT}")
    faces = _oriented_consistently(faces, inverse.ravel(), directed[:, 0] < directed[:, 1])
    corners = vertices[faces]
    signed = np.einsum("fd,fd->f", corners[:, 0], np.cross(corners[:, 1], corners[:, 2])) / 6
    labels = _face_components(faces, inverse.ravel())
    component_volumes = np.bincount(labels, weights=signed)
    faces = np.where((component_volumes[labels] < 0)[:, None], faces[:, ::-1], faces)
    volume = float(np.abs(component_volumes).sum())
    extent = float(np.ptp(vertices, axis=0).max())
    if not volume > 1e-9 * max(extent, 1e-12) ** 3:
        raise InvalidMeshError(f"{source}: encloses zero volume ({volume:.3e} m^3): a flat or "
                               f"self-cancelling surface cannot be tetrahedralized")
    return vertices, np.ascontiguousarray(faces)


def _face_graph(face_count: int, edge_ids: NDArray) -> Any:
    """Sparse face adjacency (faces sharing an edge) of a closed manifold surface."""
    from scipy.sparse import coo_matrix

    owner = np.repeat(np.arange(face_count), 3)
    order = np.argsort(edge_ids, kind="stable")        # each edge id appears exactly twice
    first, second = owner[order[0::2]], owner[order[1::2]]
    return coo_matrix((np.ones(len(first)), (first, second)),
                      shape=(face_count, face_count)).tocsr()


def _face_components(faces: NDArray, edge_ids: NDArray) -> NDArray[np.int64]:
    from scipy.sparse.csgraph import connected_components

    graph = _face_graph(len(faces), edge_ids)
    return connected_components(graph, directed=False)[1].astype(np.int64)


def _oriented_consistently(faces: NDArray, edge_ids: NDArray, forward: NDArray) -> NDArray:
    """Flip faces so that neighbours traverse their shared edge in opposite directions."""
    from scipy.sparse.csgraph import breadth_first_order

    order = np.argsort(edge_ids, kind="stable")
    owner = np.repeat(np.arange(len(faces)), 3)
    a, b = owner[order[0::2]], owner[order[1::2]]
    same = forward[order[0::2]] == forward[order[1::2]]   # same direction: one must flip
    if not same.any():
        return faces
    graph = _face_graph(len(faces), edge_ids)
    relation = {}
    for f, g, flip in zip(a.tolist(), b.tolist(), same.tolist(), strict=True):
        relation[(f, g)] = relation[(g, f)] = flip
    flipped = np.zeros(len(faces), dtype=bool)
    seen = np.zeros(len(faces), dtype=bool)
    for root in range(len(faces)):
        if seen[root]:
            continue
        visit, parents = breadth_first_order(graph, root, directed=False)
        seen[visit] = True
        for face in visit[1:]:
            parent = parents[face]
            flipped[face] = flipped[parent] ^ relation[(int(parent), int(face))]
    return np.where(flipped[:, None], faces[:, ::-1], faces)


def largest_component(vertices: NDArray, faces: NDArray) -> tuple[NDArray, NDArray]:
    """Keep the connected part with the most faces (Poisson can leave small blobs)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    pairs = faces[:, [[0, 1], [1, 2], [2, 0]]].reshape(-1, 2)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])),
                       shape=(len(vertices), len(vertices)))
    _, labels = connected_components(graph, directed=False)
    face_labels = labels[faces[:, 0]]
    keep = faces[face_labels == np.bincount(face_labels).argmax()]
    used = np.unique(keep)
    remap = np.full(len(vertices), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return vertices[used], remap[keep]

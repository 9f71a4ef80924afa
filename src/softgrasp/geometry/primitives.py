"""Simple meshes built in code: structured boxes, a gmsh cylinder, tessellated box surfaces.

These serve tests, examples and the finger pads. The ten built-in test objects live in
``softgrasp.objects``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from softgrasp.errors import InvalidMeshError
from softgrasp.geometry.mesh import TetMesh

# Freudenthal (Kuhn) split of the unit cube into 6 tets along the main diagonal 0-7; the same
# split in every cell makes neighbouring cells share face diagonals (a conforming mesh).
_CUBE_CORNERS = np.array([[i, j, k] for k in (0, 1) for j in (0, 1) for i in (0, 1)])
_KUHN_TETS = np.array([[0, 1, 3, 7], [0, 1, 5, 7], [0, 2, 3, 7],
                       [0, 2, 6, 7], [0, 4, 5, 7], [0, 4, 6, 7]])


def box_tet_mesh(size: ArrayLike, divisions: ArrayLike, *,
                 center: ArrayLike = (0.0, 0.0, 0.0)) -> TetMesh:
    """Structured tet mesh of an axis-aligned box, 6 tets per grid cell.

    Args:
        size: Edge lengths (x, y, z) [m], each > 0.
        divisions: Cells along (x, y, z), each >= 1.
        center: Box centre [m], shape (3,).
    """
    size = np.asarray(size, dtype=float)
    divisions = np.asarray(divisions, dtype=np.int64)
    if size.shape != (3,) or divisions.shape != (3,) or (size <= 0).any() or (divisions < 1).any():
        raise InvalidMeshError(f"box needs 3 sizes > 0 and 3 divisions >= 1, got {size}, "
                               f"{divisions}")
    nx, ny, nz = divisions + 1
    axes = [np.linspace(-s / 2, s / 2, n) for s, n in zip(size, divisions + 1, strict=True)]
    gx, gy, gz = np.meshgrid(*axes, indexing="ij")
    positions = np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1) + np.asarray(center, float)
    index = np.arange(nx * ny * nz).reshape(nx, ny, nz)
    ci, cj, ck = np.meshgrid(*(np.arange(d) for d in divisions), indexing="ij")
    cell = np.stack([ci.ravel(), cj.ravel(), ck.ravel()], axis=1)          # (cells, 3)
    corner_ids = index[tuple((cell[:, None, :] + _CUBE_CORNERS[None]).transpose(2, 0, 1))]
    tets = corner_ids[:, _KUHN_TETS].reshape(-1, 4)
    return TetMesh.from_unoriented(positions, tets)


def box_surface_mesh(lower: ArrayLike, upper: ArrayLike, *, edge_length: float
                     ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Watertight, outward-oriented triangulated surface of an axis-aligned box.

    Args:
        lower, upper: Opposite corners [m], shape (3,).
        edge_length: Target edge length of the tessellation [m] (the actual one is at most this).

    Returns:
        vertices (v, 3) [m] and faces (f, 3) int64.
    """
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    if not edge_length > 0 or (upper <= lower).any():
        raise InvalidMeshError(f"box surface needs lower < upper and edge_length > 0, got "
                               f"{lower}, {upper}, {edge_length}")
    divisions = np.maximum(1, np.ceil((upper - lower) / edge_length).astype(int))
    mesh = box_tet_mesh(upper - lower, divisions, center=(upper + lower) / 2)
    ids = mesh.surface_vertex_ids
    remap = np.full(mesh.vertex_count, -1, dtype=np.int64)
    remap[ids] = np.arange(len(ids))
    return mesh.rest_positions[ids].copy(), remap[mesh.surface_faces]


def cylinder_tet_mesh(radius: float, height: float, *, edge_length: float,
                      center: ArrayLike = (0.0, 0.0, 0.0)) -> TetMesh:
    """Unstructured tet mesh of a z-axis cylinder from gmsh (OpenCASCADE), deterministic.

    Args:
        radius, height: Cylinder size [m].
        edge_length: Target element size [m]. For R = 3 cm, H = 10 cm: 10 mm gives 421
            vertices, 6.2 mm 1422 and 4.6 mm 2968.
        center: Centre of the cylinder [m].
    """
    if not (radius > 0 and height > 0 and edge_length > 0):
        raise InvalidMeshError(f"cylinder needs radius, height, edge_length > 0, got "
                               f"{radius}, {height}, {edge_length}")
    from softgrasp.geometry._gmsh import gmsh_session, tet_arrays

    with gmsh_session("cylinder") as gmsh:
        gmsh.model.occ.addCylinder(0, 0, -height / 2, 0, 0, height, radius)
        gmsh.model.occ.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeMin", edge_length)
        gmsh.option.setNumber("Mesh.MeshSizeMax", edge_length)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        gmsh.model.mesh.generate(3)
        positions, tets = tet_arrays(gmsh)
    return TetMesh.from_unoriented(positions + np.asarray(center, float), tets,
                                   drop_unused=True)

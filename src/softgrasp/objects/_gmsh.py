"""gmsh (OpenCASCADE kernel) helpers: build a solid with a callback, tet-mesh it reproducibly."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from softgrasp.errors import InvalidMeshError
from softgrasp.geometry.mesh import TetMesh


def mesh_occ_solid(build: Callable[[object], None], *, edge_length: float,
                   name: str = "object", optimize_netgen: bool = True) -> TetMesh:
    """Tet mesh of the OpenCASCADE solid made by ``build(gmsh.model.occ)``.

    The mesh is deterministic for a given gmsh version: one thread, a fixed random seed, a
    uniform target size (``MeshSizeMin = MeshSizeMax = edge_length``, no curvature refinement),
    the default Delaunay 3D algorithm, then gmsh's and Netgen's optimisers.

    Args:
        build: Called with ``gmsh.model.occ``; creates the solid (boolean operations allowed). It
            must leave exactly one volume after ``synchronize``.
        edge_length: Target element size [m].
        name: gmsh model name (for messages).
        optimize_netgen: Also run the Netgen optimiser (fewer slivers, a little slower).

    Raises:
        InvalidMeshError: the solid has no or several volumes, or gmsh fails.
    """
    from softgrasp.geometry._gmsh import gmsh_session, tet_arrays, uniform_size

    if not (np.isfinite(edge_length) and edge_length > 0):
        raise InvalidMeshError(f"edge_length must be > 0 m, got {edge_length}")
    with gmsh_session(name) as gmsh:
        build(gmsh.model.occ)
        gmsh.model.occ.removeAllDuplicates()
        gmsh.model.occ.synchronize()
        volumes = gmsh.model.getEntities(3)
        if len(volumes) != 1:
            raise InvalidMeshError(f"{name}: the OCC model has {len(volumes)} volumes, expected 1")
        uniform_size(gmsh, edge_length)
        gmsh.option.setNumber("Mesh.Optimize", 1)
        gmsh.option.setNumber("Mesh.OptimizeNetgen", 1 if optimize_netgen else 0)
        try:
            gmsh.model.mesh.generate(3)
        except Exception as error:  # gmsh raises a bare Exception carrying its log line
            raise InvalidMeshError(f"{name}: gmsh failed at edge length {edge_length} m: "
                                   f"{error}") from error
        positions, tets = tet_arrays(gmsh)
    return TetMesh.from_unoriented(positions, tets, drop_unused=True)


def gmsh_version() -> str:
    """The installed gmsh version string (part of the cache key)."""
    import gmsh

    return str(gmsh.__version__)

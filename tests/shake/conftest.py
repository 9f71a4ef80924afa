"""Fixtures of the ground-truth tests."""

from __future__ import annotations

import numpy as np
import pytest

from softgrasp.geometry.mesh import TetMesh
from softgrasp.sim import configure_threads


@pytest.fixture(scope="session", autouse=True)
def cli_threads():
    """The thread counts the CLI uses (one ipctk and one MKL thread): reproducible numbers."""
    configure_threads()


def mirrored_cylinder(radius: float, height: float, edge_length: float) -> TetMesh:
    """A z-axis cylinder centred at the origin whose mesh is exactly symmetric under x -> -x:
    gmsh meshes the half x >= 0 and the other half is its mirror image (the triangles on the
    plane x = 0 are shared, so the two halves conform)."""
    import gmsh

    gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.option.setNumber("Mesh.RandomSeed", 1)
        gmsh.model.add("half-cylinder")
        cylinder = gmsh.model.occ.addCylinder(0, 0, -height / 2, 0, 0, height, radius)
        box = gmsh.model.occ.addBox(0, -2 * radius, -height, 2 * radius, 4 * radius, 2 * height)
        gmsh.model.occ.intersect([(3, cylinder)], [(3, box)])
        gmsh.model.occ.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeMin", edge_length)
        gmsh.option.setNumber("Mesh.MeshSizeMax", edge_length)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        gmsh.model.mesh.generate(3)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        _, tet_nodes = gmsh.model.mesh.getElementsByType(4)
    finally:
        gmsh.finalize()
    positions = np.asarray(coords).reshape(-1, 3)
    order = np.empty(int(tags.max()) + 1, dtype=np.int64)
    order[tags.astype(np.int64)] = np.arange(len(tags))
    tets = order[np.asarray(tet_nodes, dtype=np.int64).reshape(-1, 4)]
    used = np.unique(tets)
    positions, tets = positions[used], np.searchsorted(used, tets)
    on_plane = np.abs(positions[:, 0]) < 1e-9 * radius
    positions[on_plane, 0] = 0.0
    # The mirror image: vertices off the plane get new ids, those on it are shared.
    image = np.arange(len(positions))
    off = np.flatnonzero(~on_plane)
    image[off] = len(positions) + np.arange(len(off))
    mirrored = positions[off] * np.array([-1.0, 1.0, 1.0])
    return TetMesh.from_unoriented(np.vstack([positions, mirrored]),
                                   np.vstack([tets, image[tets]]))


@pytest.fixture(scope="session")
def symmetric_cylinder() -> TetMesh:
    """R = 3 cm, H = 10 cm, 1 cm edges, symmetric under x -> -x."""
    return mirrored_cylinder(0.03, 0.10, 0.01)

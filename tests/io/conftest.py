"""Small meshes built in code for the I/O tests (no downloads, no big files)."""

from __future__ import annotations

import numpy as np
import pytest

from softgrasp.geometry.primitives import box_tet_mesh, cylinder_tet_mesh


@pytest.fixture(scope="session")
def small_box():
    """A 40 x 30 x 20 mm structured box, 2 x 2 x 1 cells (18 vertices, 24 tets)."""
    return box_tet_mesh((0.04, 0.03, 0.02), (2, 2, 1))


@pytest.fixture(scope="session")
def small_cylinder():
    """A gmsh cylinder, R = 2 cm, H = 5 cm, about 150 vertices (unstructured, irrational)."""
    return cylinder_tet_mesh(0.02, 0.05, edge_length=0.01)


@pytest.fixture(scope="session")
def sphere_surface():
    """A watertight icosphere of radius 4 cm: vertices (642, 3) and faces (1280, 3)."""
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.04)
    return np.asarray(sphere.vertices, float), np.asarray(sphere.faces, np.int64)

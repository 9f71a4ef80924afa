"""Fixtures for the FEM tests: tiny meshes built in code (see ``_fem_meshes.py``)."""

from __future__ import annotations

import numpy as np
import pytest
from _fem_meshes import CUBE_FIVE_TETS, CUBE_VERTICES, box_grid

from softgrasp.fem.material import Material
from softgrasp.fem.neohookean import ElasticModel
from softgrasp.geometry.mesh import TetMesh


@pytest.fixture
def cube_mesh() -> TetMesh:
    """Unit cube [0, 1]^3 split into 5 tets, 8 vertices (scaled to 10 cm)."""
    return TetMesh.from_unoriented(0.1 * CUBE_VERTICES, CUBE_FIVE_TETS)


@pytest.fixture
def grid_mesh() -> TetMesh:
    """2 x 2 x 3 box grid of 3 x 3 x 4.5 cm, 36 vertices, 72 tets."""
    return box_grid((2, 2, 3), (0.03, 0.03, 0.045))


@pytest.fixture
def single_tet_mesh() -> TetMesh:
    """One irregular, positively oriented tet."""
    x = np.array([[0.0, 0.0, 0.0], [0.02, 0.001, 0.0], [0.003, 0.018, 0.002],
                  [0.001, 0.002, 0.025]])
    return TetMesh(x, np.array([[0, 1, 2, 3]]))


@pytest.fixture
def material() -> Material:
    return Material(youngs_modulus=2e5, poisson_ratio=0.3, density=1000.0)


@pytest.fixture
def grid_model(grid_mesh, material) -> ElasticModel:
    return ElasticModel(grid_mesh, material)

"""Tiny tet meshes and deformed states for the FEM tests (imported by conftest and tests).

A uniquely named module rather than ``conftest`` imports, so other test folders' conftest files
cannot shadow it.
"""

from __future__ import annotations

import itertools

import numpy as np

from softgrasp.geometry.mesh import TetMesh

# Five tets of a unit cube (one central tet and four corner tets).
CUBE_VERTICES = np.array([[i, j, k] for k in (0, 1) for j in (0, 1) for i in (0, 1)], float)
CUBE_FIVE_TETS = np.array([[0, 1, 2, 4], [1, 3, 2, 7], [1, 2, 4, 7], [2, 4, 6, 7], [1, 4, 5, 7]])


def box_grid(cells: tuple[int, int, int], size: tuple[float, float, float]) -> TetMesh:
    """Structured box of ``cells`` hexahedra, each split into 6 Kuhn tets; lower corner at 0."""
    nx, ny, nz = cells
    axes = [np.linspace(0.0, s, c + 1) for s, c in zip(size, cells, strict=True)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)

    def vid(i, j, k):
        return (i * (ny + 1) + j) * (nz + 1) + k

    i, j, k = (a.ravel() for a in np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz),
                                              indexing="ij"))
    tets = []
    for perm in itertools.permutations(range(3)):  # 6 monotone paths from corner 000 to 111
        step = np.zeros((4, 3), dtype=np.int64)
        for s, axis in enumerate(perm):
            step[s + 1:, axis] += 1
        tets.append(np.stack([vid(i + d[0], j + d[1], k + d[2]) for d in step], axis=1))
    return TetMesh.from_unoriented(grid, np.concatenate(tets))


def deformed(mesh: TetMesh, seed: int, scale: float = 0.1) -> np.ndarray:
    """Rest positions plus a seeded random affine map and noise of ``scale`` x mesh size."""
    rng = np.random.default_rng(seed)
    x0 = mesh.rest_positions
    size = float(np.ptp(x0, axis=0).max())
    affine = np.eye(3) + scale * rng.standard_normal((3, 3))
    return x0 @ affine.T + scale * size * 0.3 * rng.standard_normal(x0.shape)

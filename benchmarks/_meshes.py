"""Structured box meshes and deformed states shared by the benchmarks."""

from __future__ import annotations

import itertools

import numpy as np

from softgrasp.geometry.mesh import TetMesh

# (cells, size [m]) giving roughly 400, 1,500 and 3,000 vertices (1.3k, 4.7k, 8.6k DOF), the
# sizes of the squeeze benchmark's cylinders (docs/engine.md#convergence).
SIZES = {
    "441 verts": ((6, 6, 8), (0.06, 0.06, 0.08)),
    "1573 verts": ((10, 10, 12), (0.06, 0.06, 0.072)),
    "2873 verts": ((12, 12, 16), (0.06, 0.06, 0.08)),
}


def box_grid(cells: tuple[int, int, int], size: tuple[float, float, float]) -> TetMesh:
    """Box of ``cells`` hexahedra split into 6 Kuhn tets each, lower corner at the origin."""
    nx, ny, nz = cells
    axes = [np.linspace(0.0, s, c + 1) for s, c in zip(size, cells, strict=True)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    i, j, k = (a.ravel() for a in np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz),
                                              indexing="ij"))
    tets = []
    for perm in itertools.permutations(range(3)):
        step = np.zeros((4, 3), dtype=np.int64)
        for s, axis in enumerate(perm):
            step[s + 1:, axis] += 1
        tets.append(np.stack([((i + d[0]) * (ny + 1) + j + d[1]) * (nz + 1) + k + d[2]
                              for d in step], axis=1))
    return TetMesh.from_unoriented(grid, np.concatenate(tets))


def squeezed(mesh: TetMesh, seed: int = 0) -> np.ndarray:
    """A squeeze-like state: 3 % lateral compression, Poisson bulge, 2 % of an edge of noise."""
    x0 = mesh.rest_positions
    centre = x0.mean(axis=0)
    f = np.diag([0.97, 1.01, 1.01])
    edge = float(np.median(mesh.edge_lengths()))
    noise = 0.02 * edge * np.random.default_rng(seed).standard_normal(x0.shape)
    return centre + (x0 - centre) @ f.T + noise

"""One gmsh session helper: gmsh is a single global session, so every mesher goes through here.

:func:`gmsh_session` takes the process-wide lock, initialises gmsh when nobody else has, sets the
options that make meshing reproducible (quiet, one thread, a fixed random seed), adds a model and
removes it afterwards. :func:`tet_arrays` reads the linear tets of the current model as plain
arrays. gmsh is imported inside the functions (it is a heavy library).
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
from numpy.typing import NDArray

_GMSH_LOCK = threading.RLock()  # one model at a time; re-entrant for nested helpers


@contextmanager
def gmsh_session(name: str) -> Iterator[Any]:
    """Yield the ``gmsh`` module with a fresh model ``name``; deterministic options set.

    The options: no terminal output, ``General.NumThreads = 1`` and ``Mesh.RandomSeed = 1`` (the
    same input gives the same mesh for a given gmsh version). The model is removed on exit, and
    gmsh finalised if this call initialised it.
    """
    import gmsh

    with _GMSH_LOCK:
        initialised_here = not gmsh.isInitialized()
        if initialised_here:
            gmsh.initialize(interruptible=False)
        try:
            gmsh.option.setNumber("General.Terminal", 0)
            gmsh.option.setNumber("General.NumThreads", 1)
            gmsh.option.setNumber("Mesh.RandomSeed", 1)
            gmsh.model.add(name)
            try:
                yield gmsh
            finally:
                gmsh.model.remove()
        finally:
            if initialised_here:
                gmsh.finalize()


def uniform_size(gmsh: Any, edge_length: float) -> None:
    """Ask for a uniform element size ``edge_length`` [m] (no curvature or point refinement)."""
    for option, value in (("Mesh.MeshSizeMin", edge_length), ("Mesh.MeshSizeMax", edge_length),
                          ("Mesh.MeshSizeFromCurvature", 0),
                          ("Mesh.MeshSizeExtendFromBoundary", 0),
                          ("Mesh.MeshSizeFromPoints", 0)):
        gmsh.option.setNumber(option, value)


def tet_arrays(gmsh: Any) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Positions (n, 3) [model units] and linear tets (m, 4) of the current gmsh model.

    Node tags are renumbered to 0-based rows; nodes no tet uses are kept (drop them with
    ``TetMesh.from_unoriented(..., drop_unused=True)``).
    """
    node_tags, coords, _ = gmsh.model.mesh.getNodes()
    _, tet_nodes = gmsh.model.mesh.getElementsByType(4)
    positions = np.asarray(coords, dtype=float).reshape(-1, 3)
    if len(node_tags) == 0:
        return positions, np.zeros((0, 4), dtype=np.int64)
    order = np.empty(int(np.max(node_tags)) + 1, dtype=np.int64)
    order[np.asarray(node_tags, dtype=np.int64)] = np.arange(len(node_tags))
    return positions, order[np.asarray(tet_nodes, dtype=np.int64).reshape(-1, 4)]

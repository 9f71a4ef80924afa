"""Surfaces built in code for the meshing tests (no downloads, no big files)."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(scope="session")
def sphere_surface():
    """A watertight icosphere of radius 4 cm: vertices (642, 3) and faces (1280, 3)."""
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.04)
    return np.asarray(sphere.vertices, float), np.asarray(sphere.faces, np.int64)

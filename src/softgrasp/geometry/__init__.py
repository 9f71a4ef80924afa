"""Geometry: tetrahedral meshes, rigid transforms and direction sets (numpy only)."""

from softgrasp.geometry.directions import DESERNO_16_INRADIUS, gravity_directions
from softgrasp.geometry.mesh import TetMesh

__all__ = ["DESERNO_16_INRADIUS", "TetMesh", "gravity_directions"]

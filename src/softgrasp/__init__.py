"""softgrasp: how good is a parallel-jaw grasp on a soft 3D object?

The package is layered (imports point downward only):

- ``geometry``, ``contacts``: meshes, transforms, direction sets; the contact data types.
- ``fem``, ``wrench``: elasticity on tet meshes; friction cones and grasp wrench spaces.
- ``sim``, ``metrics``, ``sampling``, ``io``: the FEM + IPC grasp simulator; quality metrics;
  grasp candidates; file formats.
- ``experiments``, ``plotting``, ``cli`` on top.

Importing ``softgrasp`` loads only numpy-level modules (no ipctk, no matplotlib).
"""

from softgrasp._version import __version__
from softgrasp.contacts import ContactFrame, Trajectory
from softgrasp.errors import (
    InvalidContactsError,
    InvalidInputError,
    InvalidMeshError,
    SoftGraspError,
    SoftGraspWarning,
    SolverDivergedError,
)
from softgrasp.geometry import TetMesh, gravity_directions

__all__ = [
    "ContactFrame",
    "InvalidContactsError",
    "InvalidInputError",
    "InvalidMeshError",
    "SoftGraspError",
    "SoftGraspWarning",
    "SolverDivergedError",
    "TetMesh",
    "Trajectory",
    "__version__",
    "gravity_directions",
]

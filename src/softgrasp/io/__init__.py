"""softgrasp.io: mesh and grasp files at the edges (meshio, trimesh, h5py imported lazily).

- :mod:`softgrasp.io.meshes`: tet meshes (``.msh``, ``.vtk``, ``.vtu``, ``.mesh``,
  ``.node``/``.ele``, DefGraspSim ``.tet``) in and out; closed surfaces and point clouds in; the
  unit (size) check. Tetrahedralizing surfaces and scans is :mod:`softgrasp.objects.meshing`;
  element quality is :mod:`softgrasp.geometry.quality`.
- :mod:`softgrasp.io.grasps`: DefGraspSim grasp files (HDF5 ``poses`` (N, 7)) and JSON.
"""

from softgrasp.io.grasps import matrices_to_poses, poses_to_matrices, read_grasps, write_grasps
from softgrasp.io.meshes import (
    check_units,
    read_point_cloud,
    read_surface_mesh,
    read_tet_mesh,
    size_problem,
    write_tet_mesh,
)

__all__ = [
    "check_units",
    "matrices_to_poses",
    "poses_to_matrices",
    "read_grasps",
    "read_point_cloud",
    "read_surface_mesh",
    "read_tet_mesh",
    "size_problem",
    "write_grasps",
    "write_tet_mesh",
]

"""softgrasp.io: mesh and grasp files at the edges (meshio, trimesh, gmsh, h5py imported lazily).

- :mod:`softgrasp.io.meshes`: tet meshes (``.msh``, ``.vtk``, ``.vtu``, ``.mesh``,
  ``.node``/``.ele``, DefGraspSim ``.tet``), surfaces and point clouds to tet meshes, quality.
- :mod:`softgrasp.io.grasps`: DefGraspSim grasp files (HDF5 ``poses`` (N, 7)) and JSON.
"""

from softgrasp.io.grasps import matrices_to_poses, poses_to_matrices, read_grasps, write_grasps
from softgrasp.io.meshes import (
    MeshQuality,
    check_surface,
    check_units,
    mesh_quality,
    read_point_cloud,
    read_surface_mesh,
    read_tet_mesh,
    reconstruct_point_cloud,
    tetrahedralize_surface,
    write_tet_mesh,
)

__all__ = [
    "MeshQuality",
    "check_surface",
    "check_units",
    "matrices_to_poses",
    "mesh_quality",
    "poses_to_matrices",
    "read_grasps",
    "read_point_cloud",
    "read_surface_mesh",
    "read_tet_mesh",
    "reconstruct_point_cloud",
    "tetrahedralize_surface",
    "write_grasps",
    "write_tet_mesh",
]

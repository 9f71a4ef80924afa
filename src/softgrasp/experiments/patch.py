"""The contact patch of a squeezed grasp: its area, where it is, and the mesh size.

A :class:`~softgrasp.contacts.ContactFrame` from the simulator has one contact per object surface
vertex that carries finger force (``SimModel.contact_frame``): the point is the vertex's
deformed position. The patch measures here put those vertices back on the mesh:

* **contact area** (nodal) = the sum, over the loaded vertices, of their lumped surface area (a
  third of the area of every adjacent surface triangle, deformed configuration). It is the area
  over which the FEM spreads the finger force (a nodal force is pressure times nodal area), and
  it is defined for a patch of one vertex. It overestimates the true patch by about half a ring
  of elements along the rim;
* **contact area (faces)** = the area of the surface triangles whose three vertices are all
  loaded by the same finger: it underestimates by about half a ring, so the two bracket the
  patch and converge to the same limit, both with an error of order h (the rim);
* **patch centre** of each finger: the force-weighted mean of its contact points, the place of
  the grasp on the object (``docs/experiments-protocols.md#convergence`` compares it across
  meshes);
* **mesh size** h = the median rest length of the tet edges.

A vertex counts as loaded when the barrier of a finger pushes on it, i.e. it lies within the
barrier distance dhat of the pad, so the area includes the barrier layer's rim.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from softgrasp.contacts import ContactFrame
from softgrasp.geometry.mesh import TetMesh

MATCH_TOLERANCE = 1e-9
"""A contact point is its vertex when they agree to this fraction of the object's size (the
simulator copies the vertex position, so they agree exactly; a saved trajectory is float64)."""


def mesh_size(mesh: TetMesh) -> float:
    """Characteristic mesh size h [m]: the median rest length of the unique tet edges."""
    return float(np.median(mesh.edge_lengths()))


def face_areas(positions: NDArray[np.float64], faces: NDArray[np.int64]) -> NDArray[np.float64]:
    """Area of every triangle of ``faces`` (shape (f, 3)) at ``positions`` (shape (n, 3)) [m^2],
    shape (f,)."""
    triangles = positions[faces]
    return 0.5 * np.linalg.norm(np.cross(triangles[:, 1] - triangles[:, 0],
                                         triangles[:, 2] - triangles[:, 0]), axis=1)


def nodal_areas(positions: NDArray[np.float64], faces: NDArray[np.int64]) -> NDArray[np.float64]:
    """Lumped surface area of every vertex [m^2], shape (n,): a third of the area of each
    adjacent triangle of ``faces`` (shape (f, 3)) at ``positions`` (shape (n, 3)); 0 off the
    surface."""
    lumped = np.zeros(len(positions))
    np.add.at(lumped, faces.ravel(), np.repeat(face_areas(positions, faces) / 3.0, 3))
    return lumped


@dataclass(frozen=True, eq=False)
class PatchMeasures:
    """The finger-object contact patch of one frame (see the module docstring).

    Attributes:
        area: Nodal contact area [m^2], both fingers (NaN when the contacts are not mesh
            vertices).
        area_faces: Area of the fully loaded surface triangles [m^2], both fingers.
        centres: Force-weighted patch centre of finger 0 and finger 1 [m], object frame, shape
            (2, 3); NaN for a finger without contact.
    """

    area: float
    area_faces: float
    centres: NDArray[np.float64]

    def as_columns(self) -> dict[str, float]:
        """Result-row columns: ``contact_area_m2``, ``contact_area_faces_m2`` and
        ``patch_centre_<finger>_<axis>_m``."""
        columns = {"contact_area_m2": self.area, "contact_area_faces_m2": self.area_faces}
        for finger in range(2):
            for axis, value in zip("xyz", self.centres[finger], strict=True):
                columns[f"patch_centre_{finger}_{axis}_m"] = float(value)
        return columns

    @classmethod
    def missing(cls) -> PatchMeasures:
        """All NaN (the target force was never reached)."""
        return cls(math.nan, math.nan, np.full((2, 3), math.nan))


def patch_centres(frame: ContactFrame) -> NDArray[np.float64]:
    """Force-weighted centre of each finger's contact points [m], shape (2, 3) (NaN rows for a
    finger without force)."""
    centres = np.full((2, 3), math.nan)
    for finger in range(2):
        mine = frame.finger_ids == finger
        total = float(frame.normal_forces[mine].sum())
        if total > 0:
            centres[finger] = frame.normal_forces[mine] @ frame.points[mine] / total
    return centres


def patch_measures(mesh: TetMesh, positions: NDArray[np.float64],
                   frame: ContactFrame) -> PatchMeasures:
    """Contact area and patch centres of ``frame``, whose contacts are vertices of ``mesh`` at
    the deformed ``positions`` [m], shape (vertex_count, 3).

    The areas are NaN when a contact point is not a surface vertex (a frame from another source).
    """
    from scipy.spatial import cKDTree

    centres = patch_centres(frame)
    if not len(frame.points):
        return PatchMeasures(0.0, 0.0, centres)
    positions = np.asarray(positions, dtype=float)
    surface = mesh.surface_vertex_ids
    distance, index = cKDTree(positions[surface]).query(frame.points)
    if float(distance.max()) > MATCH_TOLERANCE * mesh.max_radius:
        return PatchMeasures(math.nan, math.nan, centres)
    vertices = surface[index]
    faces = mesh.surface_faces
    areas = face_areas(positions, faces)
    lumped = np.zeros(mesh.vertex_count)
    np.add.at(lumped, faces.ravel(), np.repeat(areas / 3.0, 3))
    area = area_faces = 0.0
    for finger in range(2):
        loaded = np.zeros(mesh.vertex_count, dtype=bool)
        loaded[vertices[frame.finger_ids == finger]] = True
        area += float(lumped[loaded].sum())
        area_faces += float(areas[loaded[faces].all(axis=1)].sum())
    return PatchMeasures(area, area_faces, centres)

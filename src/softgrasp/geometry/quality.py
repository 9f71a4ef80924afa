"""Element quality of tet meshes: dihedral angles, radius ratios, slivers (vectorised over tets).

A *sliver* is a tet with a dihedral angle below :data:`SLIVER_DIHEDRAL_DEG`; a *poor* tet has a
radius ratio ``3 r_in / r_circ`` (1 for a regular tet, 0 for a flat one) below
:data:`MIN_RADIUS_RATIO`. Either makes the FEM stiff and slow where it sits (a flat tet has a
huge stiffness in one direction), so the meshers reject or repair them by default.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from softgrasp.errors import MeshQualityWarning
from softgrasp.geometry.mesh import TetMesh

SLIVER_DIHEDRAL_DEG = 5.0
"""Tets with a dihedral angle below this [deg] count as slivers."""
MIN_RADIUS_RATIO = 0.1
"""Tets with a radius ratio (3 r_in / r_circ, 1 for a regular tet) below this count as poor."""

_FACES = np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]])


@dataclass(frozen=True)
class MeshQuality:
    """Size and element quality of a tet mesh.

    Attributes:
        vertex_count: Number of vertices.
        tet_count: Number of tetrahedra.
        surface_vertex_count: Vertices on the boundary.
        volume: Total rest volume [m^3].
        extent: Bounding-box size (x, y, z) [m].
        min_dihedral_deg: Smallest dihedral angle of any tet [deg] (70.53 for a regular tet).
        max_dihedral_deg: Largest dihedral angle of any tet [deg].
        min_radius_ratio: Smallest ``3 r_in / r_circ`` (1 regular, 0 flat).
        mean_radius_ratio: Mean of the same.
        sliver_count: Tets with a dihedral angle below :data:`SLIVER_DIHEDRAL_DEG`.
        poor_count: Tets with a radius ratio below :data:`MIN_RADIUS_RATIO`.
        min_edge_length, mean_edge_length: Edge lengths [m].
    """

    vertex_count: int
    tet_count: int
    surface_vertex_count: int
    volume: float
    extent: tuple[float, float, float]
    min_dihedral_deg: float
    max_dihedral_deg: float
    min_radius_ratio: float
    mean_radius_ratio: float
    sliver_count: int
    poor_count: int
    min_edge_length: float
    mean_edge_length: float

    @property
    def acceptable(self) -> bool:
        """True when no tet is a sliver or poor (the thresholds of this module)."""
        return self.sliver_count == 0 and self.poor_count == 0

    def summary(self) -> str:
        """One line for people: counts, volume and the quality numbers."""
        return (f"{self.vertex_count} vertices, {self.tet_count} tets, volume "
                f"{self.volume * 1e6:.2f} cm^3, dihedral [{self.min_dihedral_deg:.1f}, "
                f"{self.max_dihedral_deg:.1f}] deg, radius ratio min {self.min_radius_ratio:.3f} "
                f"mean {self.mean_radius_ratio:.3f}, {self.sliver_count} slivers "
                f"(< {SLIVER_DIHEDRAL_DEG:g} deg), {self.poor_count} poor (< {MIN_RADIUS_RATIO:g})")

    def problem(self) -> str:
        """What is wrong, in words ("" when :attr:`acceptable`)."""
        if self.acceptable:
            return ""
        return (f"{self.sliver_count} sliver tets (dihedral < {SLIVER_DIHEDRAL_DEG:g} deg, min "
                f"{self.min_dihedral_deg:.2f}) and {self.poor_count} poor tets (radius ratio < "
                f"{MIN_RADIUS_RATIO:g}, min {self.min_radius_ratio:.3f})")


def tet_dihedral_angles(positions: ArrayLike, tets: ArrayLike) -> NDArray[np.float64]:
    """The six dihedral angles of each tet [rad], shape (tet_count, 6)."""
    corners = np.asarray(positions, dtype=float)[np.asarray(tets)]
    a, b, c = (corners[:, _FACES[:, k]] for k in range(3))            # (m, 4, 3) each
    normals = np.cross(b - a, c - a)
    normals /= np.linalg.norm(normals, axis=2, keepdims=True)
    i, j = np.triu_indices(4, k=1)
    cosines = -np.einsum("mkd,mkd->mk", normals[:, i], normals[:, j])
    return np.arccos(np.clip(cosines, -1.0, 1.0))


def tet_radius_ratios(positions: ArrayLike, tets: ArrayLike) -> NDArray[np.float64]:
    """Normalised radius ratio ``3 r_in / r_circ`` of each tet, shape (tet_count,)."""
    corners = np.asarray(positions, dtype=float)[np.asarray(tets)]
    p0, p1, p2, p3 = (corners[:, k] for k in range(4))
    volume = np.abs(np.einsum("md,md->m", np.cross(p1 - p0, p2 - p0), p3 - p0)) / 6.0
    areas = sum(0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
                for a, b, c in ((p1, p2, p3), (p0, p3, p2), (p0, p1, p3), (p0, p2, p1)))
    r_in = 3.0 * volume / areas
    # Circumradius from the products of opposite edge lengths (Crelle's formula).
    aA = np.linalg.norm(p1 - p0, axis=1) * np.linalg.norm(p3 - p2, axis=1)
    bB = np.linalg.norm(p2 - p0, axis=1) * np.linalg.norm(p3 - p1, axis=1)
    cC = np.linalg.norm(p3 - p0, axis=1) * np.linalg.norm(p2 - p1, axis=1)
    product = (aA + bB + cC) * (aA + bB - cC) * (aA - bB + cC) * (-aA + bB + cC)
    with np.errstate(divide="ignore", invalid="ignore"):
        r_circ = np.sqrt(np.maximum(product, 0.0)) / (24.0 * volume)
        ratio = np.where(volume > 0, 3.0 * r_in / r_circ, 0.0)
    return np.nan_to_num(ratio, nan=0.0)


def bad_tets(positions: ArrayLike, tets: ArrayLike) -> NDArray[np.bool_]:
    """Which tets are slivers or poor (the thresholds above), shape (tet_count,)."""
    dihedral = np.degrees(tet_dihedral_angles(positions, tets)).min(axis=1)
    return (dihedral < SLIVER_DIHEDRAL_DEG) | (tet_radius_ratios(positions, tets)
                                               < MIN_RADIUS_RATIO)


def mesh_quality(mesh: TetMesh) -> MeshQuality:
    """Quality numbers of ``mesh`` (vectorised over tets)."""
    dihedral = np.degrees(tet_dihedral_angles(mesh.rest_positions, mesh.tets))
    ratios = tet_radius_ratios(mesh.rest_positions, mesh.tets)
    lengths = mesh.edge_lengths()
    extent = np.ptp(mesh.rest_positions, axis=0)
    return MeshQuality(
        vertex_count=mesh.vertex_count, tet_count=mesh.tet_count,
        surface_vertex_count=len(mesh.surface_vertex_ids), volume=mesh.volume,
        extent=(float(extent[0]), float(extent[1]), float(extent[2])),
        min_dihedral_deg=float(dihedral.min()), max_dihedral_deg=float(dihedral.max()),
        min_radius_ratio=float(ratios.min()), mean_radius_ratio=float(ratios.mean()),
        sliver_count=int((dihedral.min(axis=1) < SLIVER_DIHEDRAL_DEG).sum()),
        poor_count=int((ratios < MIN_RADIUS_RATIO).sum()),
        min_edge_length=float(lengths.min()), mean_edge_length=float(lengths.mean()),
    )


def warn_if_poor(mesh: TetMesh, *, source: str = "mesh", stacklevel: int = 2) -> MeshQuality:
    """Return :func:`mesh_quality`, warning (:class:`MeshQualityWarning`) about slivers."""
    quality = mesh_quality(mesh)
    if not quality.acceptable:
        warnings.warn(
            f"{source}: {quality.problem()}; the FEM may be stiff or slow there. Remesh with a "
            f"smaller edge length or smooth the surface first",
            MeshQualityWarning, stacklevel=stacklevel + 1)
    return quality

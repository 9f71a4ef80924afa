"""From a surface or a point cloud to a tet mesh of a wanted size, checked against the input.

:func:`mesh_surface` is the pipeline behind ``softgrasp mesh`` and ``softgrasp plan`` on scans:

1. *Check* the surface is closed (optionally fill small holes first, ``close_holes``).
2. *Size*: the edge length ``h`` comes from the target vertex count (first guess from the
   volume, ``h = 1.15 (V / N)^(1/3)``), or is given.
3. *Decimate* dense input (a 28k-vertex scan) to about :data:`DECIMATION_EDGE_FRACTION` ``h``
   per edge with pymeshlab's quadric edge collapse, so the later stages do not pay for detail the
   tet mesh cannot keep.
4. *Tetrahedralize* (:class:`MeshingMethod`):

   - ``gmsh`` (the default): pymeshlab remeshes the surface isotropically at ``h`` (no
     operation moving it more than a quarter of the surface tolerance), gmsh fills it
     with tets of size ``h`` keeping those triangles as the boundary, then gmsh's and Netgen's
     optimisers remove interior slivers. One thread and a fixed seed: **the same input gives the
     same mesh**. Without pymeshlab, gmsh reparametrizes and remeshes the surface itself, which
     can lose thin parts (the deviation check below then says so).
   - ``ftetwild``: the same remeshed surface, then fTetWild (the paper's mesher, ``pytetwild``)
     with the ideal edge length ``h`` and an envelope of ``min(h / 8, max_surface_error * size /
     4)``. fTetWild is robust to self-intersecting input, but **not reproducible**: it shuffles
     with ``std::random_device`` and cannot be seeded (four single-threaded runs on one box gave
     four meshes, 711 to 1001 vertices), so it is never the default. On the raw (decimated)
     28k-vertex bunny it took 105 s per try; on the remeshed surface about 3 s.
   - ``auto``: ``gmsh``; if gmsh fails on the surface and fTetWild is installed, fTetWild (said
     in :attr:`MeshingReport.notes`).

   With a target, ``h`` is corrected from the vertex counts obtained (a power law fitted through
   the last two tries) until the count is within :data:`SEARCH_TOLERANCE` or
   ``max_iterations`` meshes were made; the closest is kept.
5. *Check the result*: the vertex count within :data:`TARGET_TOLERANCE` of the target (else a
   :class:`~softgrasp.errors.MeshQualityWarning` saying what was obtained and why); the surface
   deviation (two-sided, vertex-sampled Hausdorff distance between the tet mesh's boundary and the
   input) at most ``max_surface_error`` x the object's size (default :data:`MAX_SURFACE_ERROR`,
   2 %; else :class:`~softgrasp.errors.InvalidMeshError` naming ``--max-surface-error``); no
   slivers (:mod:`softgrasp.geometry.quality`): flat tets on the boundary are peeled off, and any
   left make it an error unless ``allow_slivers``.

Point clouds go through :func:`reconstruct_point_cloud` (screened Poisson or ball pivoting with
pymeshlab) first; dense clouds are thinned on a voxel grid to :data:`MAX_RECONSTRUCTION_POINTS`.

pymeshlab and pytetwild are the optional extra ``softgrasp[scan]``; gmsh, trimesh and scipy are
core dependencies. All are imported inside the functions.
"""

from __future__ import annotations

import functools
import math
import os
import shutil
import sys
import tempfile
import threading
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from softgrasp.errors import InvalidInputError, InvalidMeshError, MeshQualityWarning
from softgrasp.geometry.mesh import TetMesh
from softgrasp.geometry.quality import MeshQuality, bad_tets, mesh_quality
from softgrasp.geometry.surface import (
    boundary_surface,
    check_surface,
    largest_component,
    surface_volume,
)

DEFAULT_TARGET_VERTICES = 1500
"""Vertex count asked for when neither a target nor an edge length is given."""
MIN_TARGET_VERTICES = 50
"""Smallest target vertex count accepted."""
TARGET_TOLERANCE = 0.25
"""A tet mesh whose vertex count is off the target by more than this fraction is reported with a
warning (what was obtained and why)."""
SEARCH_TOLERANCE = 0.10
"""The edge-length search stops once the vertex count is within this fraction of the target."""
MAX_SURFACE_ERROR = 0.02
"""Default tolerance of the surface deviation, as a fraction of the object's size (its largest
bounding-box side): 2 %, 3 mm on a 156 mm bunny."""
DECIMATION_EDGE_FRACTION = 0.25
"""Dense input is decimated to edges of about this fraction of the tet edge length."""
MAX_RECONSTRUCTION_POINTS = 30000
"""Point clouds with more points are thinned on a voxel grid before surface reconstruction."""
MIN_POINT_CLOUD_POINTS = 100
"""Fewer points than this cannot be reconstructed into a meaningful surface."""
DEVIATION_SAMPLES = 6000
"""Input vertices (evenly strided) measured against the tet surface in the deviation check."""
STALE_SCRATCH_AGE_S = 86400.0
"""fTetWild scratch folders (``softgrasp-ftetwild-*``) older than this [s] are deleted: what a
killed run left behind."""

SCAN_EXTRA_HINT = "pip install softgrasp[scan]"
SCRATCH_PREFIX = "softgrasp-ftetwild-"

_FTETWILD_LOCK = threading.Lock()  # fTetWild needs a chdir (process-wide)


class MeshingMethod(StrEnum):
    """Tetrahedralizer (see the module docstring)."""

    AUTO = "auto"
    GMSH = "gmsh"
    FTETWILD = "ftetwild"


@dataclass(frozen=True)
class SurfaceDeviation:
    """How far a tet mesh's boundary lies from the input surface (vertex-sampled Hausdorff).

    Attributes:
        to_input: Largest distance of a boundary vertex of the tet mesh to the input surface [m].
        from_input: Largest distance of an input vertex (up to :data:`DEVIATION_SAMPLES`,
            evenly strided) to the tet mesh's boundary [m] (lost ears show here).
        size: The object's size, its largest bounding-box side [m].
    """

    to_input: float
    from_input: float
    size: float

    @property
    def hausdorff(self) -> float:
        """The larger of the two directions [m]."""
        return max(self.to_input, self.from_input)

    @property
    def relative(self) -> float:
        """:attr:`hausdorff` as a fraction of :attr:`size`."""
        return self.hausdorff / self.size


@dataclass(frozen=True)
class MeshingReport:
    """A tet mesh and how it was made.

    Attributes:
        mesh: The tet mesh (input frame and units).
        method: The tetrahedralizer used.
        edge_length: Edge length of the kept mesh [m] (the one asked for, not the measured mean).
        target_vertices: Vertex count asked for (None when an edge length was given).
        attempts: (edge length [m], vertex count) of every mesh made, in order.
        input_faces: Triangles of the input surface.
        mesher_faces: Triangles handed to the tet mesher (after decimation / remeshing).
        deviation: Surface deviation of the kept mesh from the input.
        quality: Element quality of the kept mesh.
        notes: What was done beyond the plain path (decimation, peeled slivers, a fallback).
        reproducible: Whether the same input gives the same mesh (False for fTetWild).
        elapsed_s: Wall time of :func:`mesh_surface` [s].
    """

    mesh: TetMesh
    method: MeshingMethod
    edge_length: float
    target_vertices: int | None
    attempts: tuple[tuple[float, int], ...]
    input_faces: int
    mesher_faces: int
    deviation: SurfaceDeviation
    quality: MeshQuality
    notes: tuple[str, ...]
    reproducible: bool
    elapsed_s: float

    @property
    def target_error(self) -> float | None:
        """Relative error of the vertex count against the target (None without a target)."""
        if self.target_vertices is None:
            return None
        return self.mesh.vertex_count / self.target_vertices - 1.0

    def summary(self) -> str:
        """A few lines for people: size against target, tries, deviation, notes."""
        goal = (f"target {self.target_vertices}" if self.target_vertices is not None
                else f"edge length {self.edge_length * 1e3:.2f} mm")
        tries = ", ".join(f"{h * 1e3:.2f} mm -> {n}" for h, n in self.attempts)
        lines = [
            f"{self.method.value}: {self.mesh.vertex_count} vertices, {self.mesh.tet_count} tets "
            f"({goal}; tries: {tries}) in {self.elapsed_s:.1f} s"
            f"{'' if self.reproducible else ' (fTetWild: not reproducible)'}",
            f"surface deviation from the input: {self.deviation.hausdorff * 1e3:.2f} mm "
            f"({self.deviation.relative * 100:.2f} % of {self.deviation.size * 1e3:.1f} mm; "
            f"tet surface -> input {self.deviation.to_input * 1e3:.2f} mm, input -> tet surface "
            f"{self.deviation.from_input * 1e3:.2f} mm)",
        ]
        lines += [f"note: {note}" for note in self.notes]
        return "\n".join(lines)


Progress = Callable[[str], None]


def _no_progress(_: str) -> None:
    pass


# --------------------------------------------------------------------------------------------
# The pipeline
# --------------------------------------------------------------------------------------------

def mesh_surface(vertices: ArrayLike, faces: ArrayLike, *, target_vertices: int | None = None,
                 edge_length: float | None = None, method: MeshingMethod | str = "auto",
                 max_surface_error: float = MAX_SURFACE_ERROR, allow_slivers: bool = False,
                 close_holes: int = 0, max_iterations: int = 5,
                 progress: Progress | None = None) -> MeshingReport:
    """Tetrahedralize a closed surface to a target size and check the result.

    Args:
        vertices: Surface positions [m], shape (v, 3).
        faces: Triangles, shape (f, 3) (any consistent or inconsistent winding; made outward).
        target_vertices: Wanted vertex count (>= :data:`MIN_TARGET_VERTICES`); with neither this
            nor ``edge_length``, :data:`DEFAULT_TARGET_VERTICES`.
        edge_length: Edge length [m] instead of a target count.
        method: ``"auto"``, ``"gmsh"`` or ``"ftetwild"`` (:class:`MeshingMethod`).
        max_surface_error: Largest accepted surface deviation, as a fraction of the object's size.
        allow_slivers: Keep slivers that cannot be repaired (with a warning) instead of failing.
        close_holes: Fill holes of up to this many boundary edges first (0: the surface must be
            closed; needs pymeshlab).
        max_iterations: Meshes tried in the search for ``target_vertices``.
        progress: Called with a short text at the start of each stage (a progress bar).

    Returns:
        The :class:`MeshingReport`.

    Raises:
        InvalidInputError: bad options; a method or option whose library is missing.
        InvalidMeshError: the surface is not closed; the mesher failed; the deviation is over
            ``max_surface_error``; slivers remain and ``allow_slivers`` is False.

    Warns:
        MeshQualityWarning: the vertex count is off the target by more than
            :data:`TARGET_TOLERANCE`; slivers kept with ``allow_slivers``.
    """
    start = time.perf_counter()
    progress = progress or _no_progress
    method = _check_method(method)
    target = _check_size_options(target_vertices, edge_length)
    if not (np.isfinite(max_surface_error) and max_surface_error > 0):
        raise InvalidInputError(f"max_surface_error must be a fraction > 0 of the object's size "
                                f"(0.02 = 2 %), got {max_surface_error}")
    if not (isinstance(max_iterations, int | np.integer) and max_iterations >= 1):
        raise InvalidInputError(f"max_iterations must be an integer >= 1, got {max_iterations}")
    notes: list[str] = []
    vertices = np.asarray(vertices, dtype=float)
    faces = np.asarray(faces, dtype=np.int64)
    if close_holes:
        progress("closing holes")
        vertices, faces, note = _close_holes(vertices, faces, int(close_holes))
        notes.append(note)
    vertices, faces = check_surface(vertices, faces)
    size = float(np.ptp(vertices, axis=0).max())
    volume = surface_volume(vertices, faces)
    if edge_length is not None:
        h = float(edge_length)
    else:
        assert target is not None   # _check_size_options gives one of the two
        h = 1.15 * (volume / target) ** (1 / 3)

    work_vertices, work_faces = vertices, faces
    if _pymeshlab() is not None:
        progress(f"decimating {len(faces)} triangles")
        work_vertices, work_faces, note = _decimate(vertices, faces, h)
        if note:
            notes.append(note)
    if method is MeshingMethod.AUTO:
        method = MeshingMethod.GMSH
        try:
            attempts, mesh, used_h, mesher_faces = _search(
                MeshingMethod.GMSH, work_vertices, work_faces, h, target, size,
                max_surface_error, max_iterations, progress, notes)
        except InvalidMeshError as error:
            if not ftetwild_available():
                raise
            notes.append(f"gmsh failed ({error}); used fTetWild instead")
            method = MeshingMethod.FTETWILD
            attempts, mesh, used_h, mesher_faces = _search(
                method, work_vertices, work_faces, h, target, size, max_surface_error,
                min(max_iterations, 3), progress, notes)
    else:
        if method is MeshingMethod.FTETWILD and not ftetwild_available():
            raise InvalidInputError(f"method 'ftetwild' needs pytetwild: {SCAN_EXTRA_HINT} (or "
                                    f"use method 'gmsh', the default)")
        attempts, mesh, used_h, mesher_faces = _search(
            method, work_vertices, work_faces, h, target, size, max_surface_error,
            max_iterations if method is MeshingMethod.GMSH else min(max_iterations, 3),
            progress, notes)

    quality = mesh_quality(mesh)
    if not quality.acceptable:
        message = (f"{quality.problem()} remain after repair (edge length {used_h * 1e3:.2f} "
                   f"mm)")
        if not allow_slivers:
            raise InvalidMeshError(
                f"{message}; they make the FEM stiff and slow. Try another size (--edge-length "
                f"or --target-vertices), smooth the surface, or keep them with --allow-slivers "
                f"(library: allow_slivers=True)")
        warnings.warn(f"{message}; kept (allow_slivers)", MeshQualityWarning, stacklevel=2)
    progress("measuring the surface deviation")
    deviation = surface_deviation(vertices, faces, mesh)
    if deviation.relative > max_surface_error:
        raise InvalidMeshError(
            f"the tet mesh's surface deviates up to {deviation.hausdorff * 1e3:.2f} mm from the "
            f"input ({deviation.relative * 100:.2f} % of the object's {size * 1e3:.1f} mm, over "
            f"the {max_surface_error * 100:g} % tolerance): parts thinner than the "
            f"{used_h * 1e3:.2f} mm edge length (ears, handles) are lost. Ask for more vertices "
            f"(--target-vertices) or a smaller --edge-length, or accept it with "
            f"--max-surface-error {math.ceil(deviation.relative * 1000) / 1000:g} (library: "
            f"max_surface_error=...)")
    if target is not None and edge_length is None:
        off = mesh.vertex_count / target - 1.0
        if abs(off) > TARGET_TOLERANCE:
            tries = ", ".join(f"{a * 1e3:.2f} mm -> {n}" for a, n in attempts)
            warnings.warn(
                f"asked for {target} vertices, obtained {mesh.vertex_count} ({off * 100:+.0f} "
                f"%), the closest of {len(attempts)} tries (edge length -> vertices: {tries}): "
                f"{_why_off_target(mesh, target, max_surface_error * size / 4)}",
                MeshQualityWarning, stacklevel=2)
    return MeshingReport(
        mesh=mesh, method=method, edge_length=used_h,
        target_vertices=target if edge_length is None else None, attempts=tuple(attempts),
        input_faces=len(faces), mesher_faces=mesher_faces, deviation=deviation,
        quality=quality, notes=tuple(notes), reproducible=method is not MeshingMethod.FTETWILD,
        elapsed_s=time.perf_counter() - start)


def tetrahedralize_surface(vertices: ArrayLike, faces: ArrayLike, *,
                           target_vertices: int | None = None, edge_length: float | None = None,
                           method: MeshingMethod | str = "auto", **options) -> TetMesh:
    """The tet mesh of :func:`mesh_surface` (same arguments), without the report."""
    return mesh_surface(vertices, faces, target_vertices=target_vertices,
                        edge_length=edge_length, method=method, **options).mesh


def _check_method(method: MeshingMethod | str) -> MeshingMethod:
    try:
        return MeshingMethod(method)
    except ValueError:
        raise InvalidInputError(f"method must be one of "
                                f"{', '.join(repr(m.value) for m in MeshingMethod)}, got "
                                f"{method!r}") from None


def _check_size_options(target_vertices: int | None, edge_length: float | None) -> int | None:
    if target_vertices is not None and edge_length is not None:
        raise InvalidInputError("give target_vertices or edge_length, not both")
    if edge_length is not None:
        if not (np.isfinite(edge_length) and edge_length > 0):
            raise InvalidInputError(f"edge_length must be > 0 m, got {edge_length}")
        return None
    if target_vertices is None:
        return DEFAULT_TARGET_VERTICES
    if not (isinstance(target_vertices, int | np.integer)
            and target_vertices >= MIN_TARGET_VERTICES):
        raise InvalidInputError(f"target_vertices must be an integer >= {MIN_TARGET_VERTICES}, "
                                f"got {target_vertices!r}")
    return int(target_vertices)


def _search(method: MeshingMethod, vertices: NDArray, faces: NDArray, h: float,
            target: int | None, size: float, max_surface_error: float, iterations: int,
            progress: Progress, notes: list[str]) -> tuple[list, TetMesh, float, int]:
    """Mesh at ``h``; with a target, correct ``h`` until the count is close.

    Every mesh gets its boundary slivers peeled (:func:`_repair_slivers`). A mesh that still has
    bad tets is not accepted as the answer while tries are left: the next try moves ``h`` by
    3 %, which moves the bad tets. Returns the tries, the chosen mesh (acceptable ones first,
    then the closest count), its edge length and the triangle count handed to the mesher.
    """
    envelope = max_surface_error * size / 4
    attempts: list[tuple[float, int]] = []
    best = None
    tries = iterations if target is not None else max(1, min(iterations, 3))
    for index in range(tries):
        label = f"try {index + 1}/{tries}, " if tries > 1 else ""
        progress(f"{method.value}: {label}edge length {h * 1e3:.2f} mm")
        if method is MeshingMethod.GMSH:
            mesh, mesher_faces = _gmsh_mesh(vertices, faces, h, envelope, notes)
        else:
            surface = _remesh(vertices, faces, h, envelope) if _pymeshlab() else (vertices, faces)
            surface = check_surface(*surface, source="remeshed surface")
            mesh = _ftetwild_mesh(*surface, h, min(h / 8, envelope))
            mesher_faces = len(surface[1])
        mesh, peeled = _repair_slivers(mesh)
        acceptable = not bad_tets(mesh.rest_positions, mesh.tets).any()
        attempts.append((h, mesh.vertex_count))
        error = 0.0 if target is None else mesh.vertex_count / target - 1.0
        rank = (not acceptable, abs(error))
        if best is None or rank < best[0]:
            best = (rank, mesh, h, mesher_faces, peeled)
        if abs(error) <= SEARCH_TOLERANCE:
            if acceptable:
                break
            h *= 0.97
        elif len(attempts) >= 2 and abs(attempts[-1][1] / attempts[-2][1] - 1) < 0.02:
            break  # the count no longer follows h (the envelope holds the surface)
        else:
            assert target is not None   # without a target the error is 0: stopped above
            h = _next_edge_length(attempts, target)
    assert best is not None
    _, mesh, h, mesher_faces, peeled = best
    if peeled:
        notes.append(peeled)
    return attempts, mesh, h, mesher_faces


def _next_edge_length(attempts: list[tuple[float, int]], target: int) -> float:
    """Solve ``N(h) = target`` on a power law ``N ~ h^p`` through the last two tries
    (``p = -3`` for one try: a volume mesh; ``p`` is clamped to [-3.5, -1.5], the boundary-heavy
    meshes of thin objects being nearer -2)."""
    h, n = attempts[-1]
    exponent = -3.0
    if len(attempts) >= 2:
        h0, n0 = attempts[-2]
        if h0 != h and n0 != n and n0 > 0:
            exponent = float(np.clip(math.log(n / n0) / math.log(h / h0), -3.5, -1.5))
    return h * (target / n) ** (1.0 / exponent)


def _why_off_target(mesh: TetMesh, target: int, envelope: float) -> str:
    surface = len(mesh.surface_vertex_ids) / mesh.vertex_count
    if mesh.vertex_count > target and surface > 0.6:
        return (f"{surface * 100:.0f} % of the vertices are on the surface: a coarser surface "
                f"would move more than {envelope * 1e3:.3g} mm (a quarter of the surface "
                f"tolerance) and lose the shape; raise --max-surface-error to allow it")
    return ("the count does not follow the edge length smoothly on this surface; pass "
            "--edge-length to set the size directly")


# --------------------------------------------------------------------------------------------
# Surface preparation (pymeshlab)
# --------------------------------------------------------------------------------------------

@functools.cache
def _pymeshlab():
    try:
        import pymeshlab
    except ImportError:
        return None
    return pymeshlab


def _mesh_set(vertices: NDArray, faces: NDArray):
    pymeshlab = _pymeshlab()
    mesh_set = pymeshlab.MeshSet()
    mesh_set.add_mesh(pymeshlab.Mesh(vertex_matrix=np.ascontiguousarray(vertices, np.float64),
                                     face_matrix=np.ascontiguousarray(faces, np.int32)))
    return mesh_set


def _current(mesh_set) -> tuple[NDArray, NDArray]:
    mesh = mesh_set.current_mesh()
    return (np.asarray(mesh.vertex_matrix(), dtype=float),
            np.asarray(mesh.face_matrix(), dtype=np.int64))


def _decimate(vertices: NDArray, faces: NDArray, h: float) -> tuple[NDArray, NDArray, str]:
    """Quadric edge collapse to edges of about ``DECIMATION_EDGE_FRACTION * h`` (no-op when the
    surface is already that coarse)."""
    corners = vertices[faces]
    area = float(0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0],
                                               corners[:, 2] - corners[:, 0]), axis=1).sum())
    edge = DECIMATION_EDGE_FRACTION * h
    wanted = max(2000, int(area / (math.sqrt(3) / 4 * edge * edge)))
    if len(faces) <= 1.5 * wanted:
        return vertices, faces, ""
    mesh_set = _mesh_set(vertices, faces)
    mesh_set.meshing_decimation_quadric_edge_collapse(
        targetfacenum=wanted, preservenormal=True, preservetopology=True, qualitythr=0.3,
        optimalplacement=True, autoclean=True)
    new_vertices, new_faces = _current(mesh_set)
    try:
        new_vertices, new_faces = check_surface(new_vertices, new_faces, source="decimation")
    except InvalidMeshError:
        return vertices, faces, (f"decimation to {wanted} triangles broke the surface; meshed "
                                 f"all {len(faces)} input triangles")
    return new_vertices, new_faces, (f"decimated {len(faces)} -> {len(new_faces)} triangles "
                                     f"(quadric edge collapse, edges ~{edge * 1e3:.2f} mm)")


def _remesh(vertices: NDArray, faces: NDArray, h: float, envelope: float
            ) -> tuple[NDArray, NDArray]:
    """Isotropic remeshing at edge length ``h`` (split, collapse, flip, smooth, reproject).

    No operation may move the surface more than ``envelope`` [m]: without that bound a
    collapse at 9 mm folds the bunny's 10 mm thick ears away (38 mm lost).
    """
    pymeshlab = _pymeshlab()
    mesh_set = _mesh_set(vertices, faces)
    mesh_set.meshing_isotropic_explicit_remeshing(
        targetlen=pymeshlab.PureValue(h), iterations=6, featuredeg=60.0, adaptive=False,
        checksurfdist=True, maxsurfdist=pymeshlab.PureValue(envelope), reprojectflag=True)
    return _current(mesh_set)


def _close_holes(vertices: NDArray, faces: NDArray, max_edges: int) -> tuple[NDArray, NDArray,
                                                                               str]:
    from softgrasp.geometry.surface import boundary_edge_count

    if _pymeshlab() is None:
        raise InvalidInputError(f"close_holes needs pymeshlab: {SCAN_EXTRA_HINT}")
    if max_edges < 3:
        raise InvalidInputError(f"close_holes must be >= 3 boundary edges, got {max_edges}")
    before = boundary_edge_count(faces)
    mesh_set = _mesh_set(vertices, faces)
    mesh_set.meshing_remove_duplicate_vertices()
    mesh_set.meshing_close_holes(maxholesize=int(max_edges), selfintersection=False)
    mesh_set.meshing_remove_unreferenced_vertices()
    new_vertices, new_faces = _current(mesh_set)
    after = boundary_edge_count(new_faces)
    return new_vertices, new_faces, (f"closed holes of up to {max_edges} edges: {before} -> "
                                     f"{after} boundary edges")


# --------------------------------------------------------------------------------------------
# gmsh
# --------------------------------------------------------------------------------------------

def _gmsh_mesh(vertices: NDArray, faces: NDArray, h: float, envelope: float,
               notes: list[str]) -> tuple[TetMesh, int]:
    """Remesh the surface at ``h`` within ``envelope`` [m] (pymeshlab), then fill it with gmsh
    keeping that boundary.

    Without pymeshlab, gmsh reparametrizes and remeshes the surface itself (and, where it cannot,
    keeps the input triangles as the boundary).
    """
    if _pymeshlab() is not None:
        surface_vertices, surface_faces = _remesh(vertices, faces, h, envelope)
        surface_vertices, surface_faces = check_surface(surface_vertices, surface_faces,
                                                        source="remeshed surface")
        return _gmsh_fill(surface_vertices, surface_faces, h, reparametrize=False), \
            len(surface_faces)
    note = ("pymeshlab is missing: gmsh remeshed the surface itself, which can lose thin parts "
            f"({SCAN_EXTRA_HINT})")
    if note not in notes:
        notes.append(note)
    errors = []
    for reparametrize in (True, False):
        try:
            return _gmsh_fill(vertices, faces, h, reparametrize=reparametrize), len(faces)
        except InvalidMeshError as error:
            errors.append(str(error))
    raise InvalidMeshError(f"gmsh could not tetrahedralize the surface ({'; '.join(errors)}); "
                           f"clean the surface (no self-intersections) or use fTetWild "
                           f"(--method ftetwild, {SCAN_EXTRA_HINT})")


def _gmsh_fill(vertices: NDArray, faces: NDArray, h: float, *, reparametrize: bool) -> TetMesh:
    """gmsh's Delaunay fill of a closed surface at size ``h``, then its and Netgen's optimisers.

    With ``reparametrize`` gmsh classifies the triangles into patches and remeshes them at ``h``;
    without, the given triangles are the boundary.
    """
    from softgrasp.geometry._gmsh import gmsh_session, tet_arrays, uniform_size

    try:
        with gmsh_session("surface") as gmsh:
            surface = gmsh.model.addDiscreteEntity(2)
            gmsh.model.mesh.addNodes(2, surface, np.arange(1, len(vertices) + 1),
                                     np.asarray(vertices, float).ravel())
            gmsh.model.mesh.addElementsByType(surface, 2, [], (np.asarray(faces) + 1).ravel())
            if reparametrize:
                gmsh.model.mesh.classifySurfaces(math.radians(40), True, True, math.pi)
                gmsh.model.mesh.createGeometry()
            patches = [tag for _, tag in gmsh.model.getEntities(2)]
            loop = gmsh.model.geo.addSurfaceLoop(patches)
            gmsh.model.geo.addVolume([loop])
            gmsh.model.geo.synchronize()
            uniform_size(gmsh, h)
            gmsh.option.setNumber("Mesh.Optimize", 1)
            gmsh.option.setNumber("Mesh.OptimizeNetgen", 1)
            gmsh.model.mesh.generate(3)
            positions, tets = tet_arrays(gmsh)
    except InvalidMeshError:
        raise
    except Exception as error:  # gmsh raises a bare Exception carrying its log line
        raise InvalidMeshError(f"gmsh failed at edge length {h * 1e3:.2f} mm: {error}") from error
    if len(tets) == 0:
        raise InvalidMeshError("gmsh produced no tets; check that the surface is closed")
    return TetMesh.from_unoriented(positions, tets, drop_unused=True)


# --------------------------------------------------------------------------------------------
# fTetWild
# --------------------------------------------------------------------------------------------

def ftetwild_available() -> bool:
    """Whether fTetWild (the ``pytetwild`` wheel, extra ``softgrasp[scan]``) can be used."""
    return _load_ftetwild() is not None


@functools.cache
def _load_ftetwild():
    """The compiled fTetWild wrapper of ``pytetwild``, or None when it is not installed.

    ``import pytetwild`` also imports pyvista (and VTK, ~100 MB) for its mesh accessors; the
    compiled module needs neither, so it is loaded on its own when pyvista is missing.
    """
    import importlib.machinery
    import importlib.util

    try:
        from pytetwild import PyfTetWildWrapper
        return PyfTetWildWrapper
    except ImportError:
        pass
    spec = importlib.util.find_spec("pytetwild")
    if spec is None or not spec.submodule_search_locations:
        return None
    for folder in spec.submodule_search_locations:
        for suffix in importlib.machinery.EXTENSION_SUFFIXES:
            candidate = Path(folder) / f"PyfTetWildWrapper{suffix}"
            if candidate.is_file():
                # Registered under its package name, so a later ``import pytetwild`` (with
                # pyvista) reuses it instead of loading the extension twice.
                name = "pytetwild.PyfTetWildWrapper"
                loader = importlib.machinery.ExtensionFileLoader(name, str(candidate))
                module_spec = importlib.util.spec_from_file_location(name, candidate,
                                                                     loader=loader)
                if module_spec is None:
                    return None
                module = importlib.util.module_from_spec(module_spec)
                loader.exec_module(module)
                sys.modules[name] = module
                return module
    return None


def sweep_stale_scratch(folder: str | os.PathLike | None = None, *,
                        max_age_s: float = STALE_SCRATCH_AGE_S) -> int:
    """Delete ``softgrasp-ftetwild-*`` folders older than ``max_age_s`` in ``folder`` (the temp
    folder by default): what killed runs left. Returns how many were deleted."""
    root = Path(folder or tempfile.gettempdir())
    removed = 0
    now = time.time()
    for path in root.glob(f"{SCRATCH_PREFIX}*"):
        try:
            if path.is_dir() and now - path.stat().st_mtime > max_age_s:
                shutil.rmtree(path, ignore_errors=True)
                removed += 1
        except OSError:
            continue  # someone else's, or gone meanwhile
    return removed


def _ftetwild_mesh(vertices: NDArray, faces: NDArray, h: float, envelope: float) -> TetMesh:
    """fTetWild at ideal edge length ``h`` [m] and envelope ``envelope`` [m]."""
    wrapper = _load_ftetwild()
    diagonal = float(np.linalg.norm(np.ptp(vertices, axis=0)))
    sweep_stale_scratch()
    # fTetWild writes a debug file "__tracked_surface.stl" into the working directory: run it in
    # a scratch folder (chdir is process-wide, hence the lock), removed whatever happens.
    with _FTETWILD_LOCK:
        scratch = tempfile.mkdtemp(prefix=SCRATCH_PREFIX)
        previous = os.getcwd()
        try:
            os.chdir(scratch)
            positions, tets = wrapper.tetrahedralize_mesh(
                np.ascontiguousarray(vertices, dtype=np.float64),
                np.ascontiguousarray(faces, dtype=np.uint32),
                True, False,                       # optimize, skip_simplify
                h / diagonal, 0.0,                 # edge length / bbox diagonal, absolute unused
                envelope / diagonal, 10.0, False,  # envelope / diagonal, stop energy, coarsen
                1, 80, 6, True, False, False,      # threads, iterations, log, quiet, vtk, filter
                np.zeros((0, 3)), np.zeros((0, 4), dtype=np.int32), np.zeros(0))
        except RuntimeError as error:
            raise InvalidMeshError(f"fTetWild failed: {error}") from error
        finally:
            os.chdir(previous)
            shutil.rmtree(scratch, ignore_errors=True)
    if len(tets) == 0:
        raise InvalidMeshError("fTetWild produced no tets; check that the surface is closed")
    return TetMesh.from_unoriented(np.asarray(positions, float), np.asarray(tets, np.int64))


# --------------------------------------------------------------------------------------------
# Checks and repair
# --------------------------------------------------------------------------------------------

def surface_deviation(vertices: ArrayLike, faces: ArrayLike, mesh: TetMesh) -> SurfaceDeviation:
    """Two-sided, vertex-sampled Hausdorff distance between a surface and a tet mesh's boundary.

    Args:
        vertices: Input surface positions [m], shape (v, 3).
        faces: Its triangles, shape (f, 3).
        mesh: The tet mesh.
    """
    import trimesh

    vertices = np.asarray(vertices, dtype=float)
    faces = np.asarray(faces, dtype=np.int64)
    tet_vertices, tet_faces = boundary_surface(mesh)
    source = trimesh.Trimesh(vertices, faces, process=False)
    _, to_input, _ = trimesh.proximity.closest_point(source, tet_vertices)
    stride = max(1, len(vertices) // DEVIATION_SAMPLES)
    boundary = trimesh.Trimesh(tet_vertices, tet_faces, process=False)
    _, from_input, _ = trimesh.proximity.closest_point(boundary, vertices[::stride])
    return SurfaceDeviation(to_input=float(np.max(to_input)), from_input=float(np.max(from_input)),
                            size=float(np.ptp(vertices, axis=0).max()))


def _repair_slivers(mesh: TetMesh, *, rounds: int = 3) -> tuple[TetMesh, str]:
    """Peel bad tets off the boundary where that keeps the boundary a closed manifold.

    A flat tet lying on the surface (all four corners on it) has two or three faces on the
    boundary; removing it swaps those faces for its inner ones and moves the surface by the tet's
    (tiny) thickness. Interior slivers are the optimisers' job and are left alone.
    """
    peeled = 0
    for _ in range(rounds):
        bad = np.flatnonzero(bad_tets(mesh.rest_positions, mesh.tets))
        if bad.size == 0:
            break
        keys = np.sort(mesh.tets[:, [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]]], axis=2)
        flat = keys.reshape(-1, 3)
        _, inverse, counts = np.unique(flat, axis=0, return_inverse=True, return_counts=True)
        on_boundary = (counts[inverse.ravel()] == 1).reshape(-1, 4)
        removable = bad[on_boundary[bad].sum(axis=1) >= 2]
        if removable.size == 0:
            break
        keep = np.ones(mesh.tet_count, dtype=bool)
        keep[removable] = False
        try:
            candidate = TetMesh.from_unoriented(mesh.rest_positions, mesh.tets[keep],
                                                drop_unused=True)
            check_surface(*boundary_surface(candidate), source="peeled mesh")
        except InvalidMeshError:
            break
        peeled += int(removable.size)
        mesh = candidate
    note = f"peeled {peeled} flat boundary tets (slivers)" if peeled else ""
    return mesh, note


# --------------------------------------------------------------------------------------------
# Point clouds
# --------------------------------------------------------------------------------------------

def thin_point_cloud(points: ArrayLike, normals: ArrayLike | None = None, *,
                     max_points: int = MAX_RECONSTRUCTION_POINTS
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """Keep one point per voxel of a grid sized so that about ``max_points`` remain.

    Deterministic: in each occupied voxel the point nearest its centre is kept, in input order.

    Args:
        points: Positions [m], shape (p, 3).
        normals: Their normals, shape (p, 3), or None.
        max_points: Wanted upper bound on the count (clouds at or below it are returned as is).
    """
    points = np.asarray(points, dtype=float)
    if len(points) <= max_points:
        return points, None if normals is None else np.asarray(normals, dtype=float)
    lower = points.min(axis=0)
    extent = np.ptp(points, axis=0)
    area = 2 * (extent[0] * extent[1] + extent[1] * extent[2] + extent[0] * extent[2])
    cell = math.sqrt(area / max_points)   # a scan is a surface: points ~ area / cell^2
    keep = np.arange(len(points))
    for _ in range(8):
        cells = np.floor((points - lower) / cell).astype(np.int64)
        centres = lower + (cells + 0.5) * cell
        distance = np.linalg.norm(points - centres, axis=1)
        order = np.lexsort((distance, cells[:, 2], cells[:, 1], cells[:, 0]))
        first = np.ones(len(order), dtype=bool)
        first[1:] = (np.diff(cells[order], axis=0) != 0).any(axis=1)
        keep = np.sort(order[first])
        if len(keep) <= max_points:
            break
        cell *= math.sqrt(len(keep) / max_points)
    thinned = points[keep]
    return thinned, None if normals is None else np.asarray(normals, dtype=float)[keep]


def reconstruct_point_cloud(points: ArrayLike, *, normals: ArrayLike | None = None,
                            method: str = "poisson", depth: int = 8,
                            max_points: int = MAX_RECONSTRUCTION_POINTS
                            ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Reconstruct a closed surface from a point cloud with pymeshlab (extra ``[scan]``).

    Args:
        points: Points [m], shape (p, 3), p >= :data:`MIN_POINT_CLOUD_POINTS`.
        normals: Outward normals, shape (p, 3); estimated from 10 neighbours when None
            (oriented consistently by pymeshlab; check the result's volume sign).
        method: ``"poisson"`` (screened Poisson, watertight by construction) or
            ``"ball_pivoting"`` (interpolates the points; may leave holes on sparse scans).
        depth: Octree depth of the Poisson solve (8 resolves about 1/256 of the size).
        max_points: Denser clouds are thinned first (:func:`thin_point_cloud`).

    Returns:
        vertices (v, 3) [m] and outward faces (f, 3), checked by :func:`check_surface`.

    Raises:
        InvalidInputError: too few points, bad shapes, unknown method, pymeshlab missing.
        InvalidMeshError: the reconstruction is not watertight (try ``method="poisson"``).
    """
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3:
        raise InvalidInputError(f"points must have shape (p, 3), got {points.shape}")
    if len(points) < MIN_POINT_CLOUD_POINTS:
        raise InvalidInputError(f"a point cloud needs at least {MIN_POINT_CLOUD_POINTS} points "
                                f"for surface reconstruction, got {len(points)}; scan more views")
    if method not in ("poisson", "ball_pivoting"):
        raise InvalidInputError(f"method must be 'poisson' or 'ball_pivoting', got {method!r}")
    pymeshlab = _pymeshlab()
    if pymeshlab is None:
        raise InvalidInputError(f"point-cloud reconstruction needs pymeshlab: {SCAN_EXTRA_HINT}")
    if normals is not None:
        normals = np.asarray(normals, dtype=float)
        if normals.shape != points.shape:
            raise InvalidInputError(f"normals must have the shape of points {points.shape}, got "
                                    f"{normals.shape}")
        lengths = np.linalg.norm(normals, axis=1, keepdims=True)
        normals = normals / np.where(lengths > 0, lengths, 1.0)
    points, normals = thin_point_cloud(points, normals, max_points=max_points)
    # pymeshlab's filters work in absolute units; rescale to a unit box for robust defaults.
    center = (points.max(axis=0) + points.min(axis=0)) / 2
    size = float(np.ptp(points, axis=0).max())
    unit = (points - center) / size
    mesh_set = pymeshlab.MeshSet()
    if normals is None:
        mesh_set.add_mesh(pymeshlab.Mesh(vertex_matrix=unit))
        mesh_set.compute_normal_for_point_clouds(k=10, smoothiter=0)
    else:
        mesh_set.add_mesh(pymeshlab.Mesh(vertex_matrix=unit, v_normals_matrix=normals))
    if method == "poisson":
        mesh_set.generate_surface_reconstruction_screened_poisson(depth=depth, preclean=True,
                                                                  threads=1)
    else:
        mesh_set.generate_surface_reconstruction_ball_pivoting()
    mesh_set.meshing_remove_unreferenced_vertices()
    result = mesh_set.current_mesh()
    vertices = np.asarray(result.vertex_matrix(), dtype=float) * size + center
    faces = np.asarray(result.face_matrix(), dtype=np.int64)
    if len(faces) == 0:
        raise InvalidMeshError("surface reconstruction produced no faces; check the point "
                               "cloud's normals or use method='poisson'")
    vertices, faces = largest_component(vertices, faces)
    try:
        return check_surface(vertices, faces, source=f"{method} reconstruction")
    except InvalidMeshError as error:
        if method != "ball_pivoting":
            raise
        raise InvalidMeshError(f"{error}. Ball pivoting interpolates the points and leaves holes "
                               f"where the scan is sparse: use method='poisson' (command line: "
                               f"--reconstruction poisson)") from error

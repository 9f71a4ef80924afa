"""Mesh files: tet meshes in, tet meshes out; surfaces and point clouds tetrahedralized.

Tet meshes (:func:`read_tet_mesh`, :func:`write_tet_mesh`):

========================  =====================  ============================================
suffix                    format                 through
========================  =====================  ============================================
``.msh``                  gmsh 4.1 (reads 2.2)   meshio
``.vtk`` / ``.vtu``       VTK legacy / XML       meshio
``.mesh``                 Medit (fTetWild out)   meshio
``.node`` / ``.ele``      TetGen (a file pair)   meshio
``.tet``                  DefGraspSim / Isaac    this module (``v x y z`` and ``t a b c d``
                          Gym text               lines, 0-based ids, ``#`` comment lines)
========================  =====================  ============================================

Surfaces (``.obj``, ``.stl``, ``.ply``, ``.off``; :func:`read_surface_mesh`) are checked for
watertightness and tetrahedralized by :func:`tetrahedralize_surface`, with fTetWild (the
``pytetwild`` wheel, optional extra ``softgrasp[scan]``) or else gmsh's volume mesher on the
reclassified surface. Point clouds (``.ply`` without faces, ``.pcd``, ``.xyz``;
:func:`read_point_cloud`) are turned into a surface by :func:`reconstruct_point_cloud` (screened
Poisson or ball pivoting with pymeshlab, optional extra ``softgrasp[scan]``).

Every writer is atomic: a temporary file in the target folder, then ``os.replace``. meshio,
trimesh and gmsh are imported inside the functions.
"""

from __future__ import annotations

import functools
import math
import os
import sys
import tempfile
import threading
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from softgrasp._files import atomic_path
from softgrasp.errors import InvalidInputError, InvalidMeshError, MeshQualityWarning
from softgrasp.geometry.mesh import TetMesh, check_solid

TET_MESH_SUFFIXES = {".msh": "gmsh", ".vtk": "vtk", ".vtu": "vtu", ".mesh": "medit",
                     ".node": "tetgen", ".ele": "tetgen", ".tet": "tet"}
"""Tet-mesh suffix -> format name."""

SURFACE_SUFFIXES = (".obj", ".stl", ".ply", ".off")
POINT_CLOUD_SUFFIXES = (".ply", ".pcd", ".xyz")

UNIT_MAX_EXTENT = 1.0
"""A mesh whose bounding box is larger than this [m] along any axis is probably in millimetres."""
UNIT_MIN_EXTENT = 0.005
"""A mesh whose bounding box is smaller than this [m] along every axis is probably in metres
read as millimetres or in some other unit."""

SLIVER_DIHEDRAL_DEG = 5.0
"""Quality threshold: tets with a dihedral angle below this [deg] count as slivers."""
MIN_RADIUS_RATIO = 0.1
"""Quality threshold: tets with a radius ratio (3 r_in / r_circ, 1 for a regular tet) below this
count as poor."""

MIN_POINT_CLOUD_POINTS = 100
"""Fewer points than this cannot be reconstructed into a meaningful surface."""

SCAN_EXTRA_HINT = "pip install softgrasp[scan]"

_FTETWILD_LOCK = threading.Lock()


# --------------------------------------------------------------------------------------------
# Quality
# --------------------------------------------------------------------------------------------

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


def tet_dihedral_angles(positions: ArrayLike, tets: ArrayLike) -> NDArray[np.float64]:
    """The six dihedral angles of each tet [rad], shape (tet_count, 6)."""
    corners = np.asarray(positions, dtype=float)[np.asarray(tets)]
    faces = np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]])
    a, b, c = (corners[:, faces[:, k]] for k in range(3))            # (m, 4, 3) each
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
            f"{source}: {quality.sliver_count} sliver tets (dihedral < {SLIVER_DIHEDRAL_DEG:g} "
            f"deg, min {quality.min_dihedral_deg:.2f}) and {quality.poor_count} poor tets (radius "
            f"ratio < {MIN_RADIUS_RATIO:g}, min {quality.min_radius_ratio:.3f}); the FEM may be "
            f"stiff or slow there. Remesh with a smaller edge length or smooth the surface first",
            MeshQualityWarning, stacklevel=stacklevel + 1)
    return quality


def check_units(positions: ArrayLike, *, source: str = "mesh", stacklevel: int = 2) -> None:
    """Warn (:class:`MeshQualityWarning`) when the size suggests a unit mistake.

    Objects graspable by an 80 mm gripper are centimetres to decimetres across. A bounding box
    larger than :data:`UNIT_MAX_EXTENT` along any axis suggests millimetres read as metres
    (fix: ``scale=0.001``, ``--scale 0.001`` on the command line); one smaller than
    :data:`UNIT_MIN_EXTENT` along every axis suggests the opposite (``--scale 1000``).
    """
    extent = np.ptp(np.asarray(positions, dtype=float), axis=0)
    size = ", ".join(f"{e:.4g}" for e in extent)
    if extent.max() > UNIT_MAX_EXTENT:
        warnings.warn(
            f"{source}: bounding box is ({size}) m, larger than {UNIT_MAX_EXTENT:g} m: is it in "
            f"millimetres? Pass scale=0.001 (command line: --scale 0.001) to read it in metres",
            MeshQualityWarning, stacklevel=stacklevel + 1)
    elif extent.max() < UNIT_MIN_EXTENT:
        warnings.warn(
            f"{source}: bounding box is ({size}) m, smaller than {UNIT_MIN_EXTENT * 1e3:g} mm: is "
            f"it in another unit? Pass e.g. scale=1000 (command line: --scale 1000) if it was "
            f"metres written as kilometres, or check the exporter's units",
            MeshQualityWarning, stacklevel=stacklevel + 1)


def _check_scale(scale: float) -> float:
    if not (np.isfinite(scale) and scale > 0):
        raise InvalidInputError(f"scale must be a finite number > 0, got {scale}")
    return float(scale)


def _suffix(path: Path) -> str:
    return path.suffix.lower()


def _check_exists(path: Path) -> None:
    if path.is_dir():
        raise InvalidInputError(f"{path}: is a folder, not a mesh file")
    if not path.is_file():
        raise InvalidInputError(f"{path}: no such file")
    try:
        with open(path, "rb"):
            pass
    except OSError as error:
        raise InvalidInputError(f"{path}: cannot be read ({error.strerror or error})") \
            from error


def _opened(path: Path):
    """``path`` opened as text (undecodable bytes replaced: the parser reports the line)."""
    try:
        return open(path, encoding="utf-8", errors="replace")
    except OSError as error:
        raise InvalidInputError(f"{path}: cannot be read ({error.strerror or error})") \
            from error


# --------------------------------------------------------------------------------------------
# Tet meshes
# --------------------------------------------------------------------------------------------

def read_tet_mesh(path: str | os.PathLike, *, scale: float = 1.0,
                  allow_disconnected: bool = False) -> TetMesh:
    """Read a tetrahedral mesh (see the module table for the formats).

    Only linear tets are used: surface triangles and other cells in the file are ignored,
    vertices no tet uses are dropped, and tets are re-oriented positively. The tets must form
    one solid body without overlaps (:func:`~softgrasp.geometry.mesh.check_solid`).

    Args:
        path: File to read; the suffix picks the format.
        scale: Factor applied to the coordinates (0.001 for a file in millimetres).
        allow_disconnected: Accept several separate bodies in the file.

    Raises:
        InvalidInputError: unknown suffix, missing or unreadable file, no tets in the file.
        InvalidMeshError: the tets do not form a valid mesh (degenerate, non-manifold,
            overlapping, or several bodies without ``allow_disconnected``); the message starts
            with the file name.

    Warns:
        MeshQualityWarning: the size suggests a unit mistake (see :func:`check_units`).
    """
    path = Path(path)
    scale = _check_scale(scale)
    suffix = _suffix(path)
    if suffix not in TET_MESH_SUFFIXES:
        hint = (" (a surface: tetrahedralize it with tetrahedralize_surface or "
                "`softgrasp mesh`)" if suffix in SURFACE_SUFFIXES + POINT_CLOUD_SUFFIXES else "")
        raise InvalidInputError(
            f"{path}: unknown tet-mesh suffix {suffix!r}{hint}; expected one of "
            f"{', '.join(sorted(TET_MESH_SUFFIXES))}")
    if suffix == ".tet":
        _check_exists(path)
        positions, tets = _read_tet_text(path)
    else:
        if suffix in (".node", ".ele"):
            for part in (path.with_suffix(".node"), path.with_suffix(".ele")):
                _check_exists(part)
        else:
            _check_exists(path)
        positions, tets = _read_meshio(path, TET_MESH_SUFFIXES[suffix])
    positions = positions * scale
    if not np.isfinite(positions).all():
        bad = int((~np.isfinite(positions)).any(axis=1).sum())
        raise InvalidMeshError(f"{path}: {bad} vertices have NaN or inf coordinates; fix the "
                               f"exporter or drop them")
    check_units(positions, source=str(path), stacklevel=2)
    try:
        mesh = TetMesh.from_unoriented(positions, tets, drop_unused=True)
        check_solid(mesh, allow_disconnected=allow_disconnected, source=str(path))
    except InvalidMeshError as error:
        message = str(error)
        raise InvalidMeshError(message if message.startswith(str(path)) else
                               f"{path}: {message}") from error
    return mesh


def _check_tetgen_headers(path: Path) -> None:
    """meshio 5.3.5's TetGen reader loops forever on a file without a header line (empty, or
    only blank and ``#`` lines): check both files of the pair first."""
    for part in (path.with_suffix(".node"), path.with_suffix(".ele")):
        with _opened(part) as handle:
            if not any(line.strip() and not line.lstrip().startswith("#") for line in handle):
                raise InvalidInputError(f"{part}: empty TetGen file (no header line); write the "
                                        f"mesh again")


def _read_meshio(path: Path, file_format: str) -> tuple[NDArray, NDArray]:
    import meshio

    if path.stat().st_size == 0:
        raise InvalidInputError(f"{path}: empty file; write the mesh again")
    if file_format == "tetgen":
        _check_tetgen_headers(path)
    import contextlib
    import io

    reader = {"gmsh": meshio.gmsh, "vtk": meshio.vtk, "vtu": meshio.vtu, "medit": meshio.medit,
              "tetgen": meshio.tetgen}[file_format]
    chatter = io.StringIO()  # meshio prints its notices; they go into the message instead
    try:
        # the format's own reader raises; meshio.read would print and call sys.exit(1)
        with contextlib.redirect_stdout(chatter), contextlib.redirect_stderr(chatter):
            data = reader.read(str(path))
    except (Exception, SystemExit) as error:  # noqa: BLE001 - meshio's parsers raise anything
        reason = (error.strerror if isinstance(error, OSError) and error.strerror else
                  str(error) if not isinstance(error, SystemExit) else "malformed file")
        said = " ".join(chatter.getvalue().split())
        reason = reason or said or "no details"
        raise InvalidInputError(f"{path}: cannot read as {file_format} "
                                f"({type(error).__name__}: {reason[:200]}); check the file is "
                                f"a complete {file_format} tet mesh") from error
    blocks = [block.data for block in data.cells if block.type == "tetra"]
    if not blocks:
        types = sorted({block.type for block in data.cells}) or ["none"]
        higher = " (quadratic tets: export linear ones)" if "tetra10" in types else ""
        raise InvalidInputError(
            f"{path}: no linear tetrahedra in the file (cell types: {', '.join(types)}){higher}; "
            f"a surface mesh must be tetrahedralized first (`softgrasp mesh`)")
    points = np.asarray(data.points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3:
        raise InvalidInputError(f"{path}: expected 3D points, got shape {points.shape}")
    return points, np.concatenate(blocks).astype(np.int64)


def _read_tet_text(path: Path) -> tuple[NDArray, NDArray]:
    positions: list[list[float]] = []
    tets: list[list[int]] = []
    with _opened(path) as handle:
        for number, line in enumerate(handle, start=1):
            fields = line.split()
            if not fields or fields[0].startswith("#"):
                continue
            kind = fields[0]
            try:
                if kind == "v" and len(fields) == 4:
                    positions.append([float(x) for x in fields[1:]])
                    continue
                if kind == "t" and len(fields) == 5:
                    tets.append([int(x) for x in fields[1:]])
                    continue
            except ValueError:
                pass
            raise InvalidInputError(
                f"{path}:{number}: expected 'v x y z' or 't a b c d' (0-based ids) or a "
                f"'#' comment, got {line.strip()[:60]!r}")
    if not positions or not tets:
        raise InvalidInputError(f"{path}: found {len(positions)} 'v' lines and {len(tets)} 't' "
                                f"lines; a .tet file needs both")
    tets_array = np.asarray(tets, dtype=np.int64)
    if tets_array.min() < 0 or tets_array.max() >= len(positions):
        one_based = tets_array.min() >= 1 and tets_array.max() == len(positions)
        hint = " (the ids look 1-based: .tet files are 0-based)" if one_based else ""
        raise InvalidInputError(
            f"{path}: tet vertex ids span [{tets_array.min()}, {tets_array.max()}] but there "
            f"are {len(positions)} vertices{hint}")
    return np.asarray(positions, dtype=float), tets_array


def write_tet_mesh(path: str | os.PathLike, mesh: TetMesh) -> None:
    """Write ``mesh`` atomically; the suffix picks the format (see the module table).

    A TetGen ``.node`` / ``.ele`` path writes both files of the pair. A ``.msh`` is gmsh 4.1
    ASCII.

    Raises:
        InvalidInputError: unknown suffix.
    """
    path = Path(path)
    suffix = _suffix(path)
    if suffix not in TET_MESH_SUFFIXES:
        raise InvalidInputError(
            f"{path}: unknown tet-mesh suffix {suffix!r}; expected one of "
            f"{', '.join(sorted(TET_MESH_SUFFIXES))}")
    if suffix == ".tet":
        with atomic_path(path) as temporary:
            _write_tet_text(temporary, mesh)
        return
    import meshio

    data = meshio.Mesh(np.asarray(mesh.rest_positions), [("tetra", np.asarray(mesh.tets))])
    if suffix in (".node", ".ele"):
        node, ele = path.with_suffix(".node"), path.with_suffix(".ele")
        with atomic_path(node) as temp_node:
            temp_ele = temp_node.with_suffix(".ele")
            try:
                meshio.write(temp_node, data, file_format="tetgen")
                os.replace(temp_ele, ele)
            finally:
                if temp_ele.exists():
                    temp_ele.unlink()
        return
    file_format = {"gmsh": "gmsh", "vtk": "vtk", "vtu": "vtu", "medit": "medit"}[
        TET_MESH_SUFFIXES[suffix]]
    options = {"binary": False} if file_format == "gmsh" else {}
    with atomic_path(path) as temporary, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # meshio notes the missing gmsh physical tags
        meshio.write(temporary, data, file_format=file_format, **options)


def _write_tet_text(path: Path, mesh: TetMesh) -> None:
    with open(path, "w", encoding="utf-8") as handle:
        handle.write("# Tetrahedral mesh generated by softgrasp (DefGraspSim .tet format)\n")
        handle.write(f"# {mesh.vertex_count} vertices, {mesh.tet_count} tetrahedra, "
                     f"0-based ids, metres\n")
        np.savetxt(handle, mesh.rest_positions, fmt="v %.17g %.17g %.17g")
        np.savetxt(handle, mesh.tets, fmt="t %d %d %d %d")


# --------------------------------------------------------------------------------------------
# Surfaces
# --------------------------------------------------------------------------------------------

def read_surface_mesh(path: str | os.PathLike, *, scale: float = 1.0
                      ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Read a closed triangle surface (``.obj``, ``.stl``, ``.ply``, ``.off``) with trimesh.

    Duplicate vertices are merged and the winding made outward; the surface must be watertight,
    manifold and enclose a positive volume (:func:`check_surface`).

    Args:
        path: File to read.
        scale: Factor applied to the coordinates (0.001 for a file in millimetres).

    Returns:
        vertices (v, 3) [m] and outward-oriented faces (f, 3) int64.

    Raises:
        InvalidInputError: unknown suffix, unreadable file, or a point cloud (no faces).
        InvalidMeshError: not watertight, non-manifold or zero volume.
    """
    import trimesh

    path = Path(path)
    scale = _check_scale(scale)
    suffix = _suffix(path)
    if suffix not in SURFACE_SUFFIXES:
        raise InvalidInputError(f"{path}: unknown surface suffix {suffix!r}; expected one of "
                                f"{', '.join(SURFACE_SUFFIXES)}")
    _check_exists(path)
    try:
        loaded = trimesh.load(path, force="mesh", process=True)
    except Exception as error:  # trimesh raises many types for corrupt files
        raise InvalidInputError(f"{path}: cannot read as a surface mesh: {error}") from error
    faces = np.asarray(getattr(loaded, "faces", np.zeros((0, 3))), dtype=np.int64)
    if len(faces) == 0:
        raise InvalidInputError(
            f"{path}: has no faces; if it is a point cloud, reconstruct a surface first "
            f"(reconstruct_point_cloud, or `softgrasp mesh` does it for .ply/.pcd/.xyz)")
    vertices = np.asarray(loaded.vertices, dtype=float) * scale
    check_units(vertices, source=str(path), stacklevel=2)
    return check_surface(vertices, faces, source=str(path))


def check_surface(vertices: ArrayLike, faces: ArrayLike, *, source: str = "surface"
                  ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Check that a triangle surface is closed and manifold; return it outward-oriented.

    Args:
        vertices: Positions [m], shape (v, 3).
        faces: Vertex ids, shape (f, 3).
        source: Name used in messages.

    Raises:
        InvalidMeshError: with the count of open or non-manifold edges, or zero volume, and how
            to repair it.
    """
    vertices = np.asarray(vertices, dtype=float)
    faces = np.asarray(faces, dtype=np.int64)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or faces.ndim != 2 or faces.shape[1] != 3:
        raise InvalidMeshError(f"{source}: expected vertices (v, 3) and faces (f, 3), got "
                               f"{vertices.shape} and {faces.shape}")
    if len(faces) < 4 or faces.min() < 0 or faces.max() >= len(vertices):
        raise InvalidMeshError(f"{source}: needs at least 4 faces with ids in [0, {len(vertices)})")
    directed = faces[:, [[0, 1], [1, 2], [2, 0]]].reshape(-1, 2)
    edges = np.sort(directed, axis=1)
    _, inverse, counts = np.unique(edges, axis=0, return_inverse=True, return_counts=True)
    repair = ("repair it first (MeshLab: Filters > Cleaning and Repairing; Blender: 3D-Print "
              "toolbox) or reconstruct it from points")
    if (counts == 1).any():
        raise InvalidMeshError(f"{source}: not watertight: {int((counts == 1).sum())} boundary "
                               f"edges (holes); {repair}")
    if (counts > 2).any():
        raise InvalidMeshError(f"{source}: non-manifold: {int((counts > 2).sum())} edges shared "
                               f"by more than two faces; {repair}")
    faces = _oriented_consistently(faces, inverse.ravel(), directed[:, 0] < directed[:, 1])
    corners = vertices[faces]
    signed = np.einsum("fd,fd->f", corners[:, 0], np.cross(corners[:, 1], corners[:, 2])) / 6
    labels = _face_components(faces, inverse.ravel())
    component_volumes = np.bincount(labels, weights=signed)
    faces = np.where((component_volumes[labels] < 0)[:, None], faces[:, ::-1], faces)
    volume = float(np.abs(component_volumes).sum())
    extent = float(np.ptp(vertices, axis=0).max())
    if not volume > 1e-9 * max(extent, 1e-12) ** 3:
        raise InvalidMeshError(f"{source}: encloses zero volume ({volume:.3e} m^3): a flat or "
                               f"self-cancelling surface cannot be tetrahedralized")
    return vertices, np.ascontiguousarray(faces)


def _face_graph(face_count: int, edge_ids: NDArray):
    """Sparse face adjacency (faces sharing an edge) of a closed manifold surface."""
    from scipy.sparse import coo_matrix

    owner = np.repeat(np.arange(face_count), 3)
    order = np.argsort(edge_ids, kind="stable")        # each edge id appears exactly twice
    first, second = owner[order[0::2]], owner[order[1::2]]
    return coo_matrix((np.ones(len(first)), (first, second)),
                      shape=(face_count, face_count)).tocsr()


def _face_components(faces: NDArray, edge_ids: NDArray) -> NDArray[np.int64]:
    from scipy.sparse.csgraph import connected_components

    graph = _face_graph(len(faces), edge_ids)
    return connected_components(graph, directed=False)[1].astype(np.int64)


def _oriented_consistently(faces: NDArray, edge_ids: NDArray, forward: NDArray) -> NDArray:
    """Flip faces so that neighbours traverse their shared edge in opposite directions."""
    from scipy.sparse.csgraph import breadth_first_order

    order = np.argsort(edge_ids, kind="stable")
    owner = np.repeat(np.arange(len(faces)), 3)
    a, b = owner[order[0::2]], owner[order[1::2]]
    same = forward[order[0::2]] == forward[order[1::2]]   # same direction: one must flip
    if not same.any():
        return faces
    graph = _face_graph(len(faces), edge_ids)
    relation = {}
    for f, g, flip in zip(a.tolist(), b.tolist(), same.tolist(), strict=True):
        relation[(f, g)] = relation[(g, f)] = flip
    flipped = np.zeros(len(faces), dtype=bool)
    seen = np.zeros(len(faces), dtype=bool)
    for root in range(len(faces)):
        if seen[root]:
            continue
        visit, parents = breadth_first_order(graph, root, directed=False)
        seen[visit] = True
        for face in visit[1:]:
            parent = parents[face]
            flipped[face] = flipped[parent] ^ relation[(int(parent), int(face))]
    return np.where(flipped[:, None], faces[:, ::-1], faces)


# --------------------------------------------------------------------------------------------
# Point clouds
# --------------------------------------------------------------------------------------------

def read_point_cloud(path: str | os.PathLike, *, scale: float = 1.0
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """Read a point cloud: ``.xyz`` (text, ``x y z [nx ny nz]``), ``.ply`` or ASCII ``.pcd``.

    Args:
        path: File to read.
        scale: Factor applied to the coordinates.

    Returns:
        points (p, 3) [m] and normals (p, 3) or None when the file has none.

    Raises:
        InvalidInputError: unknown suffix, unreadable file, binary ``.pcd``, non-finite points.
    """
    path = Path(path)
    scale = _check_scale(scale)
    suffix = _suffix(path)
    if suffix not in POINT_CLOUD_SUFFIXES:
        raise InvalidInputError(f"{path}: unknown point-cloud suffix {suffix!r}; expected one "
                                f"of {', '.join(POINT_CLOUD_SUFFIXES)}")
    _check_exists(path)
    try:
        points, normals = _read_points(path, suffix)
    except InvalidInputError:
        raise
    except (ValueError, IndexError, KeyError, AttributeError, TypeError) as error:
        raise InvalidInputError(f"{path}: cannot read as a {suffix} point cloud "
                                f"({type(error).__name__}: {error})") from error
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise InvalidInputError(f"{path}: expected points (p, 3) with p >= 1, got shape "
                                f"{points.shape}")
    if not np.isfinite(points).all():
        raise InvalidInputError(f"{path}: {int((~np.isfinite(points)).any(axis=1).sum())} "
                                f"points have NaN or inf coordinates; drop them first")
    points = points * scale
    check_units(points, source=str(path), stacklevel=2)
    return points, normals


def _read_points(path: Path, suffix: str) -> tuple[NDArray, NDArray | None]:
    normals = None
    if suffix == ".xyz":
        try:
            data = np.loadtxt(path, comments="#", ndmin=2)
        except ValueError as error:
            raise InvalidInputError(f"{path}: cannot read as 'x y z [nx ny nz]' text: "
                                    f"{error}") from error
        if data.shape[1] not in (3, 6):
            raise InvalidInputError(f"{path}: expected 3 or 6 columns, got {data.shape[1]}")
        points = data[:, :3]
        normals = data[:, 3:6] if data.shape[1] == 6 else None
    elif suffix == ".pcd":
        points, normals = _read_pcd_ascii(path)
    elif suffix == ".ply":
        import trimesh

        try:
            loaded = trimesh.load(path, process=False)
        except Exception as error:
            raise InvalidInputError(f"{path}: cannot read as .ply: {error}") from error
        points = np.asarray(loaded.vertices, dtype=float)
        # trimesh keeps the raw PLY columns (a dict of arrays, or a structured array)
        raw = (getattr(loaded, "metadata", {}) or {}).get("_ply_raw") or {}
        columns = (raw.get("vertex") or {}).get("data")
        names = set(columns) if isinstance(columns, dict) else set(
            getattr(getattr(columns, "dtype", None), "names", None) or ())
        if {"nx", "ny", "nz"} <= names:
            normals = np.stack([np.asarray(columns[k], dtype=float).ravel()
                                for k in ("nx", "ny", "nz")], axis=1)
    return np.asarray(points, dtype=float), normals


def _read_pcd_ascii(path: Path) -> tuple[NDArray, NDArray | None]:
    header: dict[str, list[str]] = {}
    with open(path, "rb") as handle:
        while True:
            line = handle.readline()
            if not line:
                raise InvalidInputError(f"{path}: .pcd header has no DATA line")
            fields = line.decode("ascii", errors="replace").split()
            if not fields or fields[0].startswith("#"):
                continue
            header[fields[0].upper()] = fields[1:]
            if fields[0].upper() == "DATA":
                break
        if header["DATA"] != ["ascii"]:
            raise InvalidInputError(
                f"{path}: .pcd DATA {' '.join(header['DATA'])} is not supported; save it as "
                f"ascii (e.g. with open3d or pcl_convert_pcd_ascii_binary) or as .ply")
        try:
            data = np.loadtxt(handle, ndmin=2)
        except ValueError as error:
            raise InvalidInputError(f"{path}: bad .pcd data: {error}") from error
    names = header.get("FIELDS", [])
    if not {"x", "y", "z"} <= set(names):
        raise InvalidInputError(f"{path}: .pcd FIELDS {names} lack x, y, z")
    column = {name: i for i, name in enumerate(names)}
    points = data[:, [column["x"], column["y"], column["z"]]]
    normals = None
    if {"normal_x", "normal_y", "normal_z"} <= set(names):
        normals = data[:, [column["normal_x"], column["normal_y"], column["normal_z"]]]
    return points, normals


def reconstruct_point_cloud(points: ArrayLike, *, normals: ArrayLike | None = None,
                            method: str = "poisson", depth: int = 8
                            ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Reconstruct a closed surface from a point cloud with pymeshlab (extra ``[scan]``).

    Args:
        points: Points [m], shape (p, 3), p >= :data:`MIN_POINT_CLOUD_POINTS`.
        normals: Outward normals, shape (p, 3); estimated from 10 neighbours when None
            (oriented consistently by pymeshlab; check the result's volume sign).
        method: ``"poisson"`` (screened Poisson, watertight by construction) or
            ``"ball_pivoting"`` (interpolates the points; may leave holes on sparse scans).
        depth: Octree depth of the Poisson solve (8 resolves about 1/256 of the size).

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
    try:
        import pymeshlab
    except ImportError as error:
        raise InvalidInputError(
            f"point-cloud reconstruction needs pymeshlab: {SCAN_EXTRA_HINT}") from error
    if normals is not None:
        normals = np.asarray(normals, dtype=float)
        if normals.shape != points.shape:
            raise InvalidInputError(f"normals must have the shape of points {points.shape}, got "
                                    f"{normals.shape}")
        lengths = np.linalg.norm(normals, axis=1, keepdims=True)
        normals = normals / np.where(lengths > 0, lengths, 1.0)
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
    vertices, faces = _largest_component(vertices, faces)
    try:
        return check_surface(vertices, faces, source=f"{method} reconstruction")
    except InvalidMeshError as error:
        if method != "ball_pivoting":
            raise
        raise InvalidMeshError(f"{error}. Ball pivoting interpolates the points and leaves holes "
                               f"where the scan is sparse: use method='poisson' (command line: "
                               f"--reconstruction poisson)") from error


def _largest_component(vertices: NDArray, faces: NDArray) -> tuple[NDArray, NDArray]:
    """Keep the connected part with the most faces (Poisson can leave small blobs)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    pairs = faces[:, [[0, 1], [1, 2], [2, 0]]].reshape(-1, 2)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])),
                       shape=(len(vertices), len(vertices)))
    _, labels = connected_components(graph, directed=False)
    face_labels = labels[faces[:, 0]]
    keep = faces[face_labels == np.bincount(face_labels).argmax()]
    used = np.unique(keep)
    remap = np.full(len(vertices), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return vertices[used], remap[keep]


# --------------------------------------------------------------------------------------------
# Tetrahedralization
# --------------------------------------------------------------------------------------------

def tetrahedralize_surface(vertices: ArrayLike, faces: ArrayLike, *,
                           target_vertices: int | None = None, edge_length: float | None = None,
                           method: str = "auto", max_iterations: int = 4,
                           tolerance: float = 0.15) -> TetMesh:
    """Fill a closed surface with tets.

    Give either ``target_vertices`` (the edge length is searched for: mesh, measure, correct
    with ``h <- h (N / target)^(1/3)``, up to ``max_iterations`` meshes, stop within
    ``tolerance``) or ``edge_length``; with neither, the target is 1500 vertices.

    Args:
        vertices: Surface positions [m], shape (v, 3).
        faces: Outward triangles, shape (f, 3).
        target_vertices: Wanted vertex count of the tet mesh (>= 50).
        edge_length: Target edge length [m].
        method: ``"ftetwild"`` (pytetwild, extra ``[scan]``; robust to dirty input),
            ``"gmsh"`` (classify the surface, remesh it, ``generate(3)``; needs a clean
            surface) or ``"auto"`` (fTetWild when importable, else gmsh).
        max_iterations: Meshes tried when searching for ``target_vertices``.
        tolerance: Accepted relative error of the vertex count.

    Raises:
        InvalidInputError: bad options; ``method="ftetwild"`` without pytetwild.
        InvalidMeshError: the surface is not closed, or the mesher failed.

    Warns:
        MeshQualityWarning: slivers in the result (see :func:`warn_if_poor`).
    """
    vertices, faces = check_surface(vertices, faces)
    if method not in ("auto", "ftetwild", "gmsh"):
        raise InvalidInputError(f"method must be 'auto', 'ftetwild' or 'gmsh', got {method!r}")
    if target_vertices is not None and edge_length is not None:
        raise InvalidInputError("give target_vertices or edge_length, not both")
    if target_vertices is not None and not (int(target_vertices) >= 50):
        raise InvalidInputError(f"target_vertices must be >= 50, got {target_vertices}")
    if edge_length is not None and not (np.isfinite(edge_length) and edge_length > 0):
        raise InvalidInputError(f"edge_length must be > 0 m, got {edge_length}")
    if method == "auto":
        method = "ftetwild" if _load_ftetwild() is not None else "gmsh"
    if method == "ftetwild" and _load_ftetwild() is None:
        raise InvalidInputError(f"method='ftetwild' needs pytetwild: {SCAN_EXTRA_HINT} (or use "
                                f"method='gmsh')")
    mesher = _ftetwild_mesh if method == "ftetwild" else _gmsh_volume_mesh
    if edge_length is not None:
        mesh = mesher(vertices, faces, float(edge_length))
    else:
        target = int(target_vertices) if target_vertices is not None else 1500
        corners = vertices[faces]
        volume = float(np.einsum("fd,fd->", corners[:, 0],
                                 np.cross(corners[:, 1], corners[:, 2])) / 6.0)
        h = (volume / target) ** (1.0 / 3.0) * 1.15
        best = None
        for _ in range(max(1, int(max_iterations))):
            mesh = mesher(vertices, faces, h)
            error = mesh.vertex_count / target - 1.0
            if best is None or abs(error) < abs(best[0]):
                best = (error, mesh)
            if abs(error) <= tolerance:
                break
            h *= (mesh.vertex_count / target) ** (1.0 / 3.0)
        mesh = best[1]
    warn_if_poor(mesh, source=f"{method} tet mesh", stacklevel=2)
    return mesh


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
                module = importlib.util.module_from_spec(module_spec)
                loader.exec_module(module)
                sys.modules[name] = module
                return module
    return None


def _ftetwild_mesh(vertices: NDArray, faces: NDArray, edge_length: float) -> TetMesh:
    wrapper = _load_ftetwild()
    diagonal = float(np.linalg.norm(np.ptp(vertices, axis=0)))
    # fTetWild writes a debug file "__tracked_surface.stl" into the working directory: run it in
    # a scratch folder (chdir is process-wide, hence the lock).
    with _FTETWILD_LOCK, tempfile.TemporaryDirectory(prefix="softgrasp-ftetwild-") as scratch:
        previous = os.getcwd()
        os.chdir(scratch)
        try:
            positions, tets = _ftetwild_call(wrapper, vertices, faces, edge_length / diagonal)
        finally:
            os.chdir(previous)
    if len(tets) == 0:
        raise InvalidMeshError("fTetWild produced no tets; check that the surface is closed")
    return TetMesh.from_unoriented(np.asarray(positions, float), np.asarray(tets, np.int64))


def _ftetwild_call(wrapper, vertices: NDArray, faces: NDArray, relative_edge_length: float):
    return wrapper.tetrahedralize_mesh(
        np.ascontiguousarray(vertices, dtype=np.float64),
        np.ascontiguousarray(faces, dtype=np.uint32),
        True, False,                      # optimize, skip_simplify
        relative_edge_length, -1.0,       # edge length / bbox diagonal (absolute unused)
        1e-3, 10.0, False,                # epsilon (relative envelope), stop energy, coarsen
        1, 80, 6, True, False, False,     # 1 thread (deterministic), iterations, log, quiet, ...
        np.zeros((0, 3)), np.zeros((0, 4), dtype=np.int32), np.zeros(0))


def _gmsh_volume_mesh(vertices: NDArray, faces: NDArray, edge_length: float) -> TetMesh:
    """gmsh: classify the triangles into patches, remesh them at ``edge_length``, fill.

    When the patches cannot be reparametrized (gmsh fails on some scans), the input triangles
    are kept as the boundary and only the interior is meshed at ``edge_length``.
    """
    import gmsh

    initialised_here = not gmsh.isInitialized()
    if initialised_here:
        gmsh.initialize(interruptible=False)
    try:
        errors = []
        for reparametrize in (True, False):
            try:
                node_tags, coords, tet_nodes = _gmsh_fill(gmsh, vertices, faces, edge_length,
                                                          reparametrize=reparametrize)
                break
            except Exception as error:  # gmsh raises a bare Exception with its log message
                errors.append(str(error))
            finally:
                gmsh.model.remove()
        else:
            raise InvalidMeshError(
                f"gmsh could not tetrahedralize the surface ({'; '.join(errors)}); clean the "
                f"surface (no self-intersections) or install fTetWild: {SCAN_EXTRA_HINT}")
    finally:
        if initialised_here:
            gmsh.finalize()
    if len(tet_nodes) == 0:
        raise InvalidMeshError("gmsh produced no tets; check that the surface is closed")
    positions = np.asarray(coords).reshape(-1, 3)
    order = np.empty(int(node_tags.max()) + 1, dtype=np.int64)
    order[node_tags.astype(np.int64)] = np.arange(len(node_tags))
    tets = order[np.asarray(tet_nodes, dtype=np.int64).reshape(-1, 4)]
    return TetMesh.from_unoriented(positions, tets, drop_unused=True)


def _gmsh_fill(gmsh, vertices: NDArray, faces: NDArray, edge_length: float, *,
               reparametrize: bool):
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.option.setNumber("General.NumThreads", 1)
    gmsh.option.setNumber("Mesh.RandomSeed", 1)
    gmsh.model.add("surface")
    surface = gmsh.model.addDiscreteEntity(2)
    tags = np.arange(1, len(vertices) + 1)
    gmsh.model.mesh.addNodes(2, surface, tags, np.asarray(vertices, float).ravel())
    gmsh.model.mesh.addElementsByType(surface, 2, [], (np.asarray(faces) + 1).ravel())
    if reparametrize:
        gmsh.model.mesh.classifySurfaces(math.radians(40), True, True, math.pi)
        gmsh.model.mesh.createGeometry()
    # else the input triangles stay the boundary mesh (a discrete surface is not remeshed)
    patches = [tag for _, tag in gmsh.model.getEntities(2)]
    loop = gmsh.model.geo.addSurfaceLoop(patches)
    gmsh.model.geo.addVolume([loop])
    gmsh.model.geo.synchronize()
    gmsh.option.setNumber("Mesh.MeshSizeMin", edge_length)
    gmsh.option.setNumber("Mesh.MeshSizeMax", edge_length)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.Optimize", 1)
    gmsh.model.mesh.generate(3)
    node_tags, coords, _ = gmsh.model.mesh.getNodes()
    _, tet_nodes = gmsh.model.mesh.getElementsByType(4)
    return node_tags, coords, tet_nodes

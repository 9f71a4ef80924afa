"""Mesh files: tet meshes in and out, closed surfaces and point clouds in.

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

Surfaces (``.obj``, ``.stl``, ``.ply``, ``.off``; :func:`read_surface_mesh`, checked closed and
made outward with :func:`softgrasp.geometry.surface.check_surface`) and point clouds (``.ply``
without faces, ``.pcd``, ``.xyz``; :func:`read_point_cloud`) are read here; turning them into
tet meshes is :mod:`softgrasp.objects.meshing`'s job.

Sizes: every reader checks that the object is plausibly in metres (:func:`size_problem`: between
:data:`PLAUSIBLE_MIN_SIZE` and :data:`PLAUSIBLE_MAX_SIZE` across) and warns otherwise; the
command line makes that an error unless ``--assume-metres`` is given.

Every writer is atomic: a temporary file in the target folder, then ``os.replace``. meshio and
trimesh are imported inside the functions.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from softgrasp._files import atomic_path
from softgrasp.errors import InvalidInputError, InvalidMeshError, MeshQualityWarning
from softgrasp.geometry.mesh import TetMesh, check_solid
from softgrasp.geometry.surface import check_surface

TET_MESH_SUFFIXES = {".msh": "gmsh", ".vtk": "vtk", ".vtu": "vtu", ".mesh": "medit",
                     ".node": "tetgen", ".ele": "tetgen", ".tet": "tet"}
"""Tet-mesh suffix -> format name."""

SURFACE_SUFFIXES = (".obj", ".stl", ".ply", ".off")
POINT_CLOUD_SUFFIXES = (".ply", ".pcd", ".xyz")

PLAUSIBLE_MIN_SIZE = 0.01
"""An object smaller than this [m] across (largest bounding-box side) is probably not in metres:
the 80 mm gripper cannot sensibly squeeze it."""
PLAUSIBLE_MAX_SIZE = 0.5
"""An object larger than this [m] across is probably in centimetres, millimetres or arbitrary
units (a 0.62-unit bunny read as metres would be a 48 kg bunny)."""


def object_size(positions: ArrayLike) -> float:
    """Largest side of the axis-aligned bounding box [m]."""
    return float(np.ptp(np.asarray(positions, dtype=float), axis=0).max())


def size_problem(positions: ArrayLike, *, source: str = "mesh") -> str:
    """Why the size of ``positions`` looks like a unit mistake, with the fix; "" when plausible.

    Objects a parallel-jaw gripper handles are 1 cm to 50 cm across
    (:data:`PLAUSIBLE_MIN_SIZE`, :data:`PLAUSIBLE_MAX_SIZE`).
    """
    extent = np.ptp(np.asarray(positions, dtype=float), axis=0)
    size = float(extent.max())
    shown = " x ".join(f"{e:.4g}" for e in extent)
    if size > PLAUSIBLE_MAX_SIZE:
        guesses = [(name, factor) for name, factor in (("millimetres", 1e-3),
                                                       ("centimetres", 1e-2),
                                                       ("decimetres", 1e-1))
                   if PLAUSIBLE_MIN_SIZE <= size * factor <= PLAUSIBLE_MAX_SIZE]
        guess = "; ".join(f"in {name}: --scale {factor:g} ({size * factor * 1e3:.0f} mm)"
                          for name, factor in guesses)
        return (f"{source}: the object is {shown} across, over {PLAUSIBLE_MAX_SIZE:g} m if read "
                f"as metres: give its unit with --scale ({guess or 'the factor to metres'}; "
                f"library: scale=...), or pass --assume-metres if it really is that large")
    if size < PLAUSIBLE_MIN_SIZE:
        return (f"{source}: the object is {shown} across, under {PLAUSIBLE_MIN_SIZE * 1e3:g} mm "
                f"if read as metres: give its unit with --scale (e.g. --scale 1000 for "
                f"kilometres; library: scale=...), or pass --assume-metres if it really is that "
                f"small")
    return ""


def check_units(positions: ArrayLike, *, source: str = "mesh", stacklevel: int = 2) -> None:
    """Warn (:class:`MeshQualityWarning`) when :func:`size_problem` finds a likely unit mistake."""
    problem = size_problem(positions, source=source)
    if problem:
        warnings.warn(problem, MeshQualityWarning, stacklevel=stacklevel + 1)


def require_plausible_size(positions: ArrayLike, *, source: str = "mesh") -> None:
    """Raise :class:`InvalidInputError` when :func:`size_problem` finds a likely unit mistake."""
    problem = size_problem(positions, source=source)
    if problem:
        raise InvalidInputError(problem)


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
        MeshQualityWarning: the size suggests a unit mistake (:func:`size_problem`).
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
# Surfaces and point clouds
# --------------------------------------------------------------------------------------------

def read_surface_mesh(path: str | os.PathLike, *, scale: float = 1.0, closed: bool = True
                      ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Read a closed triangle surface (``.obj``, ``.stl``, ``.ply``, ``.off``) with trimesh.

    Duplicate vertices are merged and the winding made outward; the surface must be watertight,
    manifold and enclose a positive volume (:func:`check_surface`).

    Args:
        path: File to read.
        scale: Factor applied to the coordinates (0.001 for a file in millimetres).
        closed: Check it is closed and orient it (:func:`check_surface`); False returns the
            triangles as read (to fill holes first).

    Returns:
        vertices (v, 3) [m] and faces (f, 3) int64, outward-oriented when ``closed``.

    Raises:
        InvalidInputError: unknown suffix, unreadable file, or a point cloud (no faces).
        InvalidMeshError: not watertight, non-manifold or zero volume.

    Warns:
        MeshQualityWarning: the size suggests a unit mistake (:func:`size_problem`).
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
    if hasattr(loaded, "merge_vertices"):  # texture seams duplicate vertices: weld them
        loaded.merge_vertices(merge_tex=True, merge_norm=True)
    faces = np.asarray(getattr(loaded, "faces", np.zeros((0, 3))), dtype=np.int64)
    if len(faces) == 0:
        raise InvalidInputError(
            f"{path}: has no faces; if it is a point cloud, reconstruct a surface first "
            f"(reconstruct_point_cloud, or `softgrasp mesh` does it for .ply/.pcd/.xyz)")
    vertices = np.asarray(loaded.vertices, dtype=np.float64) * scale  # type: ignore[attr-defined]
    check_units(vertices, source=str(path), stacklevel=2)
    if not closed:
        return vertices, faces
    return check_surface(vertices, faces, source=str(path))


def is_point_cloud_file(path: str | os.PathLike) -> bool:
    """Whether ``path`` holds a point cloud: ``.pcd``, ``.xyz``, or a ``.ply`` without faces."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in (".pcd", ".xyz"):
        return True
    if suffix != ".ply":
        return False
    try:
        with open(path, "rb") as handle:
            for raw in handle:
                line = raw.decode("ascii", errors="replace").strip()
                if line.startswith("element face"):
                    return int(line.split()[2]) == 0
                if line == "end_header":
                    return True
    except (OSError, ValueError, IndexError):
        return False  # let the surface reader report the problem
    return True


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

    Warns:
        MeshQualityWarning: the size suggests a unit mistake (:func:`size_problem`).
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
        points = np.asarray(loaded.vertices, dtype=np.float64)  # type: ignore[attr-defined]
        # trimesh keeps the raw PLY columns (a dict of arrays, or a structured array)
        raw = (getattr(loaded, "metadata", {}) or {}).get("_ply_raw") or {}
        columns = (raw.get("vertex") or {}).get("data")
        names = set(columns) if isinstance(columns, dict) else set(
            getattr(getattr(columns, "dtype", None), "names", None) or ())
        if columns is not None and {"nx", "ny", "nz"} <= names:
            normals = np.stack([np.asarray(columns[k], dtype=np.float64).ravel()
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



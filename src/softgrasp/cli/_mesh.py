"""Make a tet mesh from a tet mesh, a surface mesh, a point cloud or a built-in object.

INPUT may be a tet mesh (.msh .vtk .vtu .mesh .node/.ele .tet: converted, or remeshed when a
size is given), a closed surface (.obj .stl .ply .off: tetrahedralized with fTetWild, or gmsh
when fTetWild is missing), a point cloud (.ply without faces, .pcd, .xyz: surface
reconstruction, then tetrahedralization; needs ``pip install softgrasp[scan]``) or the name of
a built-in object (see ``softgrasp objects``).
OUT's suffix picks its format. Prints one progress line per stage, then the vertex and tet
counts, volume, mass and mesh quality. Nothing is written unless every stage succeeded.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

from softgrasp.cli._types import int_in, output_file, positive_float
from softgrasp.errors import MeshQualityWarning, SoftGraspError


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", help="tet mesh, surface mesh, point cloud or built-in object")
    parser.add_argument("-o", "--output", required=True, type=Path,
                        help="output tet mesh (.msh .vtk .vtu .mesh .node .ele .tet)")
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--target-vertices", type=int_in(50), default=None, metavar="N",
                      help="wanted vertex count when tetrahedralizing (None: 1500 unless "
                           "--edge-length is given)")
    size.add_argument("--edge-length", type=positive_float, default=None, metavar="H",
                      help="target tet edge length [m] instead of a vertex count")
    parser.add_argument("--no-unit-check", action="store_true",
                        help="accept a bounding box over 1 m or under 5 mm (else an error that "
                             "suggests --scale)")
    parser.add_argument("--allow-disconnected", action="store_true",
                        help="accept a mesh of several separate bodies (else an error)")
    parser.add_argument("--scale", type=positive_float, default=1.0,
                        help="factor applied to the input coordinates (0.001: file in mm)")
    parser.add_argument("--density", type=positive_float, default=1000.0,
                        help="density for the printed mass [kg/m^3]")
    parser.add_argument("--method", choices=("auto", "ftetwild", "gmsh"), default="auto",
                        help="tetrahedralizer for surfaces and point clouds")
    parser.add_argument("--reconstruction", choices=("poisson", "ball_pivoting"),
                        default="poisson", help="surface reconstruction of point clouds")
    parser.add_argument("--resolution", choices=("coarse", "medium", "fine", "timing"),
                        default="coarse", help="resolution when INPUT is a built-in object")


def run(args: argparse.Namespace) -> int:
    return run_with_unit_check("mesh", _run, args)


def run_with_unit_check(command: str, body, args: argparse.Namespace) -> int:
    """Run ``body(args)`` with mesh warnings on stderr and a unit mistake as an error (exit 2).

    Used by the commands that read a user's mesh (``mesh``, ``sample``).
    """
    def show(message, category, filename, lineno, file=None, line=None) -> None:
        print(f"softgrasp {command}: warning: {message}", file=sys.stderr)

    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = show
        if not args.no_unit_check:  # a unit mistake is an error here: the output would be wrong
            warnings.filterwarnings("error", message=".*bounding box is",
                                    category=MeshQualityWarning)
        try:
            return body(args)
        except (SoftGraspError, MeshQualityWarning) as error:
            hint = " (or pass --no-unit-check)" if isinstance(error, MeshQualityWarning) else ""
            print(f"softgrasp {command}: error: {error}{hint}", file=sys.stderr)
            return 2


def _stage(index: int, total: int, text: str) -> float:
    print(f"[{index}/{total}] {text}", flush=True)
    return time.perf_counter()


def _run(args: argparse.Namespace) -> int:
    import numpy as np

    from softgrasp.errors import InvalidInputError
    from softgrasp.geometry.mesh import check_solid
    from softgrasp.io import meshes
    from softgrasp.objects import list_objects, load_object

    if not args.density > 0:
        raise InvalidInputError(f"--density must be > 0 kg/m^3, got {args.density}")
    out_suffix = args.output.suffix.lower()
    if out_suffix not in meshes.TET_MESH_SUFFIXES:
        raise InvalidInputError(f"{args.output}: unknown output suffix {out_suffix!r}; use one "
                                f"of {', '.join(sorted(meshes.TET_MESH_SUFFIXES))}")
    output_file(args.output, "-o/--output")
    if out_suffix in (".node", ".ele"):  # the pair: both files are written
        output_file(args.output.with_suffix(".ele" if out_suffix == ".node" else ".node"),
                    "-o/--output")
    allow_disconnected = getattr(args, "allow_disconnected", False)
    source = Path(args.input)
    suffix = source.suffix.lower()
    size = {"target_vertices": args.target_vertices, "edge_length": args.edge_length}
    if args.target_vertices is None and args.edge_length is None:
        size["target_vertices"] = 1500
    start = time.perf_counter()
    if not source.exists() and args.input in list_objects():
        total = 3
        _stage(1, total, f"built-in object {args.input} ({args.resolution})")
        mesh = load_object(args.input, args.resolution)
        if args.scale != 1.0:
            mesh = mesh.scaled(args.scale)
    elif suffix in meshes.TET_MESH_SUFFIXES:
        remesh = args.target_vertices is not None or args.edge_length is not None
        total = 4 if remesh else 3
        _stage(1, total, f"reading tet mesh {source}")
        mesh = meshes.read_tet_mesh(source, scale=args.scale,
                                    allow_disconnected=allow_disconnected)
        print(f"      {mesh.vertex_count} vertices, {mesh.tet_count} tets")
        if remesh:  # re-tetrahedralize its boundary at the requested size
            method = _method(args.method, meshes)
            _stage(2, total, f"remeshing its surface with {method} ({_goal(size)})")
            ids = mesh.surface_vertex_ids
            remap = np.full(mesh.vertex_count, -1, dtype=np.int64)
            remap[ids] = np.arange(len(ids))
            mesh = meshes.tetrahedralize_surface(mesh.rest_positions[ids],
                                                 remap[mesh.surface_faces], method=method,
                                                 **size)
    elif suffix in meshes.SURFACE_SUFFIXES + meshes.POINT_CLOUD_SUFFIXES:
        cloud = suffix in (".pcd", ".xyz") or (suffix == ".ply" and not _ply_has_faces(source))
        total = 5 if cloud else 4
        if cloud:
            _stage(1, total, f"reading point cloud {source}")
            points, normals = meshes.read_point_cloud(source, scale=args.scale)
            given = "given" if normals is not None else "estimated"
            print(f"      {len(points)} points, normals {given}")
            _stage(2, total, f"reconstructing the surface ({args.reconstruction})")
            vertices, faces = meshes.reconstruct_point_cloud(points, normals=normals,
                                                             method=args.reconstruction)
        else:
            _stage(1, total, f"reading surface {source}")
            vertices, faces = meshes.read_surface_mesh(source, scale=args.scale)
        print(f"      surface: {len(vertices)} vertices, {len(faces)} triangles")
        method = _method(args.method, meshes)
        _stage(total - 2, total, f"tetrahedralizing with {method} ({_goal(size)})")
        mesh = meshes.tetrahedralize_surface(vertices, faces, method=method, **size)
    else:
        raise InvalidInputError(
            f"{source}: not a file with a known suffix nor a built-in object (tet meshes: "
            f"{', '.join(sorted(meshes.TET_MESH_SUFFIXES))}; surfaces: "
            f"{', '.join(meshes.SURFACE_SUFFIXES)}; point clouds: "
            f"{', '.join(meshes.POINT_CLOUD_SUFFIXES)}; objects: `softgrasp objects`)")
    _stage(total - 1, total, "checking mesh quality")
    check_solid(mesh, allow_disconnected=allow_disconnected, source=str(args.output))
    quality = meshes.warn_if_poor(mesh, source=str(args.output))
    _stage(total, total, f"writing {args.output}")
    meshes.write_tet_mesh(args.output, mesh)
    print(f"vertices: {mesh.vertex_count}  tets: {mesh.tet_count}  surface vertices: "
          f"{quality.surface_vertex_count}")
    print(f"volume: {mesh.volume * 1e6:.3f} cm^3  mass: {mesh.mass(args.density) * 1e3:.2f} g "
          f"at {args.density:g} kg/m^3  extent: "
          f"{' x '.join(f'{e * 1e3:.1f}' for e in quality.extent)} mm")
    print(f"quality: {quality.summary()}")
    print(f"done in {time.perf_counter() - start:.2f} s")
    return 0


def _method(method: str, meshes) -> str:
    if method == "auto":
        return "ftetwild" if meshes.ftetwild_available() else "gmsh"
    return method


def _goal(size: dict) -> str:
    if size["target_vertices"]:
        return f"~{size['target_vertices']} vertices"
    return f"edge length {size['edge_length'] * 1e3:.2f} mm"


def _ply_has_faces(path: Path) -> bool:
    """Whether a .ply header declares faces (else it is a point cloud)."""
    try:
        with open(path, "rb") as handle:
            for raw in handle:
                line = raw.decode("ascii", errors="replace").strip()
                if line.startswith("element face"):
                    return int(line.split()[2]) > 0
                if line == "end_header":
                    return False
    except (OSError, ValueError, IndexError):
        return True  # let the surface reader report the problem
    return False

"""Make a tet mesh from a tet mesh, a surface mesh, a point cloud or a built-in object.

INPUT may be a tet mesh (.msh .vtk .vtu .mesh .node/.ele .tet: converted, or remeshed when a
size is given), a closed surface (.obj .stl .ply .off), a point cloud (.ply without faces, .pcd,
.xyz: screened Poisson reconstruction first) or a built-in object (``box`` or ``builtin:box``;
``softgrasp objects`` lists them). Surfaces are decimated, remeshed at the edge length that gives
--target-vertices and filled with gmsh (deterministic: the same input gives the same mesh;
``--method ftetwild`` uses fTetWild, which is not), then checked: the vertex count against the
target, the surface deviation against --max-surface-error, slivers (peeled, else an error).

Units and pose: an object under 1 cm or over 50 cm across is refused unless --scale gives its
unit or --assume-metres says it is right; surfaces and scans are turned into their most probable
stable resting pose on the platform (or --up AXIS up) with the origin at the centre of mass. The
size, scale, mass and pose used are printed. Nothing is written unless every stage succeeded.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import logging
import sys
import time
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from softgrasp.cli._types import int_in, output_file, positive_float
from softgrasp.constants import DENSITY
from softgrasp.errors import SoftGraspError
from softgrasp.objects.catalogue import RESOLUTIONS

# --------------------------------------------------------------------------------------------
# Options shared with `sample`, `squeeze` and `plan`
# --------------------------------------------------------------------------------------------

def add_unit_args(parser: argparse.ArgumentParser) -> None:
    """--scale and --assume-metres."""
    parser.add_argument("--scale", type=positive_float, default=1.0,
                        help="factor taking the input coordinates to metres (0.001: file in mm, "
                             "0.01: in cm)")
    parser.add_argument("--assume-metres", "--no-unit-check", dest="assume_metres",
                        action="store_true",
                        help="accept an object under 1 cm or over 50 cm across (else an error "
                             "that asks for --scale)")


def add_meshing_args(parser: argparse.ArgumentParser, *, target_default: int | None) -> None:
    """The options of the surface/scan -> tet mesh pipeline."""
    from softgrasp.objects.meshing import MIN_TARGET_VERTICES
    from softgrasp.objects.pose import UP_CHOICES

    size = parser.add_mutually_exclusive_group()
    size.add_argument("--target-vertices", type=int_in(MIN_TARGET_VERTICES, MAX_TARGET_VERTICES),
                      default=target_default, metavar="N",
                      help="wanted vertex count when tetrahedralizing (1500 when neither this "
                           "nor --edge-length is given)")
    size.add_argument("--edge-length", type=positive_float, default=None, metavar="H",
                      help="tet edge length [m] instead of a vertex count")
    parser.add_argument("--method", choices=("auto", "gmsh", "ftetwild"), default="auto",
                        help="tetrahedralizer: gmsh (reproducible; auto), or fTetWild (the "
                             "paper's, not reproducible)")
    parser.add_argument("--max-surface-error", type=fraction, default=None, metavar="FRACTION",
                        help="largest accepted deviation of the tet surface from the input, as "
                             "a fraction of the object's size (default 0.02 = 2 %%)")
    parser.add_argument("--allow-slivers", action="store_true",
                        help="keep slivers that cannot be repaired (a warning, not an error)")
    parser.add_argument("--close-holes", type=hole_edges, default=0, metavar="EDGES",
                        help="fill holes of up to EDGES boundary edges first (0: the surface "
                             "must be closed)")
    parser.add_argument("--reconstruction", choices=("poisson", "ball_pivoting"),
                        default="poisson", help="surface reconstruction of point clouds")
    parser.add_argument("--up", choices=UP_CHOICES, default=None,
                        help="input axis that points up; default: the most probable stable "
                             "resting pose for surfaces and scans, as is for tet meshes")


MAX_TARGET_VERTICES = 200_000
"""Upper bound of --target-vertices: the FEM of a bigger mesh takes hours per grasp (a typo)."""


def fraction(text: str) -> float:
    """A finite number in (0, 1] (a fraction of the object's size)."""
    value = positive_float(text)
    if value > 1:
        raise argparse.ArgumentTypeError(f"must be a fraction in (0, 1] (0.02 = 2 %), got "
                                         f"{text!r}")
    return value


def hole_edges(text: str) -> int:
    """0 (no hole filling) or a boundary-edge count >= 3 (a hole has at least 3 edges)."""
    value = int_in(0)(text)
    if value in (1, 2):
        raise argparse.ArgumentTypeError(f"must be 0 (the surface must be closed) or >= 3 "
                                         f"boundary edges, got {text!r}")
    return value


@contextlib.contextmanager
def warnings_to_log(command: str) -> Iterator[logging.Logger]:
    """Within: every warning is one log line of ``softgrasp.<command>`` (WARNING), written
    through tqdm so that it does not break a progress bar."""
    from tqdm.contrib.logging import logging_redirect_tqdm

    logger = logging.getLogger(f"softgrasp.{command}")

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        logger.warning("%s", message)

    with warnings.catch_warnings(), logging_redirect_tqdm():
        warnings.simplefilter("default")
        warnings.showwarning = show
        yield logger


def run_with_unit_check(command: str, body, args: argparse.Namespace) -> int:
    """Run ``body(args)`` with warnings as log lines; a softgrasp error is one line, exit 2."""
    with warnings_to_log(command):
        try:
            return body(args)
        except SoftGraspError as error:
            from softgrasp.cli import failure_message

            print(f"softgrasp {command}: error: {failure_message(error)}", file=sys.stderr)
            return 2


class Stages:
    """The stage lines ``[i/n] text`` on stdout and a progress bar on stderr."""

    def __init__(self, total: int, *, enabled: bool = True, desc: str = "mesh"):
        from tqdm import tqdm

        self.total, self.index = total, 0
        self.bar = tqdm(total=total, desc=desc, unit="stage", disable=not enabled,
                        file=sys.stderr, leave=False)

    def stage(self, text: str) -> None:
        from tqdm import tqdm

        if self.index:
            self.bar.update(1)
        self.index += 1
        tqdm.write(f"[{self.index}/{self.total}] {text}", file=sys.stdout)
        self.bar.set_postfix_str(text[:60])

    def detail(self, text: str) -> None:
        """A step inside the current stage (shown on the bar only)."""
        self.bar.set_postfix_str(text[:60])

    def line(self, text: str) -> None:
        from tqdm import tqdm

        tqdm.write(text, file=sys.stdout)

    def close(self, *, done: bool = True) -> None:
        if done:
            self.bar.update(self.total - self.bar.n)
        self.bar.close()


@dataclass(frozen=True)
class Meshed:
    """A tet mesh made from a user's input, and how.

    Attributes:
        mesh: In its resting pose when posed [m].
        scale: The --scale used.
        pose: The placement applied (None: the tet mesh as read).
        report: The meshing report (None when no tetrahedralization ran).
        builtin: The built-in name, when the input was one.
    """

    mesh: Any
    scale: float
    pose: Any = None
    report: Any = None
    builtin: str | None = None


def make_tet_mesh(args: argparse.Namespace, stages: Stages) -> Meshed:
    """The ``mesh`` pipeline on ``args.input`` (also used by ``plan``), stage by stage.

    The result is one solid body (:func:`~softgrasp.geometry.mesh.check_solid`) unless
    ``args.allow_disconnected``.

    Raises:
        InvalidInputError, InvalidMeshError: a bad input or option, naming it and the fix.
    """
    from softgrasp.geometry.mesh import check_solid

    meshed = _make_tet_mesh(args, stages)
    if meshed.report is not None:  # tetrahedralized here (a tet mesh as read: the reader checks)
        check_solid(meshed.mesh, allow_disconnected=getattr(args, "allow_disconnected", False),
                    source=str(args.input))
    return meshed


def _make_tet_mesh(args: argparse.Namespace, stages: Stages) -> Meshed:
    import numpy as np

    from softgrasp.errors import InvalidInputError
    from softgrasp.geometry.surface import boundary_surface
    from softgrasp.io import meshes
    from softgrasp.objects import load_builtin, resolve_builtin
    from softgrasp.objects.meshing import MAX_SURFACE_ERROR, mesh_surface, reconstruct_point_cloud
    from softgrasp.objects.pose import placed_mesh, resting_pose

    if not (np.isfinite(args.scale) and args.scale > 0):
        raise InvalidInputError(f"--scale must be a number > 0, got {args.scale}")
    source = Path(args.input)
    name = None if source.exists() else resolve_builtin(args.input)
    if name is not None:
        stages.stage(f"built-in object {name} ({args.resolution})")
        mesh = load_builtin(name, args.resolution)
        if args.scale != 1.0:
            mesh = mesh.scaled(args.scale)
            if not args.assume_metres:   # a built-in is in metres: --scale makes it implausible
                meshes.require_plausible_size(mesh.rest_positions,
                                              source=f"{name} x {args.scale:g}")
        return Meshed(mesh, args.scale, builtin=name)
    suffix = source.suffix.lower()
    options = dict(method=args.method, allow_slivers=args.allow_slivers,
                   close_holes=args.close_holes,
                   max_surface_error=args.max_surface_error or MAX_SURFACE_ERROR,
                   progress=stages.detail)
    if args.edge_length is not None:
        options["edge_length"] = args.edge_length
    else:
        options["target_vertices"] = args.target_vertices or 1500

    def size_check(positions) -> None:
        if not args.assume_metres:
            meshes.require_plausible_size(positions, source=str(source))

    with warnings.catch_warnings():   # the readers' unit warning: checked here instead
        warnings.filterwarnings("ignore", message=".*across.*if read as metres")
        if suffix in meshes.TET_MESH_SUFFIXES:
            stages.stage(f"reading tet mesh {source}")
            mesh = meshes.read_tet_mesh(
                source, scale=args.scale,
                allow_disconnected=getattr(args, "allow_disconnected", False))
            stages.line(f"      {mesh.vertex_count} vertices, {mesh.tet_count} tets")
            size_check(mesh.rest_positions)
            report = None
            if args.target_vertices is not None or args.edge_length is not None:
                stages.stage(f"remeshing its surface ({_goal(args)})")
                report = mesh_surface(*boundary_surface(mesh), **options)
                mesh = report.mesh
            pose = None
            if args.up is not None:
                mesh, pose = placed_mesh(mesh, args.up)
            return Meshed(mesh, args.scale, pose, report)
        if suffix not in meshes.SURFACE_SUFFIXES + meshes.POINT_CLOUD_SUFFIXES:
            raise InvalidInputError(
                f"{source}: not a file with a known suffix nor a built-in object (tet meshes: "
                f"{', '.join(sorted(meshes.TET_MESH_SUFFIXES))}; surfaces: "
                f"{', '.join(meshes.SURFACE_SUFFIXES)}; point clouds: "
                f"{', '.join(meshes.POINT_CLOUD_SUFFIXES)}; objects: `softgrasp objects`)")
        if meshes.is_point_cloud_file(source):
            stages.stage(f"reading point cloud {source}")
            points, normals = meshes.read_point_cloud(source, scale=args.scale)
            stages.line(f"      {len(points)} points, normals "
                        f"{'given' if normals is not None else 'estimated'}")
            size_check(points)
            stages.stage(f"reconstructing the surface ({args.reconstruction})")
            vertices, faces = reconstruct_point_cloud(points, normals=normals,
                                                      method=args.reconstruction)
        else:
            stages.stage(f"reading surface {source}")
            vertices, faces = meshes.read_surface_mesh(source, scale=args.scale,
                                                       closed=not args.close_holes)
            size_check(vertices)
    stages.line(f"      surface: {len(vertices)} vertices, {len(faces)} triangles")
    stages.stage(f"tetrahedralizing ({_goal(args)}, method {args.method})")
    report = mesh_surface(vertices, faces, **options)
    stages.stage("placing it on the platform")
    pose = resting_pose(vertices, faces, up=args.up or "stable",
                        center_of_mass=report.mesh.center_of_mass())
    mesh = type(report.mesh)(pose.apply(report.mesh.rest_positions), report.mesh.tets)
    return Meshed(mesh, args.scale, pose, dataclasses.replace(report, mesh=mesh))


def describe(meshed: Meshed, density: float) -> list[str]:
    """The lines printed after meshing: counts, size, scale, mass, pose, how it was meshed."""
    from softgrasp.geometry.quality import mesh_quality

    mesh = meshed.mesh
    quality = mesh_quality(mesh)
    extent = " x ".join(f"{e * 1e3:.1f}" for e in quality.extent)
    lines = [f"vertices: {mesh.vertex_count}  tets: {mesh.tet_count}  surface vertices: "
             f"{quality.surface_vertex_count}",
             f"size: {extent} mm (scale {meshed.scale:g})  volume: {mesh.volume * 1e6:.3f} cm^3  "
             f"mass: {mesh.mass(density) * 1e3:.2f} g at {density:g} kg/m^3"]
    if meshed.pose is not None:
        lines.append(f"pose: {meshed.pose.describe()}")
    elif meshed.builtin is None:
        lines.append("pose: as in the file (pass --up to place it)")
    if meshed.report is not None:
        lines += meshed.report.summary().splitlines()
    lines.append(f"quality: {quality.summary()}")
    return lines


def _goal(args: argparse.Namespace) -> str:
    if args.edge_length is not None:
        return f"edge length {args.edge_length * 1e3:.2f} mm"
    return f"~{args.target_vertices or 1500} vertices"


# --------------------------------------------------------------------------------------------
# The command
# --------------------------------------------------------------------------------------------

def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", help="tet mesh, surface mesh, point cloud or built-in object")
    parser.add_argument("-o", "--output", required=True, type=Path,
                        help="output tet mesh (.msh .vtk .vtu .mesh .node .ele .tet)")
    add_meshing_args(parser, target_default=None)
    add_unit_args(parser)
    parser.add_argument("--allow-disconnected", action="store_true",
                        help="accept a mesh of several separate bodies (else an error)")
    parser.add_argument("--density", type=positive_float, default=DENSITY,
                        help="density for the printed mass [kg/m^3]")
    parser.add_argument("--resolution", choices=RESOLUTIONS, default="coarse",
                        help="resolution when INPUT is a built-in object")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    return run_with_unit_check("mesh", _run, args)


def _run(args: argparse.Namespace) -> int:
    from softgrasp.errors import InvalidInputError
    from softgrasp.io import meshes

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
    start = time.perf_counter()
    stages = Stages(_stage_count(args), enabled=not args.no_progress)
    done = False
    try:
        meshed = make_tet_mesh(args, stages)
        stages.stage(f"writing {args.output}")
        meshes.write_tet_mesh(args.output, meshed.mesh)
        done = True
    finally:
        stages.close(done=done)
    for line in describe(meshed, args.density):
        print(line)
    print(f"done in {time.perf_counter() - start:.2f} s")
    return 0


def _stage_count(args: argparse.Namespace) -> int:
    """Stages of :func:`make_tet_mesh` for ``args.input``, plus writing."""
    from softgrasp.io import meshes
    from softgrasp.objects import resolve_builtin

    source = Path(args.input)
    try:
        if not source.exists() and resolve_builtin(args.input):
            return 2
    except SoftGraspError:
        return 2
    suffix = source.suffix.lower()
    if suffix in meshes.TET_MESH_SUFFIXES:
        remesh = args.target_vertices is not None or args.edge_length is not None
        return 3 if remesh else 2
    return 5 if source.exists() and meshes.is_point_cloud_file(source) else 4

"""Sample collision-free antipodal grasp candidates and write them as a DefGraspSim grasp file.

MESH is a tet mesh file (.msh .vtk .vtu .mesh .node/.ele .tet), in its object frame (as written
by ``softgrasp mesh``), or a built-in object (``box`` or ``builtin:box``; see ``softgrasp
objects``). Candidates are spread over the surface: one per distinct contact pair first, then
further rolls (--rolls per pair); pairs wider than the 80 mm opening or narrower than
--min-width are rejected. The output is HDF5 (``.h5``: dataset ``poses`` (N, 7), position [m]
then quaternion w-x-y-z, object frame z up) or JSON (``.json``). The same ``--seed`` gives the
same grasps; without one, the seed used is printed so the run can be repeated.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from softgrasp.cli._mesh import RESOLUTIONS, add_unit_args, run_with_unit_check
from softgrasp.cli._types import (
    finite_float,
    int_in,
    nonnegative_int,
    output_file,
    positive_float,
    positive_int,
)
from softgrasp.constants import FRICTION


def grasp_width(text: str) -> float:
    """A contact-pair width [m] in [0, the gripper's opening)."""
    from softgrasp.geometry.gripper import GripperGeometry

    value = finite_float(text)
    opening = GripperGeometry().max_opening
    if not 0 <= value < opening:
        raise argparse.ArgumentTypeError(f"must be a width in [0, {opening:g}) m (the gripper "
                                         f"opens {opening * 1e3:g} mm), got {text!r}")
    return value


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("mesh", help="tet mesh file or built-in object name")
    parser.add_argument("-n", "--count", type=int_in(1, 100_000), default=50,
                        help="number of grasps")
    parser.add_argument("-o", "--output", type=Path, required=True,
                        help="grasp file to write (.h5 or .json)")
    parser.add_argument("--seed", type=nonnegative_int, default=None,
                        help="random seed (>= 0); fresh entropy, printed, when omitted")
    parser.add_argument("--friction", type=positive_float, default=FRICTION,
                        help="friction coefficient of the antipodal test")
    parser.add_argument("--rolls", type=int_in(1, 360), default=4,
                        help="roll angles about the closing axis per contact pair (used after "
                             "one per distinct pair)")
    parser.add_argument("--min-width", type=grasp_width, default=None, metavar="M",
                        help="narrowest contact pair [m] (default 0.01: thinner features get "
                             "one or two elements across)")
    parser.add_argument("--max-attempts", type=positive_int, default=None,
                        help="surface points drawn at most (None: 100 x count)")
    add_unit_args(parser)
    parser.add_argument("--allow-disconnected", action="store_true",
                        help="accept a mesh of several separate bodies (else an error)")
    parser.add_argument("--resolution", choices=RESOLUTIONS, default="coarse",
                        help="resolution when MESH is a built-in object")


def run(args: argparse.Namespace) -> int:
    return run_with_unit_check("sample", _run, args)


def read_object(text: str, *, resolution: str, scale: float, assume_metres: bool,
                allow_disconnected: bool = False):
    """A built-in object or a tet mesh file (scaled), size-checked unless ``assume_metres``;
    a file must hold one solid body unless ``allow_disconnected``."""
    import warnings

    from softgrasp.io.meshes import read_tet_mesh, require_plausible_size
    from softgrasp.objects import load_builtin, resolve_builtin

    name = None if Path(text).exists() else resolve_builtin(text)
    if name is not None:
        mesh = load_builtin(name, resolution)
        if scale == 1.0:
            return mesh
        mesh = mesh.scaled(scale)
        if not assume_metres:   # a built-in is in metres: a scale can only make it implausible
            require_plausible_size(mesh.rest_positions, source=f"{text} x {scale:g}")
        return mesh
    with warnings.catch_warnings():   # the reader's unit warning: checked here instead
        warnings.filterwarnings("ignore", message=".*across.*if read as metres")
        mesh = read_tet_mesh(text, scale=scale, allow_disconnected=allow_disconnected)
    if not assume_metres:
        require_plausible_size(mesh.rest_positions, source=text)
    return mesh


def _run(args: argparse.Namespace) -> int:
    from softgrasp.errors import InvalidInputError
    from softgrasp.io.grasps import GRASP_SUFFIXES, write_grasps
    from softgrasp.sampling import MIN_GRASP_WIDTH, sample_antipodal_grasps

    if args.output.suffix.lower() not in GRASP_SUFFIXES:
        raise InvalidInputError(f"{args.output}: grasp files end in "
                                f"{' or '.join(GRASP_SUFFIXES)}, got {args.output.suffix!r}")
    if args.seed is not None and args.seed < 0:
        raise InvalidInputError(f"--seed must be >= 0, got {args.seed}")
    output_file(args.output, "-o/--output")
    start = time.perf_counter()
    print(f"[1/3] reading {args.mesh}", flush=True)
    mesh = read_object(args.mesh, resolution=args.resolution, scale=args.scale,
                       assume_metres=args.assume_metres,
                       allow_disconnected=args.allow_disconnected)
    print(f"      {mesh.vertex_count} vertices, {mesh.tet_count} tets", flush=True)
    min_width = MIN_GRASP_WIDTH if args.min_width is None else args.min_width
    print(f"[2/3] sampling {args.count} antipodal grasps (friction {args.friction:g}, distinct "
          f"pairs first, then up to {args.rolls} rolls; widths {min_width * 1e3:g} to 80 mm)",
          flush=True)
    grasps = sample_antipodal_grasps(mesh, count=args.count, friction=args.friction,
                                     roll_count=args.rolls, min_width=min_width,
                                     max_attempts=args.max_attempts, rng=args.seed)
    rejected = ", ".join(f"{k} {v}" for k, v in grasps.rejections.items() if v)
    print(f"      {len(grasps)} grasps at {len(set(grasps.attempt_ids.tolist()))} contact pairs "
          f"from {grasps.attempts} surface points (rejected: {rejected or 'none'})")
    print(f"      widths {grasps.widths.min() * 1e3:.1f} to {grasps.widths.max() * 1e3:.1f} mm")
    print(f"[3/3] writing {args.output}", flush=True)
    write_grasps(args.output, grasps.poses)
    seed = args.seed if args.seed is not None else grasps.seed_entropy
    print(f"seed: {seed}{'' if args.seed is not None else ' (pass --seed to repeat)'}")
    print(f"done in {time.perf_counter() - start:.2f} s")
    return 0

"""Sample collision-free antipodal grasp candidates and write them as a DefGraspSim grasp file.

MESH is a tet mesh file (.msh .vtk .vtu .mesh .node/.ele .tet) or a built-in object name (see
``softgrasp objects``). The output is HDF5 (``.h5``: dataset ``poses`` (N, 7), position [m] then
quaternion w-x-y-z, object frame z up) or JSON (``.json``). The same ``--seed`` gives the same
grasps; without one, the seed used is printed so the run can be repeated.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from softgrasp.cli._mesh import run_with_unit_check
from softgrasp.cli._types import (
    int_in,
    nonnegative_int,
    output_file,
    positive_float,
    positive_int,
)


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("mesh", help="tet mesh file or built-in object name")
    parser.add_argument("-n", "--count", type=int_in(1, 100_000), default=50,
                        help="number of grasps")
    parser.add_argument("-o", "--output", type=Path, required=True,
                        help="grasp file to write (.h5 or .json)")
    parser.add_argument("--seed", type=nonnegative_int, default=None,
                        help="random seed (>= 0); fresh entropy, printed, when omitted")
    parser.add_argument("--friction", type=positive_float, default=0.8,
                        help="friction coefficient of the antipodal test")
    parser.add_argument("--rolls", type=int_in(1, 360), default=4,
                        help="roll angles about the closing axis per contact pair")
    parser.add_argument("--max-attempts", type=positive_int, default=None,
                        help="surface points drawn at most (None: 100 x count)")
    parser.add_argument("--no-unit-check", action="store_true",
                        help="accept a bounding box over 1 m or under 5 mm (else an error that "
                             "suggests --scale)")
    parser.add_argument("--allow-disconnected", action="store_true",
                        help="accept a mesh of several separate bodies (else an error)")
    parser.add_argument("--scale", type=positive_float, default=1.0,
                        help="factor applied to the mesh coordinates (0.001: file in mm)")
    parser.add_argument("--resolution", choices=("coarse", "medium", "fine", "timing"),
                        default="coarse", help="resolution when MESH is a built-in object")


def run(args: argparse.Namespace) -> int:
    return run_with_unit_check("sample", _run, args)


def _run(args: argparse.Namespace) -> int:
    from softgrasp.errors import InvalidInputError
    from softgrasp.io.grasps import GRASP_SUFFIXES, write_grasps
    from softgrasp.io.meshes import read_tet_mesh
    from softgrasp.objects import list_objects, load_object
    from softgrasp.sampling import sample_antipodal_grasps

    if args.output.suffix.lower() not in GRASP_SUFFIXES:
        raise InvalidInputError(f"{args.output}: grasp files end in "
                                f"{' or '.join(GRASP_SUFFIXES)}, got {args.output.suffix!r}")
    if args.seed is not None and args.seed < 0:
        raise InvalidInputError(f"--seed must be >= 0, got {args.seed}")
    output_file(args.output, "-o/--output")
    start = time.perf_counter()
    if not Path(args.mesh).exists() and args.mesh in list_objects():
        print(f"[1/3] built-in object {args.mesh} ({args.resolution})", flush=True)
        mesh = load_object(args.mesh, args.resolution)
        if args.scale != 1.0:
            mesh = mesh.scaled(args.scale)
    else:
        print(f"[1/3] reading {args.mesh}", flush=True)
        mesh = read_tet_mesh(args.mesh, scale=args.scale,
                             allow_disconnected=args.allow_disconnected)
    print(f"      {mesh.vertex_count} vertices, {mesh.tet_count} tets", flush=True)
    print(f"[2/3] sampling {args.count} antipodal grasps (friction {args.friction:g}, "
          f"{args.rolls} rolls)", flush=True)
    grasps = sample_antipodal_grasps(mesh, count=args.count, friction=args.friction,
                                     roll_count=args.rolls, max_attempts=args.max_attempts,
                                     rng=args.seed)
    rejected = ", ".join(f"{k} {v}" for k, v in grasps.rejections.items() if v)
    print(f"      {len(grasps)} grasps from {grasps.attempts} surface points "
          f"(rejected: {rejected or 'none'})")
    print(f"      widths {grasps.widths.min() * 1e3:.1f} to {grasps.widths.max() * 1e3:.1f} mm")
    print(f"[3/3] writing {args.output}", flush=True)
    write_grasps(args.output, grasps.poses)
    seed = args.seed if args.seed is not None else grasps.seed_entropy
    print(f"seed: {seed}{'' if args.seed is not None else ' (pass --seed to repeat)'}")
    print(f"done in {time.perf_counter() - start:.2f} s")
    return 0

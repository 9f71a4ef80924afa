"""Plan grasps on a mesh or scan: sample, squeeze and score candidates, rank, lift the best.

MESH_OR_SCAN is a built-in object (``box`` or ``builtin:box``), a tet mesh, a closed surface or a
point cloud. Surfaces and scans go through the ``softgrasp mesh`` pipeline first (--scale,
--up, --target-vertices and the other meshing options mean the same there; the mesh is written
to OUT); a tet mesh is used as it is unless --scale, --up or a size is given. Candidates are
sampled spread over the surface (one per distinct contact pair first, then --rolls rolls), or
read from --grasps FILE (made by ``softgrasp sample`` on the same mesh). Each candidate is
squeezed to DefGraspSim's target force (no shake), scored at every load step, and its damage
measured at the target force (peak and mean von Mises stress, deformation with the rigid motion
removed, strain energy). ``--max-stress`` and ``--max-deformation`` leave the grasps over those
limits out of the ranking. The top grasps are then lifted in simulation (squeezed again, the
platform removed under gravity) to say whether each holds (``--no-pickup`` skips that). The
terminal shows the best grasp first, then the ranked table with a legend. Writes to OUT:
``top_grasps.h5`` (DefGraspSim dataset ``poses``), ``top_grasps.json``, ``ranking.json`` (strict
JSON), ``results.csv``, ``trajectories/``, ``figures/`` and ``report.html``. With ``--quality Q``
each grasp also gets the smallest squeeze force at which its ranking metric reaches Q.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from softgrasp.cli._mesh import RESOLUTIONS, add_meshing_args, add_unit_args
from softgrasp.cli._types import (
    candidate_count,
    finite_float,
    int_in,
    load_steps,
    nonnegative_int,
    output_dir,
    positive_float,
    remove_if_created,
    workers_or_zero,
)
from softgrasp.constants import DENSITY, FRICTION, POISSON_RATIO, YOUNGS_MODULUS
from softgrasp.experiments.config import PLAN_METRICS


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("mesh", metavar="MESH_OR_SCAN",
                        help="built-in object (box, builtin:box), tet mesh, surface or scan")
    parser.add_argument("--candidates", type=candidate_count, default=50,
                        help="grasp candidates sampled")
    parser.add_argument("--grasps", type=Path, default=None, metavar="FILE",
                        help="score the grasps of this file (softgrasp sample's .h5 or .json, in "
                             "the mesh's frame) instead of sampling")
    parser.add_argument("--rolls", type=int_in(1, 360), default=4,
                        help="rolls per contact pair when sampling (after one per distinct pair)")
    parser.add_argument("--top", type=candidate_count, default=10, help="best grasps exported")
    parser.add_argument("--metric", choices=tuple(PLAN_METRICS), default="gravity",
                        help="ranking metric (gravity: Q_sec with the default budget BF, without "
                             "the weight cap; gravity_b1: the paper's Q_sec (B1); gravity_b3: "
                             "B3; epsilon, volume: BF)")
    parser.add_argument("--quality", type=positive_float, default=None, metavar="Q",
                        help="report the smallest squeeze force reaching this quality")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default "
                        "runs/plan-<name>)")
    parser.add_argument("--steps", type=load_steps, default=10,
                        help="load steps of the squeeze")
    parser.add_argument("--youngs-modulus", type=finite_float, default=YOUNGS_MODULUS, metavar="E",
                        help="Young's modulus of the object [Pa]")
    parser.add_argument("--poisson-ratio", type=finite_float, default=POISSON_RATIO, metavar="NU",
                        help="Poisson ratio of the object")
    parser.add_argument("--density", type=finite_float, default=DENSITY, metavar="RHO",
                        help="density of the object [kg/m^3]")
    parser.add_argument("--friction", type=positive_float, default=FRICTION, metavar="MU",
                        help="friction coefficient (sampler, simulation and metrics)")
    parser.add_argument("--resolution", choices=RESOLUTIONS, default="coarse",
                        help="resolution of a built-in object")
    parser.add_argument("--workers", type=workers_or_zero, default=0,
                        help="worker processes (0: per core)")
    parser.add_argument("--seed", type=nonnegative_int, default=0, help="grasp sampler seed")
    parser.add_argument("--max-stress", type=positive_float, default=None, metavar="PA",
                        help="rank only grasps whose peak von Mises stress at the target force "
                             "is at most PA pascals")
    parser.add_argument("--max-deformation", type=positive_float, default=None, metavar="M",
                        help="rank only grasps whose largest deformation (rigid motion removed) "
                             "at the target force is at most M metres")
    parser.add_argument("--no-pickup", action="store_true",
                        help="do not lift the top grasps in simulation (faster, no verdict)")
    add_meshing_args(parser, target_default=None)
    add_unit_args(parser)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _tet_mesh_source(args: argparse.Namespace, out: Path) -> str:
    """A catalogue name or tet mesh path as is; anything else meshed or placed into OUT."""
    from softgrasp.cli import _mesh
    from softgrasp.io import meshes
    from softgrasp.objects import list_objects, resolve_builtin

    path = Path(args.mesh)
    name = None if path.exists() else resolve_builtin(args.mesh)
    if name in list_objects() and args.scale == 1.0:
        return name
    changes = (args.scale != 1.0 or args.up is not None or args.target_vertices is not None
               or args.edge_length is not None)
    if name is None and path.suffix.lower() in meshes.TET_MESH_SUFFIXES and not changes:
        return str(path.resolve())
    mesh_args = argparse.Namespace(**vars(args), input=args.mesh)
    if name is None and path.suffix.lower() not in meshes.TET_MESH_SUFFIXES:
        mesh_args.target_vertices = args.target_vertices or (
            None if args.edge_length is not None else 1500)
    target = out / f"{path.stem if name is None else name}.msh"
    print(f"meshing {args.mesh} -> {target}", flush=True)
    stages = _mesh.Stages(_mesh._stage_count(mesh_args), enabled=not args.no_progress)
    done = False
    try:
        meshed = _mesh.make_tet_mesh(mesh_args, stages)
        stages.stage(f"writing {target}")
        out.mkdir(parents=True, exist_ok=True)
        meshes.write_tet_mesh(target, meshed.mesh)
        done = True
    finally:
        stages.close(done=done)
    for line in _mesh.describe(meshed, args.density):
        print(f"      {line}")
    return str(target.resolve())


def _check_options(args: argparse.Namespace) -> None:
    """Bad numbers and a bad grasp file are errors before anything runs."""
    from softgrasp.cli._squeeze import material_from_args
    from softgrasp.errors import InvalidInputError

    material_from_args(args)   # raises on bad values, naming the option
    if not (args.friction > 0 and args.friction < float("inf")):
        raise InvalidInputError(f"--friction must be > 0, got {args.friction}")
    if args.rolls < 1:
        raise InvalidInputError(f"--rolls must be >= 1, got {args.rolls}")
    if args.grasps is not None:
        from softgrasp.io.grasps import read_grasps

        read_grasps(args.grasps)   # readable, with poses (N, 7)


def run(args: argparse.Namespace) -> int:
    from softgrasp.cli._mesh import warnings_to_log
    from softgrasp.cli._report import write_run_report
    from softgrasp.experiments.config import (
        ExperimentConfig,
        MaterialConfig,
        MetricsConfig,
        config_toml,
    )
    from softgrasp.experiments.plan import plan_config
    from softgrasp.experiments.results import load_analysis
    from softgrasp.experiments.run import run_experiment

    start = time.perf_counter()
    _check_options(args)
    stem = Path(args.mesh.removeprefix("builtin:")).stem
    out = args.out or Path("runs") / f"plan-{stem}"
    output_dir(out, "--out")
    created = not out.exists()
    base = ExperimentConfig(
        material=MaterialConfig(youngs_modulus=args.youngs_modulus,
                                poisson_ratio=args.poisson_ratio, density=args.density),
        metrics=MetricsConfig(friction=args.friction))
    try:
        with warnings_to_log("plan"):
            source = _tet_mesh_source(args, out)
            config = plan_config(source, candidates=args.candidates, top=args.top,
                                 metric=args.metric, quality=args.quality, seed=args.seed,
                                 workers=args.workers, steps=args.steps,
                                 resolution=args.resolution, max_stress=args.max_stress,
                                 max_deformation=args.max_deformation, pickup=not args.no_pickup,
                                 grasps=str(args.grasps.resolve()) if args.grasps else "",
                                 rolls=args.rolls, base=base)
            result = run_experiment(config, out, config_text=config_toml(config),
                                    progress=not args.no_progress,
                                    assume_metres=args.assume_metres)
    except BaseException:
        remove_if_created(out, created)   # a failed start leaves nothing under --out
        raise
    report = write_run_report(result.run_dir)
    print_summary(load_analysis(result.run_dir), time.perf_counter() - start)
    print(f"top grasps: {result.run_dir / 'top_grasps.h5'} (DefGraspSim poses) and "
          "top_grasps.json; every score: ranking.json")
    print(f"report: {report}")
    return 0


def print_summary(analysis, seconds: float) -> None:
    """The answer first (best grasp), the counts, the ranked table and its legend."""
    from softgrasp.experiments.columns import text_table

    for paragraph in analysis.paragraphs:
        print(paragraph)
    print(f"({seconds:.1f} s)")
    for caption, rows in analysis.tables:
        print(caption + ":")
        for line in text_table(rows):
            print(line)

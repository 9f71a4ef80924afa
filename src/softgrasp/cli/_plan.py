"""Plan grasps on a mesh or scan: sample, squeeze and score candidates, rank, lift the best.

MESH_OR_SCAN is a built-in object (``box`` or ``builtin:box``), a tet mesh, a closed surface or a
point cloud (surfaces and scans go through the ``softgrasp mesh`` pipeline first, ~1500
vertices). Each candidate is squeezed to DefGraspSim's target force (no shake), scored at every
load step, and its damage measured at the target force (peak and mean von Mises stress,
deformation with the rigid motion removed, strain energy). ``--max-stress`` and
``--max-deformation`` leave the grasps over those limits out of the ranking. The top grasps are
then lifted in simulation (squeezed again, the platform removed under gravity) to say whether
each holds (``--no-pickup`` skips that). The terminal shows the best grasp first, then the
ranked table with a legend. Writes to OUT: ``top_grasps.h5`` (DefGraspSim dataset ``poses``),
``top_grasps.json``, ``ranking.json`` (strict JSON), ``results.csv``, ``trajectories/``,
``figures/`` and ``report.html``. With ``--quality Q`` each grasp also gets the smallest squeeze
force at which its ranking metric reaches Q.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from softgrasp.cli._types import (
    candidate_count,
    int_in,
    load_steps,
    nonnegative_int,
    output_dir,
    positive_float,
    remove_if_created,
    workers_or_zero,
)


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("mesh", metavar="MESH_OR_SCAN",
                        help="built-in object (box, builtin:box), tet mesh, surface or scan")
    parser.add_argument("--candidates", type=candidate_count, default=50,
                        help="grasp candidates sampled")
    parser.add_argument("--top", type=candidate_count, default=10, help="best grasps exported")
    parser.add_argument("--metric", choices=("gravity", "gravity_b3", "epsilon", "volume"),
                        default="gravity",
                        help="ranking metric (gravity: Q_sec with budget B1; gravity_b3: B3)")
    parser.add_argument("--quality", type=positive_float, default=None, metavar="Q",
                        help="report the smallest squeeze force reaching this quality")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default "
                        "runs/plan-<name>)")
    parser.add_argument("--steps", type=load_steps, default=10,
                        help="load steps of the squeeze")
    parser.add_argument("--resolution", choices=("coarse", "medium", "fine", "timing"),
                        default="coarse", help="resolution of a built-in object")
    parser.add_argument("--workers", type=workers_or_zero, default=0,
                        help="worker processes (0: per core)")
    parser.add_argument("--seed", type=nonnegative_int, default=0, help="grasp sampler seed")
    parser.add_argument("--target-vertices", type=int_in(50), default=1500,
                        help="vertex count when a surface or scan is tetrahedralized")
    parser.add_argument("--max-stress", type=positive_float, default=None, metavar="PA",
                        help="rank only grasps whose peak von Mises stress at the target force "
                             "is at most PA pascals")
    parser.add_argument("--max-deformation", type=positive_float, default=None, metavar="M",
                        help="rank only grasps whose largest deformation (rigid motion removed) "
                             "at the target force is at most M metres")
    parser.add_argument("--no-pickup", action="store_true",
                        help="do not lift the top grasps in simulation (faster, no verdict)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _tet_mesh_source(text: str, out: Path, target_vertices: int) -> str:
    """A built-in name or tet mesh path as is; a surface or scan tetrahedralized to OUT."""
    import contextlib
    import io

    from softgrasp.cli import _mesh
    from softgrasp.errors import InvalidInputError
    from softgrasp.io import meshes
    from softgrasp.objects import list_objects

    name = text.removeprefix("builtin:")
    path = Path(text)
    if not path.exists():
        if name in list_objects():
            return name
        raise InvalidInputError(f"{text}: no such file nor built-in object ({list_objects()})")
    if path.suffix.lower() in meshes.TET_MESH_SUFFIXES:
        return str(path.resolve())
    out.mkdir(parents=True, exist_ok=True)
    target = out / f"{path.stem}.msh"
    mesh_args = argparse.Namespace(
        input=str(path), output=target, target_vertices=target_vertices, edge_length=None,
        no_unit_check=False, scale=1.0, density=1000.0, method="auto",
        reconstruction="poisson", resolution="coarse")
    print(f"meshing {path} -> {target}")
    buffer, errors = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(buffer), contextlib.redirect_stderr(errors):
        code = _mesh.run(mesh_args)
    if code != 0:
        reason = [line for line in errors.getvalue().splitlines() if ": error: " in line]
        detail = reason[-1].split(": error: ", 1)[1] if reason else errors.getvalue().strip()
        raise InvalidInputError(f"{path}: meshing failed: {detail}")
    return str(target.resolve())


def run(args: argparse.Namespace) -> int:
    from softgrasp.cli._report import write_run_report
    from softgrasp.experiments.config import config_toml
    from softgrasp.experiments.plan import plan_config
    from softgrasp.experiments.results import load_analysis
    from softgrasp.experiments.run import run_experiment

    start = time.perf_counter()
    stem = Path(args.mesh.removeprefix("builtin:")).stem
    out = args.out or Path("runs") / f"plan-{stem}"
    output_dir(out, "--out")
    created = not out.exists()
    try:
        source = _tet_mesh_source(args.mesh, out, args.target_vertices)
        config = plan_config(source, candidates=args.candidates, top=args.top,
                             metric=args.metric, quality=args.quality, seed=args.seed,
                             workers=args.workers, steps=args.steps,
                             resolution=args.resolution, max_stress=args.max_stress,
                             max_deformation=args.max_deformation, pickup=not args.no_pickup)
        result = run_experiment(config, out, config_text=config_toml(config),
                                progress=not args.no_progress)
    except BaseException:
        remove_if_created(out, created)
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

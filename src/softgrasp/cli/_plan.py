"""Plan grasps on a mesh or scan: sample, squeeze and score candidates, rank, export the best.

MESH_OR_SCAN is a built-in object (``box`` or ``builtin:box``), a tet mesh, a closed surface or a
point cloud (surfaces and scans go through the ``softgrasp mesh`` pipeline first, ~1500
vertices). Each candidate is squeezed to DefGraspSim's target force (no shake) and scored at
every load step. Writes to OUT: ``top_grasps.h5`` (DefGraspSim dataset ``poses``),
``top_grasps.json``, ``ranking.json``, ``results.csv``, ``trajectories/``, ``figures/`` and
``report.html``. With ``--quality Q`` each grasp also gets the smallest squeeze force at which
its ranking metric reaches Q.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from softgrasp.experiments.config import PLAN_METRICS


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("mesh", metavar="MESH_OR_SCAN",
                        help="built-in object (box, builtin:box), tet mesh, surface or scan")
    parser.add_argument("--candidates", type=int, default=50, help="grasp candidates sampled")
    parser.add_argument("--top", type=int, default=10, help="best grasps exported")
    parser.add_argument("--metric", choices=tuple(PLAN_METRICS), default="gravity",
                        help="ranking metric (gravity: Q_sec with the default budget BF, without "
                             "the weight cap; gravity_b1: the paper's Q_sec (B1); gravity_b3: "
                             "B3; epsilon, volume: BF)")
    parser.add_argument("--quality", type=float, default=None, metavar="Q",
                        help="report the smallest squeeze force reaching this quality")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default "
                        "runs/plan-<name>)")
    parser.add_argument("--steps", type=int, default=10, help="load steps of the squeeze")
    parser.add_argument("--resolution", choices=("coarse", "medium", "fine", "timing"),
                        default="coarse", help="resolution of a built-in object")
    parser.add_argument("--workers", type=int, default=0, help="worker processes (0: per core)")
    parser.add_argument("--seed", type=int, default=0, help="grasp sampler seed")
    parser.add_argument("--target-vertices", type=int, default=1500,
                        help="vertex count when a surface or scan is tetrahedralized")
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
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        code = _mesh.run(mesh_args)
    if code != 0:
        raise InvalidInputError(f"{path}: meshing failed:\n{buffer.getvalue()}")
    return str(target.resolve())


def run(args: argparse.Namespace) -> int:
    from softgrasp.cli._report import write_run_report
    from softgrasp.experiments.config import config_toml
    from softgrasp.experiments.plan import plan_config
    from softgrasp.experiments.run import run_experiment

    start = time.perf_counter()
    stem = Path(args.mesh.removeprefix("builtin:")).stem
    out = args.out or Path("runs") / f"plan-{stem}"
    source = _tet_mesh_source(args.mesh, out, args.target_vertices)
    config = plan_config(source, candidates=args.candidates, top=args.top, metric=args.metric,
                         quality=args.quality, seed=args.seed, workers=args.workers,
                         steps=args.steps, resolution=args.resolution)
    result = run_experiment(config, out, config_text=config_toml(config),
                            progress=not args.no_progress)
    report = write_run_report(result.run_dir)
    summary = result.analysis.summary
    print(f"{summary['scored']} of {summary['candidates']} candidates scored "
          f"({summary['failed']} failed) in {time.perf_counter() - start:.1f} s")
    caption, rows = result.analysis.tables[0]
    print(caption + ":")
    column = summary["column"]
    for row in rows:
        extra = ""
        if "min_squeeze_force_n" in row:
            extra = (f"  force to Q={args.quality:g}: {row['min_squeeze_force_n']:.3f} N total "
                     f"({row['min_grip_force_n']:.3f} N per finger)")
        scores = "  ".join(f"{name}={float(row[name]):.4g}" for name in row
                           if name.startswith(("q_sec_", "epsilon_")) and name != column
                           and row[name] is not None)
        print(f"  #{row['rank']:<3d} {row['task_id']:<28s} {column}={row[column]:.4g}  "
              f"{scores}{extra}")
    print(f"top grasps: {result.run_dir / 'top_grasps.h5'} and top_grasps.json")
    print(f"report: {report}")
    return 0

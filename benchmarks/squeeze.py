"""Benchmark: a 20-step squeeze to 20 N on gmsh cylinders (R = 3 cm, H = 10 cm) of about 400,
1,400 and 3,000 vertices, side grasp at mid-height, friction 0.8 (``docs/engine.md#convergence``).

Run: ``PYTHONPATH=src python benchmarks/squeeze.py [--sizes 10 6.2 4.6] [--runs 3 2 1]``

Prints, per mesh: the median wall time of the whole squeeze (settle + approach + 20 force steps;
mesh generation and the first-run numba compilation excluded), its CPU time, Newton iterations,
and the wall-time split into elastic (FEM energy/gradient/Hessian and the J^T H J assembly),
contact (ipctk: collision sets, barrier/friction derivatives, CCD), linear solve and other
(friction lagging, bookkeeping; the per-step contact report and stresses are not in the split).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from softgrasp.fem.material import Material
from softgrasp.geometry.primitives import cylinder_tet_mesh
from softgrasp.sim import (
    Grasp,
    ProtocolSqueeze,
    Scene,
    Simulator,
    SolverSettings,
    configure_threads,
)

SIDE_GRASP = (0.0, 0.1, 0.0, np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0)
"""Approach along -y onto the cylinder axis at mid-height; fingers close along x."""


def squeeze_once(mesh, settings: SolverSettings) -> dict:
    sim = Simulator(Scene(mesh, Material(), Grasp.from_pose(SIDE_GRASP)), settings)
    wall = time.perf_counter()
    cpu = time.process_time()
    trajectory = ProtocolSqueeze(target_force=20.0, steps=20).run(sim)
    return {"wall": time.perf_counter() - wall, "cpu": time.process_time() - cpu,
            "iterations": int(trajectory.scalars["newton_iterations"].sum()),
            "per_step": trajectory.scalars["newton_iterations"],
            "timings": dict(sim.timings), "grip": trajectory.grip_force[-1],
            "closing": trajectory.scalars["closing_displacement_m"][-1],
            "collision_vertices": sim.contact.vertex_count}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=float, nargs="+", default=[10.0, 6.2, 4.6],
                        help="gmsh element sizes [mm]")
    parser.add_argument("--runs", type=int, nargs="+", default=[3, 2, 1],
                        help="runs per size (median reported)")
    parser.add_argument("--ipc-threads", type=int, default=1, help="ipctk threads")
    args = parser.parse_args()
    configure_threads(ipc_threads=args.ipc_threads)  # and one MKL thread (unless set)
    settings = SolverSettings()
    warm = cylinder_tet_mesh(0.03, 0.1, edge_length=0.01)
    squeeze_once(warm, settings)                      # numba compilation, imports
    print(f"{'verts':>6} {'tets':>6} {'coll.v':>6} {'runs':>4} {'wall s':>7} {'cpu s':>7} "
          f"{'newton':>6} {'it/step':>8} {'elastic':>8} {'contact':>8} {'solve':>8} "
          f"{'other':>8} {'grip N':>7} {'s mm':>6}")
    for size, runs in zip(args.sizes, args.runs + [args.runs[-1]] * len(args.sizes),
                          strict=False):
        mesh = cylinder_tet_mesh(0.03, 0.1, edge_length=size * 1e-3)
        results = [squeeze_once(mesh, settings) for _ in range(runs)]
        best = sorted(results, key=lambda r: r["wall"])[len(results) // 2]
        total = sum(best["timings"].values())
        split = {k: 100 * v / total for k, v in best["timings"].items()}
        print(f"{mesh.vertex_count:6d} {mesh.tet_count:6d} {best['collision_vertices']:6d} "
              f"{runs:4d} {statistics.median(r['wall'] for r in results):7.2f} "
              f"{best['cpu']:7.2f} {best['iterations']:6d} "
              f"{int(best['per_step'].min()):3d}-{int(best['per_step'].max()):<4d} "
              f"{split['elastic']:7.0f}% {split['contact']:7.0f}% {split['solve']:7.0f}% "
              f"{split['other']:7.0f}% {best['grip']:7.2f} {best['closing'] * 1e3:6.3f}",
              flush=True)


if __name__ == "__main__":
    main()

"""Benchmark: a 20-step squeeze to 20 N on gmsh cylinders (R = 3 cm, H = 10 cm) of about 400,
1,400 and 3,000 vertices, side grasp at mid-height, friction 0.8 (``docs/engine.md#convergence``,
``docs/engine.md#newton-cost``).

Run: ``PYTHONPATH=src python benchmarks/squeeze.py [--sizes 10 6.2 4.6] [--runs 3 2 1]
[--mkl-threads 1]``

Prints, per mesh: the median wall time of the whole squeeze (settle + approach + 20 force steps
with their contact reports; mesh generation and the first-run numba compilation excluded), its
CPU time, Newton iterations, the time per Newton iteration (the squeeze's time over its
iterations), the time of one factorisation + solve of the Newton matrix and the ratio of the
two, in wall time and in CPU time (on a machine shared with other work the CPU ratio is the
steadier estimate of the idle one while the solver runs on one thread). The factorisation +
solve is measured in the same run on the same matrices: the last 20 Newton matrices of the run
are solved again after the squeeze, three times each, as the squeeze solved them (the bordered
solve, two right-hand sides, symbolic analysis kept), and the median is printed. Then the
wall-time split into elastic (FEM energy/gradient/Hessian and the assembly of the Newton
matrix), contact (ipctk: collision sets, barrier/friction derivatives, CCD), linear solve and
other (bookkeeping; the per-step contact report and stresses are not in the split), and the
final grip force and closing displacement.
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

KEPT_MATRICES = 20
"""Newton matrices kept per run (the last ones) for the factorisation + solve timing."""

SOLVE_REPEATS = 3
"""Times each kept matrix is solved again (the median over all is printed)."""


class _KeepingSolver:
    """The model's solver, keeping the last ``KEPT_MATRICES`` (matrix, rhs) it solved."""

    def __init__(self, solver):
        self.solver = solver
        self.name = solver.name
        self.kept: list = []

    def solve(self, matrix, rhs):
        self.kept = [*self.kept[1 - KEPT_MATRICES:], (matrix, np.array(rhs))]
        return self.solver.solve(matrix, rhs)


def squeeze_once(mesh, settings: SolverSettings) -> dict:
    sim = Simulator(Scene(mesh, Material(), Grasp.from_pose(SIDE_GRASP)), settings)
    keeping = _KeepingSolver(sim.model.solver)
    sim.model.solver = keeping
    wall = time.perf_counter()
    cpu = time.process_time()
    trajectory = ProtocolSqueeze(target_force=20.0, steps=20).run(sim)
    wall = time.perf_counter() - wall
    cpu = time.process_time() - cpu
    solves, solves_cpu = [], []
    for matrix, rhs in keeping.kept:
        for _ in range(SOLVE_REPEATS):
            start, start_cpu = time.perf_counter(), time.process_time()
            keeping.solver.solve(matrix, rhs)
            solves.append(time.perf_counter() - start)
            solves_cpu.append(time.process_time() - start_cpu)
    iterations = int(trajectory.scalars["newton_iterations"].sum())
    return {"wall": wall, "cpu": cpu, "iterations": iterations,
            "per_step": trajectory.scalars["newton_iterations"],
            "per_iteration": wall / iterations, "solve": statistics.median(solves),
            "per_iteration_cpu": cpu / iterations, "solve_cpu": statistics.median(solves_cpu),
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
    parser.add_argument("--mkl-threads", type=int, default=None,
                        help="MKL (PARDISO) threads (default: configure_threads' default)")
    args = parser.parse_args()
    configure_threads(ipc_threads=args.ipc_threads, mkl_threads=args.mkl_threads)
    settings = SolverSettings()
    warm = cylinder_tet_mesh(0.03, 0.1, edge_length=0.01)
    squeeze_once(warm, settings)                      # numba compilation, imports
    print(f"{'verts':>6} {'tets':>6} {'coll.v':>6} {'runs':>4} {'wall s':>7} {'cpu s':>7} "
          f"{'newton':>6} {'it/step':>8} {'ms/it':>6} {'solve ms':>8} {'ratio':>5} "
          f"{'cpu ms/it':>9} {'cpu solve':>9} {'ratio':>5} "
          f"{'elastic':>8} {'contact':>8} {'solve':>8} {'other':>8} {'grip N':>7} {'s mm':>6}")
    for size, runs in zip(args.sizes, args.runs + [args.runs[-1]] * len(args.sizes),
                          strict=False):
        mesh = cylinder_tet_mesh(0.03, 0.1, edge_length=size * 1e-3)
        results = [squeeze_once(mesh, settings) for _ in range(runs)]
        best = sorted(results, key=lambda r: r["wall"])[len(results) // 2]
        total = sum(best["timings"].values())
        split = {k: 100 * v / total for k, v in best["timings"].items()}
        per_iteration = statistics.median(r["per_iteration"] for r in results)
        solve = statistics.median(r["solve"] for r in results)
        per_iteration_cpu = statistics.median(r["per_iteration_cpu"] for r in results)
        solve_cpu = statistics.median(r["solve_cpu"] for r in results)
        print(f"{mesh.vertex_count:6d} {mesh.tet_count:6d} {best['collision_vertices']:6d} "
              f"{runs:4d} {statistics.median(r['wall'] for r in results):7.2f} "
              f"{best['cpu']:7.2f} {best['iterations']:6d} "
              f"{int(best['per_step'].min()):3d}-{int(best['per_step'].max()):<4d} "
              f"{1e3 * per_iteration:6.1f} {1e3 * solve:8.1f} {per_iteration / solve:5.2f} "
              f"{1e3 * per_iteration_cpu:9.1f} {1e3 * solve_cpu:9.1f} "
              f"{per_iteration_cpu / solve_cpu:5.2f} "
              f"{split['elastic']:7.0f}% {split['contact']:7.0f}% {split['solve']:7.0f}% "
              f"{split['other']:7.0f}% {best['grip']:7.2f} {best['closing'] * 1e3:6.3f}",
              flush=True)


if __name__ == "__main__":
    main()

"""Benchmark: the full ground truth of one grasp (pickup + 16-direction quasi-static shake)
after a squeeze, on gmsh cylinders (R = 3 cm, H = 10 cm) of about 400 and 1,400 vertices.

Run: ``PYTHONPATH=src python benchmarks/shake.py [--sizes 10 6.2] [--runs 3 1] [--workers 1 2]``

The squeeze (DefGraspSim's target force F*, 10 load steps, side grasp at mid-height) is not
timed; the shake is (wall and CPU time, Newton iterations), once per worker count (processes
sharing the directions; the answers are the same for every count, which is checked). Printed
per mesh and worker count: the median over the runs, the ratio of the wall time to the
one-worker wall time measured in the same run, the ratio to one squeeze of the same mesh (the
cost of the metric pipeline), the 16 failure accelerations of the last run and the Coulomb
estimate 2 mu F_N / m for the lateral direction as a sanity reference.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from softgrasp.fem.material import Material
from softgrasp.geometry.primitives import cylinder_tet_mesh
from softgrasp.sim import Grasp, ProtocolSqueeze, Scene, Simulator, configure_threads
from softgrasp.sim.shake import run_shake

SIDE_GRASP = (0.0, 0.1, 0.0, np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0)


def grasp_test_once(mesh, workers: int = 1) -> dict:
    sim = Simulator(Scene(mesh, Material(), Grasp.from_pose(SIDE_GRASP)))
    protocol = ProtocolSqueeze(steps=10)
    wall = time.perf_counter()
    protocol.run(sim)
    squeeze_wall = time.perf_counter() - wall
    force = protocol.force_levels(sim)[-1]
    wall = time.perf_counter()
    result = run_shake(sim, squeeze_force=force, workers=workers)
    frame = sim.contact_frame()
    normal = 0.5 * (frame.finger_force(0) + frame.finger_force(1))
    # ShakeResult.cpu_time_s counts the forked chain process too (process_time does not).
    return {"wall": time.perf_counter() - wall, "cpu": result.cpu_time_s,
            "squeeze_wall": squeeze_wall, "iterations": int(result.iterations.sum()),
            "result": result, "coulomb": 2 * 0.8 * normal / frame.object_mass, "force": force}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=float, nargs="+", default=[10.0, 6.2],
                        help="gmsh element sizes [mm]")
    parser.add_argument("--runs", type=int, nargs="+", default=[3, 1], help="runs per size")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2],
                        help="worker counts to time (the first is the baseline)")
    args = parser.parse_args()
    configure_threads()  # one ipctk and one MKL thread, as the CLI
    grasp_test_once(cylinder_tet_mesh(0.03, 0.1, edge_length=0.01))  # compilation, imports
    print(f"{'verts':>6} {'workers':>7} {'runs':>4} {'shake wall s':>12} {'shake cpu s':>11} "
          f"{'newton':>6} {'vs 1st':>6} {'squeeze s':>9} {'ratio':>6} {'F* N':>6} "
          f"{'mean a':>7} {'min a':>6} {'Coulomb':>7}")
    for size, runs in zip(args.sizes, args.runs + [args.runs[-1]] * len(args.sizes),
                          strict=False):
        mesh = cylinder_tet_mesh(0.03, 0.1, edge_length=size / 1000)
        baseline, answers = None, None
        for workers in args.workers:
            samples = [grasp_test_once(mesh, workers) for _ in range(runs)]
            wall = statistics.median(s["wall"] for s in samples)
            baseline = wall if baseline is None else baseline
            squeeze = statistics.median(s["squeeze_wall"] for s in samples)
            last = samples[-1]
            result = last["result"]
            if answers is None:
                answers = result.failure_accelerations
            elif not np.array_equal(answers, result.failure_accelerations):
                raise SystemExit(f"{workers} workers changed the answers: "
                                 f"{result.failure_accelerations} vs {answers}")
            print(f"{mesh.vertex_count:6d} {workers:7d} {runs:4d} {wall:12.2f} "
                  f"{statistics.median(s['cpu'] for s in samples):11.2f} "
                  f"{int(statistics.median(s['iterations'] for s in samples)):6d} "
                  f"{wall / baseline:6.2f} {squeeze:9.2f} {wall / squeeze:6.1f} "
                  f"{last['force']:6.2f} {result.mean:7.2f} {result.minimum:6.2f} "
                  f"{last['coulomb']:7.2f}")
        print("        failure accelerations [m/s^2]: "
              + " ".join(f"{a:.1f}" for a in answers))


if __name__ == "__main__":
    main()

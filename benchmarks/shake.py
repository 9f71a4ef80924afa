"""Benchmark: the full ground truth of one grasp (pickup + 16-direction quasi-static shake)
after a squeeze, on gmsh cylinders (R = 3 cm, H = 10 cm) of about 400 and 1,400 vertices.

Run: ``PYTHONPATH=src python benchmarks/shake.py [--sizes 10 6.2] [--runs 3 1]``

The squeeze (DefGraspSim's target force F*, 10 load steps, side grasp at mid-height) is not
timed; the shake is (wall and CPU time, Newton iterations). Printed per mesh: the median over
the runs, the 16 failure accelerations of the last run and the Coulomb estimate 2 mu F_N / m
for the lateral direction as a sanity reference. Baseline for comparison, measured in the same
run: one squeeze of the same mesh (the cost of the metric pipeline), so the ratio says how many
squeezes one ground truth costs.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from softgrasp.fem.material import Material  # noqa: E402
from softgrasp.geometry.primitives import cylinder_tet_mesh  # noqa: E402
from softgrasp.sim import Grasp, ProtocolSqueeze, Scene, Simulator  # noqa: E402
from softgrasp.sim.shake import run_shake  # noqa: E402

SIDE_GRASP = (0.0, 0.1, 0.0, np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0)


def grasp_test_once(mesh) -> dict:
    sim = Simulator(Scene(mesh, Material(), Grasp.from_pose(SIDE_GRASP)))
    protocol = ProtocolSqueeze(steps=10)
    wall, cpu = time.perf_counter(), time.process_time()
    protocol.run(sim)
    squeeze_wall = time.perf_counter() - wall
    force = protocol.force_levels(sim)[-1]
    wall, cpu = time.perf_counter(), time.process_time()
    result = run_shake(sim, squeeze_force=force)
    frame = sim.contact_frame()
    normal = 0.5 * (frame.finger_force(0) + frame.finger_force(1))
    return {"wall": time.perf_counter() - wall, "cpu": time.process_time() - cpu,
            "squeeze_wall": squeeze_wall, "iterations": int(result.iterations.sum()),
            "result": result, "coulomb": 2 * 0.8 * normal / frame.object_mass, "force": force}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=float, nargs="+", default=[10.0, 6.2],
                        help="gmsh element sizes [mm]")
    parser.add_argument("--runs", type=int, nargs="+", default=[3, 1], help="runs per size")
    args = parser.parse_args()
    grasp_test_once(cylinder_tet_mesh(0.03, 0.1, edge_length=0.01))  # compilation, imports
    print(f"{'verts':>6} {'runs':>4} {'shake wall s':>12} {'shake cpu s':>11} {'newton':>6} "
          f"{'squeeze s':>9} {'ratio':>6} {'F* N':>6} {'mean a':>7} {'min a':>6} "
          f"{'Coulomb':>7}")
    for size, runs in zip(args.sizes, args.runs + [args.runs[-1]] * len(args.sizes),
                          strict=False):
        mesh = cylinder_tet_mesh(0.03, 0.1, edge_length=size / 1000)
        samples = [grasp_test_once(mesh) for _ in range(runs)]
        wall = statistics.median(s["wall"] for s in samples)
        squeeze = statistics.median(s["squeeze_wall"] for s in samples)
        last = samples[-1]
        result = last["result"]
        print(f"{mesh.vertex_count:6d} {runs:4d} {wall:12.2f} "
              f"{statistics.median(s['cpu'] for s in samples):11.2f} "
              f"{int(statistics.median(s['iterations'] for s in samples)):6d} {squeeze:9.2f} "
              f"{wall / squeeze:6.1f} {last['force']:6.2f} {result.mean:7.2f} "
              f"{result.minimum:6.2f} {last['coulomb']:7.2f}")
        print("        failure accelerations [m/s^2]: "
              + " ".join(f"{a:.1f}" for a in result.failure_accelerations))


if __name__ == "__main__":
    main()

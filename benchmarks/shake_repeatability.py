"""Benchmark: how far the shake's answers move under a change of search order, worker count or
first level, and how well mirror-image directions agree (``docs/ground-truth.md#tested-numbers``).

Run: ``PYTHONPATH=src python benchmarks/shake_repeatability.py [--size 10] [--directions 0 2 5 7]``

The grasp is the one of ``benchmarks/shake.py`` (side grasp at mid-height of a gmsh cylinder,
R = 3 cm, H = 10 cm, DefGraspSim's target force, 10 load steps). The shake runs four times from
the same squeezed state, without the pickup (it does not change the shake's base state):

- ``reference``: the directions in table order, one worker, first level as implemented;
- ``reversed``: the directions in reverse order on two workers (each direction is its own
  ramp, so this must give the same numbers bit for bit);
- ``first x0.6`` and ``first x1.5``: every ramp's first level scaled by 0.6 and 1.5
  (``guess_scale``): a different load path to the same answer.

Printed per direction: the four answers, the largest deviation from the reference relative to
it, and the levels solved and Newton iterations of the reference; then the mirror pairs of the
direction table under x -> -x (the closing axis) that were run, with their relative difference.
The cylinder mesh is not exactly mirror-symmetric (``tests/shake`` checks mirror symmetry on one
that is), so that difference includes the mesh's asymmetry.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from softgrasp.fem.material import Material
from softgrasp.geometry.directions import gravity_directions
from softgrasp.geometry.primitives import cylinder_tet_mesh
from softgrasp.sim import Grasp, ProtocolSqueeze, Scene, Simulator, configure_threads
from softgrasp.sim.shake import shake_test

SIDE_GRASP = (0.0, 0.1, 0.0, np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0)
VARIANTS = (("reference", False, 1, 1.0), ("reversed", True, 2, 1.0),
            ("first x0.6", False, 1, 0.6), ("first x1.5", False, 1, 1.5))


def mirror_pairs(directions: np.ndarray, axis: np.ndarray) -> list[tuple[int, int]]:
    """Index pairs (i < j) of directions that the reflection across the plane normal to
    ``axis`` maps onto each other."""
    reflect = np.eye(3) - 2 * np.outer(axis, axis)
    pairs = []
    for i, d in enumerate(directions):
        j = int(np.argmin(np.linalg.norm(directions - reflect @ d, axis=1)))
        if i < j and np.allclose(directions[j], reflect @ d, atol=1e-9):
            pairs.append((i, j))
    return pairs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=float, default=10.0, help="gmsh element size [mm]")
    parser.add_argument("--directions", type=int, nargs="+", default=list(range(16)),
                        help="direction indices (default all 16)")
    args = parser.parse_args()
    configure_threads()
    mesh = cylinder_tet_mesh(0.03, 0.1, edge_length=args.size / 1000)
    sim = Simulator(Scene(mesh, Material(), Grasp.from_pose(SIDE_GRASP)))
    protocol = ProtocolSqueeze(steps=10)
    protocol.run(sim)
    force = protocol.force_levels(sim)[-1]
    squeezed, control = sim.state, sim.control
    table = gravity_directions(16)
    chosen = np.array(args.directions)
    answers, results = {}, {}
    for name, reverse, workers, scale in VARIANTS:
        order = chosen[::-1] if reverse else chosen
        wall = time.perf_counter()
        result = shake_test(sim.model, squeezed, squeeze_force=force, control=control,
                            options=sim.options, pickup=False, directions=table[order],
                            workers=workers, guess_scale=scale).result
        wall = time.perf_counter() - wall
        values = dict(zip(order.tolist(), result.failure_accelerations.tolist(), strict=True))
        answers[name] = np.array([values[j] for j in chosen])
        results[name] = result
        print(f"{name:>11}: {wall:7.1f} s wall, {result.cpu_time_s:7.1f} s CPU, "
              f"{int(result.iterations.sum())} Newton iterations, {int(result.levels.sum())} "
              f"levels", flush=True)
    if not np.array_equal(answers["reference"], answers["reversed"]):
        print("NOTE: reversed order / two workers changed an answer")
    reference = answers["reference"]
    ref = results["reference"]
    print(f"{'dir':>3} " + " ".join(f"{name:>11}" for name, *_ in VARIANTS)
          + f" {'max dev %':>9} {'levels':>6} {'newton':>6} {'mode':>16}")
    worst = 0.0
    for k, j in enumerate(chosen):
        row = [answers[name][k] for name, *_ in VARIANTS]
        deviation = (100 * max(abs(v - reference[k]) for v in row) / reference[k]
                     if reference[k] > 0 else 0.0)
        worst = max(worst, deviation)
        print(f"{j:3d} " + " ".join(f"{v:11.3f}" for v in row)
              + f" {deviation:9.2f} {ref.levels[k]:6d} {ref.iterations[k]:6d} "
              f"{ref.failure_modes[k]:>16}")
    print(f"largest deviation from the reference: {worst:.2f} %")
    position = {j: k for k, j in enumerate(chosen.tolist())}
    for i, j in mirror_pairs(table, sim.model.closing_axis):
        if i in position and j in position:
            a, b = reference[position[i]], reference[position[j]]
            print(f"mirror pair ({i:2d}, {j:2d}): {a:.3f} vs {b:.3f} m/s^2, "
                  f"{100 * abs(a - b) / max(a, b, 1e-12):.2f} %")


if __name__ == "__main__":
    main()

"""Benchmark: wall and CPU time of all metrics of one frame, default budget BF beside B1.

Run: ``PYTHONPATH=src python benchmarks/metrics.py [--repeats 7] [--trajectory FILE.h5 ...]``.

Rows: synthetic two-pad patch grasps with 10, 30, 100 and 300 contacts (half on each finger
pad, randomly tilted normals and varied forces, COM below the grasp axis, 8 cone edges each),
and, with ``--trajectory``, the last frame of saved trajectories (e.g. squeezes of a
5500-vertex object). Columns, all interleaved in the same rounds so that load from other
processes hits them alike (median over ``--repeats`` rounds; process CPU time is the steadier
one on a shared machine):

* ``default``: :func:`~softgrasp.metrics.frame_metrics` as called by the experiments: budget BF
  plus the paper's B1 (two hulls);
* ``BF``: the default budget alone (``include_b1=False``);
* ``B1``: the paper's budget alone (``budget="B1"``: one hull, today's B1 path);
* the ratios default / B1 and BF / B1;
* with ``--b3``: ``include_b3=True`` as well (B3's LPs).

With ``--profile``, where the time goes: the facet counts of the B1 and BF hulls and the median
time of their qhull calls alone (``Q0``, the hull the fast path keeps), as a share of the default
and as BF's qhull over the whole B1 frame. Where that last ratio exceeds 1, the default costs more
than 2x B1 whatever the rest of the pipeline costs, since it builds both hulls.

Then the exactness check: the largest relative difference between ``frame_metrics`` and the
straightforward computation (default qhull options, no reuse, one call per budget) of epsilon,
volume, Q_sec and Q_dir, for BF and B1.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull

from softgrasp.contacts import ContactFrame, Trajectory
from softgrasp.metrics import frame_metrics, gravity_quality, hull_metrics
from softgrasp.wrench import frame_wrench_space

TORQUE_SCALE = 0.05
COUNTS = (10, 30, 100, 300)


def patch_grasp_frame(contact_count: int, seed: int = 0) -> ContactFrame:
    """Two finger pads at x = +-3 cm, random points in a 2 cm square, tilted normals."""
    rng = np.random.default_rng(seed)
    left = contact_count // 2
    sides = np.where(np.arange(contact_count) < left, 1.0, -1.0)
    points = np.column_stack([0.03 * sides + rng.normal(0, 1e-4, contact_count),
                              rng.uniform(-0.01, 0.01, (contact_count, 2))])
    normals = np.column_stack([-sides, rng.normal(0, 0.05, (contact_count, 2))])
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    per_pad = np.where(sides > 0, left, contact_count - left)
    forces = 10.0 / per_pad * (1 + 0.3 * rng.uniform(-1, 1, contact_count))
    return ContactFrame(time=0.0, points=points, normals=normals, normal_forces=forces,
                        finger_ids=(sides < 0).astype(np.int8),
                        object_com=np.array([0.0, 0.002, -0.005]), object_mass=0.2,
                        grip_force=10.0, closing_axis=np.array([-1.0, 0.0, 0.0]),
                        lateral_axis=np.array([0.0, 1.0, 0.0]))


def straightforward(frame: ContactFrame, torque_scale: float, budget: str) -> tuple[float, ...]:
    """epsilon, volume, Q_sec and Q_dir (uncapped) of one budget, the plain way: its own wrench
    space, qhull with default options, the facet formulas."""
    space, _ = frame_wrench_space(frame, torque_scale=torque_scale, budget=budget)
    hull = hull_metrics(space.wrenches, fast=False)
    q = gravity_quality(space, com=frame.object_com, mass=frame.object_mass, hull=hull)
    return hull.epsilon, hull.volume, q.q_sec_uncapped, q.q_dir_uncapped


def scaled_wrenches(frame: ContactFrame, torque_scale: float, budget: str) -> np.ndarray:
    """The rows qhull gets for one budget: the wrenches over their largest entry."""
    space, _ = frame_wrench_space(frame, torque_scale=torque_scale, budget=budget)
    return space.wrenches / np.abs(space.wrenches).max()


def median_times(functions, repeats: int) -> list[tuple[float, float]]:
    """Median wall and process CPU time [ms] of each function over ``repeats`` rounds.

    The functions run interleaved (one call of each per round), so that load from other
    processes on a shared machine affects all of them alike.
    """
    wall = [[] for _ in functions]
    cpu = [[] for _ in functions]
    for _ in range(repeats):
        for index, function in enumerate(functions):
            start, start_cpu = time.perf_counter(), time.process_time()
            function()
            wall[index].append(time.perf_counter() - start)
            cpu[index].append(time.process_time() - start_cpu)
    return [(statistics.median(w) * 1e3, statistics.median(c) * 1e3)
            for w, c in zip(wall, cpu, strict=True)]


def cases(trajectories: list[Path]) -> list[tuple[str, ContactFrame, float]]:
    """(label, frame, torque scale) of every row."""
    out = [(f"{count} synthetic", patch_grasp_frame(count), TORQUE_SCALE) for count in COUNTS]
    for path in trajectories:
        trajectory = Trajectory.load(path)
        frame = trajectory.frames[-1]
        out.append((f"{frame.contact_count} {path.stem}", frame, trajectory.torque_scale))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--trajectory", type=Path, nargs="*", default=[],
                        help="saved trajectories whose last frame is timed too")
    parser.add_argument("--b3", action="store_true", help="also time include_b3=True")
    parser.add_argument("--profile", action="store_true",
                        help="also the facet counts and qhull times of both hulls")
    args = parser.parse_args()
    print(f"K = 8 edges, contact-centred, {args.repeats} interleaved rounds, median [ms]")
    header = (f"{'contacts':<32} {'default':>8} {'BF':>8} {'B1':>8} {'def/B1':>7} "
              f"{'BF/B1':>6}" + (f" {'+B3':>9}" if args.b3 else ""))
    rows: dict[str, list[str]] = {"wall": [], "cpu": []}
    diffs, profile = [], []
    for label, frame, length in cases(args.trajectory):
        functions = [
            lambda f=frame, L=length: frame_metrics(f, torque_scale=L),
            lambda f=frame, L=length: frame_metrics(f, torque_scale=L, include_b1=False),
            lambda f=frame, L=length: frame_metrics(f, torque_scale=L, budget="B1"),
        ]
        if args.b3:
            functions.append(lambda f=frame, L=length: frame_metrics(f, torque_scale=L,
                                                                     include_b3=True))
        timings = median_times(functions, args.repeats)
        for column, name in enumerate(("wall", "cpu")):
            default, alone, b1, *b3 = (t[column] for t in timings)
            rows[name].append(f"{label:<32} {default:>8.1f} {alone:>8.1f} {b1:>8.1f} "
                              f"{default / b1:>6.2f}x {alone / b1:>5.2f}x"
                              + (f" {b3[0]:>9.1f}" if b3 else ""))
        if args.profile:
            scaled = [scaled_wrenches(frame, length, budget) for budget in ("B1", "BF")]
            facets = [len(ConvexHull(r, qhull_options="Q0").simplices) for r in scaled]
            hulls = median_times([lambda r=r: ConvexHull(r, qhull_options="Q0") for r in scaled],
                                 args.repeats)
            (q_b1, _), (q_bf, _) = hulls
            profile.append(f"{label:<32} {len(scaled[0]):>6} {facets[0]:>9} {facets[1]:>9} "
                           f"{q_b1:>8.1f} {q_bf:>8.1f} {(q_b1 + q_bf) / timings[0][0]:>6.0%} "
                           f"{q_bf / timings[2][0]:>10.2f}")
        result = frame_metrics(frame, torque_scale=length)
        ours = (result.epsilon, result.volume, result.q_sec_uncapped, result.q_dir_uncapped,
                result.epsilon_b1, result.volume_b1, result.q_sec_b1_uncapped,
                result.q_dir_b1_uncapped)
        plain = straightforward(frame, length, "BF") + straightforward(frame, length, "B1")
        diffs.append((label, max(abs(a - b) / max(abs(b), 1e-300)
                                 for a, b in zip(ours, plain, strict=True))))
    for name, title in (("wall", "median wall time [ms]"), ("cpu", "median process CPU [ms]")):
        print(f"\n{title}\n{header}")
        print("\n".join(rows[name]))
    if profile:
        print(f"\nwhere the time goes (median wall [ms]; qhull alone, Q0)\n{'contacts':<32} "
              f"{'rows':>6} {'B1 facets':>9} {'BF facets':>9} {'qhull B1':>8} {'qhull BF':>8} "
              f"{'share':>6} {'BF hull/B1':>10}")
        print("\n".join(profile))
    print("\nlargest relative difference frame_metrics vs the straightforward computation "
          "(eps, V, Q_sec, Q_dir of BF and B1):")
    for label, diff in diffs:
        print(f"  {label:<32} {diff:.1e}")


if __name__ == "__main__":
    main()

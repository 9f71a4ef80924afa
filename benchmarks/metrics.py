"""Benchmark: wall time of all metrics of one frame (``frame_metrics``) at 10, 30, 100 contacts.

Run: ``PYTHONPATH=src python benchmarks/metrics.py [--repeats 7]``.

Frames are realistic two-pad patch grasps (half the contacts on each finger pad, slightly varied
normals and forces, COM below the grasp axis), 8 cone edges each. Prints the median wall time (and
process CPU time, steadier on a shared machine) over ``--repeats`` interleaved rounds of:
``frame_metrics`` with its default ``include_b3=False`` and with ``include_b3=True``; a baseline
measured in the same rounds, the straightforward spec path (qhull with default options for
epsilon / V, then the 16 radial LPs and the rho_in iteration of §4.6 as written, each LP a cold
``linprog`` call, see :func:`baseline`); their ratios; and the 6D hull alone with default options
and with the certified ``Q0`` fast path. Finally the largest relative difference of the answers.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from softgrasp.contacts import ContactFrame
from softgrasp.geometry import gravity_directions
from softgrasp.metrics import SectionLP, frame_metrics, gravity_map, hull_metrics
from softgrasp.wrench import WrenchSpace, frame_wrench_space

TORQUE_SCALE = 0.05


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


def baseline(frame: ContactFrame, *, include_b3: bool = False) -> tuple[float, ...]:
    """The straightforward spec path: default-option qhull for epsilon / V, then for Q the LP path
    of spec §4.6 as written: 16 separate radial LPs and the rho_in iteration seeded with the
    support points along +-e_x, +-e_y, +-e_z and the 16 directions, every LP a cold ``linprog``."""
    space, _ = frame_wrench_space(frame, torque_scale=TORQUE_SCALE)
    hull = hull_metrics(space.wrenches, fast=False)
    spaces = [space]
    if include_b3:
        spaces.append(WrenchSpace(space.wrenches, space.owner, space.reference_point,
                                  space.torque_scale, "B3", space.contact_count))
    directions = gravity_directions(16)
    values = [hull.epsilon, hull.volume]
    for each in spaces:
        lp = SectionLP(each, gravity_map(frame.object_com, each.reference_point, TORQUE_SCALE),
                       warm_start=False)
        radial = np.array([lp.radial(d[None])[0] for d in directions])
        rho, _ = lp.inradius(np.vstack([np.eye(3), -np.eye(3), directions]))
        values += [rho * lp.scale, radial.min() * lp.scale]
    return tuple(values)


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    print(f"K = 8 edges, B1, contact-centred, L = {TORQUE_SCALE} m, {args.repeats} runs each")
    print("ours = frame_metrics (default include_b3=False; and include_b3=True); "
          "baseline = default qhull + the spec's LP path with cold linprog calls")
    header = (f"{'contacts':>8} {'ours':>9} {'baseline':>9} {'ratio':>6} | {'ours+B3':>9} "
              f"{'base+B3':>9} {'ratio':>6} | {'hull Qx':>9} {'hull Q0':>9}")
    rows: dict[str, list[str]] = {"wall": [], "cpu": []}
    diffs = []
    for count in (10, 30, 100):
        frame = patch_grasp_frame(count)
        space, _ = frame_wrench_space(frame, torque_scale=TORQUE_SCALE)
        timings = median_times((
            lambda f=frame: frame_metrics(f, torque_scale=TORQUE_SCALE),
            lambda f=frame: baseline(f),
            lambda f=frame: frame_metrics(f, torque_scale=TORQUE_SCALE, include_b3=True),
            lambda f=frame: baseline(f, include_b3=True),
            lambda w=space.wrenches: hull_metrics(w, fast=False),
            lambda w=space.wrenches: hull_metrics(w),
        ), args.repeats)
        for column, name in enumerate(("wall", "cpu")):
            fast, slow, fast_b3, slow_b3, hull_qx, hull_q0 = (t[column] for t in timings)
            rows[name].append(
                f"{count:>8} {fast:>6.1f} ms {slow:>6.1f} ms {slow / fast:>5.1f}x | "
                f"{fast_b3:>6.1f} ms {slow_b3:>6.1f} ms {slow_b3 / fast_b3:>5.1f}x | "
                f"{hull_qx:>6.1f} ms {hull_q0:>6.1f} ms")
        result = frame_metrics(frame, torque_scale=TORQUE_SCALE, include_b3=True)
        ours = (result.epsilon, result.volume, result.q_sec_uncapped, result.q_dir_uncapped,
                result.q_sec_b3_uncapped, result.q_dir_b3_uncapped)
        reference = baseline(frame, include_b3=True)
        diffs.append(max(abs(a - b) / max(abs(b), 1e-300)
                         for a, b in zip(ours, reference, strict=True)))
    for name, title in (("wall", "median wall time"), ("cpu", "median process CPU time")):
        print(f"\n{title}\n{header}")
        print("\n".join(rows[name]))
    print("\nlargest relative difference ours vs baseline (eps, V, Q_sec, Q_dir, B3 Q_sec, B3 "
          "Q_dir): " + ", ".join(f"{count} contacts {d:.1e}"
                                 for count, d in zip((10, 30, 100), diffs, strict=True)))


if __name__ == "__main__":
    main()

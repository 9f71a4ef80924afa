"""Benchmark: the two shake criteria on the same grasps (issue 15, item 4.3): the quasi-static
slip onset against DefGraspSim's contact loss on its dynamic ramp
(``docs/ground-truth.md#contact-loss``).

Run (the 50-grasp comparison, 5 objects x 10 grasps; several hours of one core, see the doc):
``PYTHONPATH=src nice -n 10 python benchmarks/criteria_comparison.py --out criteria.jsonl``
Smoke run: ``... --objects short_cylinder --grasps 1 --directions 4 12 --out /tmp/c.jsonl``

Table I against both criteria (``--table-i RUN_DIR``): RUN_DIR is a monotonicity run of the same
grasps without the shake (``softgrasp run monotonicity --objects tall_cylinder,short_cylinder,
box,sphere_flat_base,torus --grasps 10 --no-shake --out-dir RUN_DIR``; the objects in this
order, so the sampler seeds match). Each of its rows gets the linear instability of one criterion
from ``--out`` (0 where the pickup failed, censored where a direction held at the cap) and the
monotonicity analysis runs on them, once per criterion; the two averaged tables are printed and
written to ``RUN_DIR/table_i_<criterion>.json``.

Another slip onset (``--slip-onset RUN_DIR``): RUN_DIR is a monotonicity run with the shake on
the same poses (for instance ``docs/results/monotonicity-10x10-v2.1``, whose first ten grasps
per object are these); its per-direction failure accelerations, statuses and pickups replace the
slip-onset half of ``--out`` (the contact-loss half is kept) before the summary, without
simulating anything. Grasps not in RUN_DIR are dropped.

The grasps are the monotonicity experiment's candidates (its configuration's defaults:
DefGraspSim's sampler, target force F*, coarse meshes, seed 0). Each grasp is squeezed once
(from the object's rest state) and shaken from that squeezed state with both criteria. One JSON
line per grasp is appended to ``--out`` (a rerun skips the grasps already there, so the run can
be stopped and resumed). At the end, over the grasps whose pickup held: Spearman's rho between
the two linear instabilities, and per direction class the median and quartiles of the ratio
contact-loss / slip-onset of the per-direction failure accelerations: pad plane
(|d . closing axis| < 0.2), closing axis (> 0.8) and oblique (the rest).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np

from softgrasp.constants import DIRECTION_COUNT

DEFAULT_OBJECTS = ("tall_cylinder", "short_cylinder", "box", "sphere_flat_base", "torus")


def _object(row: dict) -> str:
    """The object of a criteria row (its task id is ``<object>-g<index>``)."""
    return row["task_id"].rsplit("-g", 1)[0]


def shaken(task, directions, time_step: float) -> dict:
    from softgrasp.experiments.evaluate import load_mesh, settled_object
    from softgrasp.fem.material import Material
    from softgrasp.geometry.directions import gravity_directions
    from softgrasp.sim.model import SimModel
    from softgrasp.sim.protocols import ProtocolSqueeze, defgraspsim_target_force
    from softgrasp.sim.scene import Grasp, Gripper, Scene
    from softgrasp.sim.settings import SolverSettings
    from softgrasp.sim.shake import shake_test

    p = task.payload
    mesh = load_mesh(p.source, p.resolution)
    material = Material(**dataclasses.asdict(p.material))
    grasp = Grasp.from_pose(p.pose, grasp_id=p.grasp_index)
    settings = SolverSettings(friction=p.metrics.friction)
    target = p.squeeze.target_force or defgraspsim_target_force(mesh, material,
                                                                p.metrics.friction)
    model = SimModel(Scene(mesh, material, grasp, Gripper()), settings.model_settings)
    settled = settled_object(mesh, material, settings)
    squeezed = ProtocolSqueeze(target_force=target, steps=p.squeeze.steps, settle=False).squeeze(
        model, settled.state(model), options=settings.solve_options)
    table = gravity_directions(16)[directions]
    row = {"task_id": task.task_id, "vertex_count": mesh.vertex_count,
           "directions": list(directions),
           "closing_axis_dot": (table @ model.closing_axis).tolist()}
    for criterion in ("slip-onset", "contact-loss"):
        wall = time.perf_counter()
        result = shake_test(model, squeezed.state, squeeze_force=squeezed.force,
                            control=squeezed.control, options=settings.solve_options,
                            directions=table, criterion=criterion, time_step=time_step).result
        row[criterion] = {"failure": result.failure_accelerations.tolist(),
                          "statuses": [str(s) for s in result.statuses],
                          "modes": [str(m) for m in result.failure_modes],
                          "mean": result.mean, "pickup": bool(result.pickup_success),
                          "cpu_s": result.cpu_time_s, "wall_s": time.perf_counter() - wall}
    return row


def summary(rows: list[dict]) -> None:
    from scipy.stats import spearmanr

    held = [r for r in rows if r["slip-onset"]["pickup"] and r["contact-loss"]["pickup"]]
    print(f"{len(rows)} grasps, {len(held)} with a pickup that held under both criteria")
    if len(held) >= 3:
        rho = spearmanr([r["slip-onset"]["mean"] for r in held],
                        [r["contact-loss"]["mean"] for r in held]).statistic
        print(f"Spearman rho (linear instability, slip onset vs contact loss): {rho:.3f}")
    per_object: dict[str, list[dict]] = {}
    for r in held:
        per_object.setdefault(_object(r), []).append(r)
    within = {}
    for name, mine in per_object.items():
        if len(mine) >= 3:
            within[name] = spearmanr([r["slip-onset"]["mean"] for r in mine],
                                     [r["contact-loss"]["mean"] for r in mine]).statistic
            ratio = np.median([r["contact-loss"]["mean"] / r["slip-onset"]["mean"]
                               for r in mine if r["slip-onset"]["mean"] > 0])
            print(f"  {name}: {len(mine)} grasps, Spearman {within[name]:.3f}, "
                  f"contact loss / slip onset per grasp, median {ratio:.2f}")
    if within:
        print(f"Spearman within an object, mean over {len(within)} objects: "
              f"{np.mean(list(within.values())):.3f}")
    classes: dict[str, list[float]] = {"pad plane": [], "closing axis": [], "oblique": []}
    for r in held:
        for dot, slip, loss in zip(r["closing_axis_dot"], r["slip-onset"]["failure"],
                                   r["contact-loss"]["failure"], strict=True):
            if slip <= 0:
                continue
            name = ("pad plane" if abs(dot) < 0.2 else "closing axis" if abs(dot) > 0.8
                    else "oblique")
            classes[name].append(loss / slip)
    for name, ratios in classes.items():
        if ratios:
            q = np.percentile(ratios, [25, 50, 75])
            print(f"contact loss / slip onset, {name:12s}: median {q[1]:.2f} "
                  f"(quartiles {q[0]:.2f}-{q[2]:.2f}, {len(ratios)} directions)")
    cpu = {c: sum(r[c]["cpu_s"] for r in rows) / max(1, len(rows))
           for c in ("slip-onset", "contact-loss")}
    print(f"mean CPU per grasp: slip onset {cpu['slip-onset']:.0f} s, contact loss "
          f"{cpu['contact-loss']:.0f} s")


def with_slip_onset_of(run_dir: Path, rows: list[dict]) -> list[dict]:
    """``rows`` with the slip-onset half taken from the monotonicity run ``run_dir``."""
    from softgrasp.experiments.results import read_results

    theirs = {r["task_id"]: r for r in read_results(run_dir)}
    out = []
    for row in rows:
        other = theirs.get(row["task_id"])
        if other is None or other.get("status") != "ok":
            continue
        held = bool(other["pickup_success"])
        failure = [float(other[f"failure_accel_{i:02d}_m_s2"]) for i in row["directions"]]
        statuses = str(other.get("shake_statuses") or "").split(";")
        out.append({**row, "slip-onset": {
            "failure": failure, "statuses": [statuses[i] for i in row["directions"]]
            if len(statuses) == DIRECTION_COUNT else [], "modes": [], "pickup": held,
            "mean": float(other["linear_instability_m_s2"]) if held else 0.0,
            "cpu_s": float(other.get("shake_cpu_time_s") or "nan"), "wall_s": math.nan}})
    print(f"slip onset from {run_dir}: {len(out)} of {len(rows)} grasps")
    before = {r["task_id"]: r["slip-onset"] for r in rows}
    both = [r for r in out if r["slip-onset"]["pickup"] and before[r["task_id"]]["pickup"]]
    changes: dict[str, list[float]] = {}
    for r in both:
        changes.setdefault(_object(r), []).append(
            r["slip-onset"]["mean"] / before[r["task_id"]]["mean"] - 1)
    for name, mine in changes.items():
        print(f"  {name}: mean against --out's slip onset, median change {np.median(mine):+.1%} "
              f"({min(mine):+.1%} .. {max(mine):+.1%})")
    if len(both) >= 3:
        from scipy.stats import spearmanr

        rho = spearmanr([r["slip-onset"]["mean"] for r in both],
                        [before[r["task_id"]]["mean"] for r in both]).statistic
        print(f"  Spearman against --out's slip onset, {len(both)} grasps held in both: "
              f"{rho:.3f}")
    return out


def table_i(run_dir: Path, rows: dict[str, dict]) -> None:
    """Table I of the metrics of ``run_dir`` against each criterion's linear instability."""
    from softgrasp.experiments.config import load_config
    from softgrasp.experiments.monotonicity import GROUND_TRUTH, analyse
    from softgrasp.experiments.results import read_results
    from softgrasp.ground_truth import is_censored

    config = load_config(run_dir / "config.toml")
    metrics = read_results(run_dir)
    missing = sorted(r["task_id"] for r in metrics if r["task_id"] not in rows)
    if missing:
        raise SystemExit(f"{len(missing)} grasps of {run_dir} are not in the criteria file "
                         f"(first: {missing[0]}); run the comparison on the same grasps")
    for criterion in ("slip-onset", "contact-loss"):
        joined = []
        for r in metrics:
            truth = rows[r["task_id"]][criterion]
            statuses = truth["statuses"] if truth["pickup"] else []
            joined.append({**r, GROUND_TRUTH: float(truth["mean"]) if truth["pickup"] else 0.0,
                           "pickup_success": bool(truth["pickup"]),
                           "shake_statuses": ";".join(statuses),
                           "ground_truth_censored": any(map(is_censored, statuses))})
        analysis = analyse(joined, config)
        summary = analysis.summary
        print(f"\nTable I against {criterion}: {summary['grasps_scored']} grasps scored, "
              f"{summary['grasps_censored']} censored, held per object "
              f"{summary['held_per_object']}")
        for title, table in analysis.tables[:2]:
            print(title)
            for t in table:
                print(f"  {t['metric']:24s} objects {t['objects']}  Spearman {t['spearman']:+.3f}"
                      f"  Kendall {t['kendall']:+.3f}  Mon_s {t['p2_mon_signed']:+.3f}"
                      f"  censored Kendall {t['kendall_censored']:+.3f}")
        out = run_dir / f"table_i_{criterion}.json"
        out.write_text(json.dumps({"criterion": criterion, "summary": summary,
                                   "per_object": analysis.tables[2][1]}, indent=1,
                                  default=float))
        print(f"written: {out}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", nargs="+", default=list(DEFAULT_OBJECTS))
    parser.add_argument("--grasps", type=int, default=10, help="grasps per object")
    parser.add_argument("--directions", type=int, nargs="+", default=list(range(16)))
    parser.add_argument("--time-step", type=float, default=2e-3, help="contact-loss dt [s]")
    parser.add_argument("--out", type=Path, required=True, help="JSON lines, appended")
    parser.add_argument("--table-i", type=Path, metavar="RUN_DIR",
                        help="only Table I of RUN_DIR's metrics against both criteria in --out")
    parser.add_argument("--slip-onset", type=Path, metavar="RUN_DIR",
                        help="only the summary, with the slip onset of the monotonicity run "
                             "RUN_DIR (same poses) in place of --out's")
    args = parser.parse_args()
    if args.slip_onset is not None or args.table_i is not None:
        rows = [json.loads(line) for line in args.out.read_text().splitlines()]
        if args.slip_onset is not None:
            summary(with_slip_onset_of(args.slip_onset, rows))
        else:
            table_i(args.table_i, {r["task_id"]: r for r in rows})
        return
    from softgrasp.experiments.config import ExperimentConfig
    from softgrasp.experiments.evaluate import candidate_tasks
    from softgrasp.sim import configure_threads

    configure_threads()
    config = ExperimentConfig(name="monotonicity", objects=tuple(args.objects),
                              grasps_per_object=args.grasps)
    done = {}
    if args.out.exists():
        for line in args.out.read_text().splitlines():
            row = json.loads(line)
            done[row["task_id"]] = row
    for task in candidate_tasks(config, None):
        if task.task_id in done:
            continue
        try:
            row = shaken(task, args.directions, args.time_step)
        except Exception as error:  # a failed squeeze is a row, not the end of the run
            print(f"{task.task_id}: {type(error).__name__}: {error}", flush=True)
            continue
        done[task.task_id] = row
        with args.out.open("a") as out:
            out.write(json.dumps(row) + "\n")
        print(f"{task.task_id}: slip onset {row['slip-onset']['mean']:.2f}, contact loss "
              f"{row['contact-loss']['mean']:.2f} m/s^2 ({row['slip-onset']['cpu_s']:.0f} + "
              f"{row['contact-loss']['cpu_s']:.0f} s CPU)", flush=True)
    summary(list(done.values()))


if __name__ == "__main__":
    main()

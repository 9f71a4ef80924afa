"""The budget study of ``docs/metrics.md#default-budget``: ranking, mesh convergence, cost.

Run (one process each; the squeezes are the slow part and are saved, so the metric steps can be
repeated without simulating again)::

    PYTHONPATH=src python benchmarks/budget_study.py squeeze-ranking  [--out runs/budget-study]
    PYTHONPATH=src python benchmarks/budget_study.py squeeze-convergence [--out ...]
    PYTHONPATH=src python benchmarks/budget_study.py ranking     [--out ...]
    PYTHONPATH=src python benchmarks/budget_study.py convergence [--out ...]

``squeeze-ranking`` re-simulates the squeezes of the committed 600-grasp run
(``docs/results/monotonicity-10x60``: the same ``configs/monotonicity.toml`` and seeds, hence the
same grasps, which it checks against the committed poses) with the experiment's own
:func:`~softgrasp.experiments.evaluate.evaluate_grasp` (shake off) and saves each trajectory.
``ranking`` computes every candidate budget's metrics (:data:`CANDIDATES` and B3) at the target
frame of those trajectories and correlates them per object with the committed ground truth,
with the analysis' own :func:`~softgrasp.metrics.protocol_p2`, averaged over the objects with
at least ``MIN_HELD`` held grasps (the analysis' second average). ``squeeze-convergence``
squeezes the first four grasps of three objects (sampled on the coarse mesh) at the four
catalogue resolutions with the coarse mesh's target force, and ``convergence`` tabulates the
metrics per resolution, their relative changes and the hull's CPU time. Both cache the metric
values next to the squeeze log.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import statistics
import sys
import time
import warnings
from importlib import resources
from pathlib import Path

import numpy as np

from softgrasp.contacts import Trajectory
from softgrasp.errors import ContactDataWarning, SoftGraspError
from softgrasp.experiments.config import load_config
from softgrasp.experiments.evaluate import candidate_tasks, evaluate_grasp
from softgrasp.experiments.monotonicity import GROUND_TRUTH, MIN_HELD
from softgrasp.experiments.results import read_results
from softgrasp.experiments.runner import Task
from softgrasp.metrics import gravity_quality, hull_metrics, protocol_p2
from softgrasp.wrench import (
    WrenchSpace,
    contact_wrenches,
    finger_scales,
    prepare_contacts,
    reference_point_of,
)

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "docs" / "results" / "monotonicity-10x60"
CONFIG = Path(str(resources.files("softgrasp") / "configs" / "monotonicity.toml"))
CONVERGENCE_OBJECTS = ("tall_cylinder", "box", "pear")
CONVERGENCE_GRASPS = 4
RESOLUTIONS = ("coarse", "medium", "fine", "timing")


def _squeeze(tasks: list[Task], out: Path, log_name: str) -> None:
    """Evaluate each task (shake off, B1 only) and keep its trajectory; resumable."""
    (out / "trajectories").mkdir(parents=True, exist_ok=True)
    log = out / log_name
    done = set()
    if log.exists():
        done = {json.loads(line)["task_id"] for line in log.read_text().splitlines() if line}
    start = time.perf_counter()
    for number, task in enumerate(tasks):
        if task.task_id in done:
            continue
        payload = dict(task.payload)
        payload["shake"] = dict(payload["shake"], enabled=False)
        payload["metrics"] = dict(payload["metrics"], include_b3=False)
        payload["trajectory_path"] = str(out / "trajectories" / f"{task.task_id}.h5")
        entry = {"task_id": task.task_id}
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ContactDataWarning)
                row = evaluate_grasp(Task(task.task_id, payload))
            entry.update({k: row[k] for k in ("target_frame", "q_sec_b1_n", "epsilon_b1_n",
                                              "contact_count", "vertex_count",
                                              "squeeze_wall_time_s")})
            entry["status"] = "ok"
        except SoftGraspError as error:
            entry.update(status="error", message=str(error))
        with log.open("a") as stream:
            stream.write(json.dumps(entry) + "\n")
        print(f"[{number + 1}/{len(tasks)}] {task.task_id} {entry['status']} "
              f"({time.perf_counter() - start:.0f} s)", flush=True)


def squeeze_ranking(out: Path) -> None:
    config = load_config(CONFIG)
    tasks = candidate_tasks(config, None)
    committed = {r["task_id"]: r for r in read_results(COMMITTED)}
    for task in tasks:  # the same grasps as the committed run, or stop
        pose = np.array(task.payload["pose"])
        if not np.allclose(pose, committed[task.task_id]["pose"], rtol=0, atol=1e-12):
            sys.exit(f"{task.task_id}: pose differs from the committed run")
    print(f"{len(tasks)} tasks, poses equal to the committed run", flush=True)
    _squeeze(tasks, out, "ranking.jsonl")


def convergence_tasks() -> list[Task]:
    """The first CONVERGENCE_GRASPS grasps of each object, sampled on the coarse mesh (as in
    the 600-grasp run), at every resolution; the target force is the coarse mesh's F*."""
    from softgrasp.experiments.evaluate import load_mesh
    from softgrasp.fem.material import Material
    from softgrasp.sim.protocols import defgraspsim_target_force

    config = load_config(CONFIG)
    config = dataclasses.replace(config, objects=CONVERGENCE_OBJECTS,
                                 grasps_per_object=CONVERGENCE_GRASPS)
    tasks = []
    for task in candidate_tasks(config, None):
        p = task.payload
        target = defgraspsim_target_force(load_mesh(p["source"], "coarse"),
                                          Material(**p["material"]),
                                          float(p["metrics"]["friction"]))
        for resolution in RESOLUTIONS:
            payload = dict(p, resolution=resolution,
                           squeeze=dict(p["squeeze"], target_force=target))
            tasks.append(Task(f"{task.task_id}-{resolution}", payload))
    return tasks


def squeeze_convergence(out: Path) -> None:
    _squeeze(convergence_tasks(), out, "convergence.jsonl")


def kernel_scales(points: np.ndarray, forces: np.ndarray, kappa: float = 0.6) -> np.ndarray:
    """The rejected candidate BP for one finger: n_j times the Gaussian-smoothed normal force
    (width kappa x the force-weighted RMS radius of the patch), i.e. smoothed pressure x area."""
    centre = forces @ points / forces.sum()
    radius = math.sqrt(forces @ np.sum((points - centre) ** 2, axis=1) / forces.sum())
    if radius == 0:
        return np.full(len(forces), forces.sum())
    gaps = np.sum((points[:, None] - points[None]) ** 2, axis=2)
    kernel = np.exp(-0.5 * gaps / (kappa * radius) ** 2)
    return len(forces) * (kernel @ forces) / kernel.sum(axis=1)


def _per_finger(prepared, rule) -> np.ndarray:
    scales = np.zeros(prepared.contact_count)
    for finger in np.unique(prepared.finger_ids):
        mine = prepared.finger_ids == finger
        scales[mine] = rule(prepared.points[mine], prepared.normal_forces[mine])
    return scales


CANDIDATES = {  # name -> s_i of the prepared contacts (each an L1 union of scaled cones)
    "B1": lambda c: c.normal_forces,
    "BN": lambda c: c.contact_count * c.normal_forces,
    "BF": lambda c: finger_scales(c.normal_forces, c.finger_ids),
    "B2": lambda c: np.full(c.contact_count, c.normal_forces.sum()),
    "F^0 (B2/finger)": lambda c: _per_finger(c, lambda x, f: np.full(len(f), f.sum())),
    "F^0.25": lambda c: _per_finger(c, lambda x, f: f.sum() * (len(f) * f / f.sum()) ** 0.25),
    "F^0.35": lambda c: _per_finger(c, lambda x, f: f.sum() * (len(f) * f / f.sum()) ** 0.35),
    "BP (kernel 0.6)": lambda c: _per_finger(c, kernel_scales),
}
"""The budgets compared; BF is F^0.5. B3 (per-contact limits, LPs) is added separately."""


def frame_values(frame, torque_scale: float) -> dict[str, float]:
    """epsilon, volume, Q_sec and Q_dir (uncapped) and the hull's CPU time of every candidate."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ContactDataWarning)
        prepared = prepare_contacts(frame)
    values: dict[str, float] = {"contacts": prepared.contact_count}
    if prepared.contact_count == 0:
        return values
    p = reference_point_of(prepared.points, prepared.normal_forces, frame.object_com, "contacts")
    gravity = {"com": frame.object_com, "mass": frame.object_mass}
    for name, rule in CANDIDATES.items():
        space = contact_wrenches(prepared.points, prepared.normals, rule(prepared),
                                 torque_scale=torque_scale, reference_point=p,
                                 lateral_axis=frame.lateral_axis, budget="B1")
        start = time.process_time()
        hull = hull_metrics(space.wrenches)
        values[f"{name}|hull_cpu_s"] = time.process_time() - start
        q = gravity_quality(space, hull=hull, **gravity)
        values.update({f"{name}|epsilon": hull.epsilon, f"{name}|volume": hull.volume,
                       f"{name}|q_sec": q.q_sec_uncapped, f"{name}|q_dir": q.q_dir_uncapped,
                       f"{name}|q_sec_capped": q.q_sec})
        if name == "B1":
            b3 = gravity_quality(WrenchSpace(space.wrenches, space.owner, p, torque_scale, "B3",
                                             space.contact_count), **gravity)
            values.update({"B3|q_sec": b3.q_sec_uncapped, "B3|q_dir": b3.q_dir_uncapped,
                           "B3|q_sec_capped": b3.q_sec})
    return values


def _target_values(out: Path, log_name: str) -> dict[str, dict[str, float]]:
    """frame_values at the target frame of every squeezed task (cached next to the log)."""
    cache = out / log_name.replace(".jsonl", "-metrics.json")
    if cache.exists() and cache.stat().st_mtime > (out / log_name).stat().st_mtime:
        return json.loads(cache.read_text())
    rows = {}
    for line in (out / log_name).read_text().splitlines():
        entry = json.loads(line)
        if entry["status"] != "ok" or entry["target_frame"] < 0:
            continue
        trajectory = Trajectory.load(out / "trajectories" / f"{entry['task_id']}.h5")
        rows[entry["task_id"]] = frame_values(trajectory.frames[entry["target_frame"]],
                                              trajectory.torque_scale)
        # logs written before the budget was in the column names call it q_sec_n
        rows[entry["task_id"]]["B1|q_sec_run"] = entry.get("q_sec_b1_n", entry.get("q_sec_n"))
    cache.write_text(json.dumps(rows))
    return rows


def ranking(out: Path) -> None:
    values = _target_values(out, "ranking.jsonl")
    committed = [r for r in read_results(COMMITTED) if r["status"] == "ok"
                 and r.get(GROUND_TRUTH) is not None and math.isfinite(r[GROUND_TRUTH])
                 and r["task_id"] in values and "B1|q_sec" in values[r["task_id"]]]
    drift = [abs(values[r["task_id"]]["B1|q_sec"] / r["q_sec_b1_uncapped_n"] - 1)
             for r in committed if r["q_sec_b1_uncapped_n"] > 0]
    print(f"{len(values)} re-simulated grasps, {len(committed)} with a ground truth; Q_sec (B1) "
          f"re-simulated / committed - 1: median {statistics.median(drift):.1e}, max "
          f"{max(drift):.1e}")
    capped = sum(r["q_sec_b3_n"] < r["q_sec_b3_uncapped_n"] for r in committed)
    print(f"B3 Q_sec at the m g r_K cap in the committed run: {capped} of {len(committed)}")
    objects: dict[str, list] = {}
    for r in committed:
        objects.setdefault(r["object"], []).append(r)
    supported = [o for o, g in objects.items() if sum(r[GROUND_TRUTH] > 0 for r in g) >= MIN_HELD]
    print(f"\nmean over the {len(supported)} objects with >= {MIN_HELD} held grasps "
          "(P2 at the target force, as in the analysis); uncapped values")
    print(f"{'budget':<18} {'metric':<7} {'Spearman':>8} {'Kendall':>8}   "
          + " ".join(f"{o[:6]:>6}" for o in supported))
    names = [*CANDIDATES, "B3"]
    for name in names:
        for metric in ("q_sec", "q_dir", "epsilon", "volume"):
            key = f"{name}|{metric}"
            if key not in values[committed[0]["task_id"]]:
                continue
            metric_values, truth = {}, {}
            for o in supported:
                m = np.array([values[r["task_id"]].get(key, math.nan) for r in objects[o]])
                t = np.array([r[GROUND_TRUTH] for r in objects[o]])
                keep = np.isfinite(m)
                metric_values[o], truth[o] = m[keep], t[keep]
            p2 = protocol_p2(metric_values, truth, bootstrap=0)
            print(f"{name:<18} {metric:<7} {p2.mean_spearman:>8.3f} {p2.mean_kendall:>8.3f}   "
                  + " ".join(f"{p2.per_object[o].correlations.spearman:>6.2f}"
                             for o in supported))


def convergence(out: Path) -> None:
    values = _target_values(out, "convergence.jsonl")
    grasps = sorted({task_id.rsplit("-", 1)[0] for task_id in values})
    for name in ("B1", "BF", "B3"):
        for metric in ("q_sec", "epsilon"):
            key = f"{name}|{metric}"
            if not any(key in v for v in values.values()):
                continue
            print(f"\n{key} [N] " + " ".join(f"{r:>8}" for r in RESOLUTIONS) + "  contacts")
            for grasp in grasps:
                row = [values.get(f"{grasp}-{r}", {}) for r in RESOLUTIONS]
                print(f"  {grasp:<20} " + " ".join(f"{v.get(key, math.nan):>8.4g}" for v in row)
                      + "  " + ",".join(str(int(v.get("contacts", 0))) for v in row))
    print("\nrelative change between resolutions over the grasps with Q_sec > 0: median / max")
    print(f"{'budget':<18} {'metric':<7} {'medium->fine':>13} {'fine->timing':>13} "
          f"{'medium->timing':>15} {'hull CPU ms at timing: median / max':>36}")
    for name in [*CANDIDATES, "B3"]:
        for metric in ("q_sec", "epsilon"):
            key = f"{name}|{metric}"
            changes: list[list[float]] = [[], [], []]
            for grasp in grasps:
                v = [values.get(f"{grasp}-{r}", {}).get(key, math.nan) for r in RESOLUTIONS]
                if not np.all(np.isfinite(v)) or min(v) <= 0:
                    continue
                for slot, (a, b) in enumerate(((1, 2), (2, 3), (1, 3))):
                    changes[slot].append(abs(v[b] / v[a] - 1))
            if not changes[0]:
                continue
            times = [values[f"{g}-timing"].get(f"{name}|hull_cpu_s", math.nan) * 1e3
                     for g in grasps if f"{g}-timing" in values]
            cost = (f"{np.nanmedian(times):>10.0f} / {np.nanmax(times):<6.0f}"
                    if np.isfinite(times).any() else "")
            print(f"{name:<18} {metric:<7} "
                  + " ".join(f"{np.median(c):>6.1%} {max(c):>6.1%}" for c in changes)
                  + f"   {cost}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("step", choices=("squeeze-ranking", "squeeze-convergence", "ranking",
                                         "convergence"))
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "budget-study")
    args = parser.parse_args()
    {"squeeze-ranking": squeeze_ranking, "squeeze-convergence": squeeze_convergence,
     "ranking": ranking, "convergence": convergence}[args.step](args.out)


if __name__ == "__main__":
    main()

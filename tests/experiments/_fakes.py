"""Fake per-grasp evaluations and simulations for fast orchestration tests (no simulator)."""

from __future__ import annotations

import dataclasses
from importlib import resources
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from softgrasp.errors import SolverDivergedError


def fake_evaluate(task, *, call_log=None, crash_on=None):
    """A result row shaped like evaluate_grasp's, from the task id alone; grasp 1 of every object
    diverges, task ``crash_on`` raises a non-softgrasp error (stands in for a crash). Each call
    is appended to ``call_log``."""
    if call_log:
        with open(call_log, "a") as stream:
            stream.write(task.task_id + "\n")
    p = task.payload
    if crash_on == task.task_id:
        raise RuntimeError("simulated crash")
    if p.grasp_index == 1:
        raise SolverDivergedError("no equilibrium", step=2, residual=1e-2, iterations=50)
    rng = np.random.default_rng([p.sampler_seed, p.grasp_index])
    quality = float(rng.uniform(0.1, 1.0))
    truth = 50 * quality + float(rng.normal(0, 3))
    levels = p.squeeze.force_levels or [2.0 * (i + 1) / p.squeeze.steps
                                         for i in range(p.squeeze.steps)]
    ramp = np.linspace(0.2, 1.0, len(levels))
    weight = 1.2
    row = {"object": p.object, "grasp_index": p.grasp_index,
           "resolution": p.resolution, "source": p.source,
           "sampler_seed": p.sampler_seed, "pose": p.pose, "vertex_count": 400,
           "tet_count": 1400, "object_mass_kg": weight / 9.81, "weight_n": weight,
           "target_force_n": levels[-1], "target_frame": len(levels) - 1,
           "reached_force_n": levels[-1], "grip_force_n": levels[-1] / 2, "budget": "BF",
           "force_closure": True, "hull_status": "force_closure",
           "q_sec_b3_n": min(weight, 2 * quality),
           "q_dir_b3_n": min(weight, 2.1 * quality), "q_sec_b3_uncapped_n": 2 * quality,
           "q_dir_b3_uncapped_n": 2.1 * quality, "contact_count": 20, "finger_count": 2,
           "curve_force_n": list(levels), "curve_grip_force_n": [f / 2 for f in levels],
           "curve_q_sec_b3_n": np.minimum(weight, 2 * quality * ramp).tolist(),
           "curve_q_dir_b3_n": np.minimum(weight, 2.1 * quality * ramp).tolist(),
           "curve_finger_count": [2] * len(levels),
           "linear_instability_m_s2": truth, "min_failure_accel_m_s2": truth / 2,
           "pickup_success": True, "squeeze_wall_time_s": 1.0, "metrics_wall_time_s": 0.1,
           "shake_wall_time_s": 5.0, "metric_wall_time_s": 1.1, "newton_iterations_total": 10,
           "trajectory": ""}
    for tag, scale in (("bf", 1.5), ("b1", 0.2)):   # the default budget BF and the paper's B1
        q = scale * quality
        row.update({f"epsilon_{tag}_n": 0.5 * q, f"volume_{tag}_n6": 1e-3 * q ** 6,
                    f"q_sec_{tag}_n": min(weight, q), f"q_dir_{tag}_n": min(weight, 1.05 * q),
                    f"q_sec_{tag}_uncapped_n": q, f"q_dir_{tag}_uncapped_n": 1.05 * q,
                    f"curve_epsilon_{tag}_n": (0.5 * q * ramp).tolist(),
                    f"curve_volume_{tag}_n6": (1e-3 * (q * ramp) ** 6).tolist(),
                    f"curve_q_sec_{tag}_n": np.minimum(weight, q * ramp).tolist(),
                    f"curve_q_dir_{tag}_n": np.minimum(weight, 1.05 * q * ramp).tolist()})
    row["curve_q_sec_bf_uncapped_n"] = (1.5 * quality * ramp).tolist()
    row.update({f"radial_load_{j:02d}_n": 0.2 * quality * (1 + 0.1 * (j % 3))
                for j in range(16)})
    row.update({f"failure_accel_{j:02d}_m_s2": truth for j in range(16)})
    return row


def example_trajectory():
    from softgrasp.contacts import Trajectory

    return Trajectory.load(str(resources.files("softgrasp") / "data" / "example_trajectory.npz"))


def fake_simulate(mesh, material, grasp, *, target_force, steps, levels, settings=None,
                  shake=False, max_acceleration=50.0, resolution=0.5, relative_resolution=0.0,
                  criterion="slip-onset", time_step=2e-3, ladder=(), callback=None,
                  settle_cache=None):
    """Every other frame of the shipped example trajectory (10 frames, total squeeze force
    2..20 N) with the mesh at rest as its positions, and a fake shake result."""
    full = example_trajectory()
    trajectory = dataclasses.replace(  # every other frame: total squeeze force 2, 4, ..., 20 N
        full, frames=full.frames[1::2],
        scalars={k: np.asarray(v)[1::2] for k, v in full.scalars.items()})
    count = len(trajectory)
    applied = 2 * np.asarray(trajectory.grip_force)
    fields = {"positions": np.repeat(np.asarray(mesh.rest_positions)[None], count, axis=0)}
    trajectory = dataclasses.replace(
        trajectory, scalars={**trajectory.scalars, "applied_force_n": applied,
                             "newton_iterations": np.full(count, 3)}, fields=fields)
    for index in range(count):
        if callback is not None:
            callback(index, None, {})
    truth = None
    if shake:
        accelerations = np.linspace(5.0, max(ladder) if ladder else max_acceleration, 16)
        truth = SimpleNamespace(failure_accelerations=accelerations,
                                mean=float(accelerations.mean()),
                                minimum=float(accelerations.min()), pickup_success=True,
                                statuses=["slipped"] * 16, cpu_time_s=0.25)
    return trajectory, truth


def fake_evaluate_grasp(task):
    """evaluate_grasp with the fake simulation (module-level, so picklable)."""
    from softgrasp.experiments.evaluate import evaluate_grasp

    return evaluate_grasp(task, simulate=fake_simulate)


def read_log(path) -> list[str]:
    path = Path(path)
    return path.read_text().split() if path.exists() else []

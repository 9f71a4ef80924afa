"""Fake evaluations with damage measures, saved deformed trajectories and a fake pickup, for
the plan, planning and report tests (no simulator)."""

import numpy as np
from _fakes import fake_evaluate


def damaged_evaluate(task):
    """fake_evaluate plus damage measures that grow with the grasp index."""
    row = fake_evaluate(task)
    g = task.payload.grasp_index
    row.update({"peak_von_mises_pa": 1000.0 * (g + 1), "mean_von_mises_pa": 300.0 * (g + 1),
                "max_deformation_m": 1e-4 * (g + 1), "mean_deformation_m": 3e-5 * (g + 1),
                "strain_energy_j": 1e-5 * (g + 1)})
    return row


def fake_pickup(task):
    """Grasp 0 drops the object, every other grasp holds it."""
    g = task.payload.grasp_index
    return {"object": task.payload.object, "grasp_index": g, "pickup_success": g != 0,
            "pickup_reason": "lost_contact" if g == 0 else "ok", "target_force_n": 2.0}


STRETCH = 0.01


def stretched_evaluate(task):
    """damaged_evaluate plus a saved two-frame trajectory: the mesh stretched uniformly by
    STRETCH about its centre of volume at the target frame, 1 kPa in every element."""
    from pathlib import Path

    from softgrasp.contacts import ContactFrame, Trajectory
    from softgrasp.experiments.evaluate import load_mesh

    row = damaged_evaluate(task)
    mesh = load_mesh(task.payload.source, task.payload.resolution)
    c = mesh.rest_center_of_volume
    rest = np.asarray(mesh.rest_positions)
    positions = np.stack([rest, c + (1 + STRETCH) * (rest - c)])
    frames = tuple(ContactFrame(time=float(t), points=[[0.02, 0, 0], [-0.02, 0, 0]],
                                normals=[[-1.0, 0, 0], [1.0, 0, 0]], normal_forces=[1.0, 1.0],
                                finger_ids=[0, 1], object_com=c, object_mass=0.1,
                                grip_force=1.0) for t in range(2))
    path = Path(task.payload.trajectory_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    Trajectory(frames, torque_scale=0.05, fields={
        "positions": positions, "von_mises": np.full((2, mesh.tet_count), 1000.0),
        "strain_energy": np.zeros((2, mesh.tet_count))}).save(path)
    row.update({"trajectory": str(Path("trajectories") / path.name), "target_frame": 1})
    return row

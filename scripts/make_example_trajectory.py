"""Write the example trajectory shipped with softgrasp (``src/softgrasp/data/``).

It is an analytic two-pad grasp, not a simulation: a 3 cm x 10 cm soft cylinder (0.283 kg at
1000 kg/m^3) squeezed between two flat pads along x, the grip force rising from 0.5 N to 10 N per
finger in 20 steps. Each pad's contact patch is an ellipse (semi-axes a along y, 1.6 a along the
cylinder axis z) that grows like Hertz contact, a = 4 mm * (F / 1 N)^(1/3), sampled on a 2.5 mm
grid; the pressure is Hertzian, p ~ sqrt(1 - r^2), scaled so each pad's forces sum to F. The centre
of mass sits 8 mm below the grasp axis, so gravity puts a torque on the grasp. Normals are the pad
normals; the friction forces are zero (the pads only squeeze).

Run: ``python scripts/make_example_trajectory.py [OUT]``; the test suite checks that it reproduces
the shipped file.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from softgrasp.contacts import ContactFrame, Trajectory

RADIUS, HEIGHT, DENSITY = 0.03, 0.10, 1000.0
GRID_SPACING = 0.0025
COM_OFFSET = np.array([0.0, 0.0, -0.008])
FORCES = np.linspace(0.5, 10.0, 20)


def patch(force: float, side: int) -> tuple[np.ndarray, np.ndarray]:
    """Points (k, 3) and forces (k,) of one pad's patch; side -1 = left (x < 0), +1 = right."""
    a = 0.004 * force ** (1.0 / 3.0)
    b = 1.6 * a
    ny, nz = int(np.ceil(a / GRID_SPACING)), int(np.ceil(b / GRID_SPACING))
    y, z = np.meshgrid(np.arange(-ny, ny + 1) * GRID_SPACING, np.arange(-nz, nz + 1) * GRID_SPACING,
                       indexing="ij")
    rho2 = (y / a) ** 2 + (z / b) ** 2
    inside = rho2 < 1.0
    weights = np.sqrt(1.0 - rho2[inside])
    indentation = 0.5 * a**2 / RADIUS  # flattening depth of the cylinder under the pad
    x = side * (RADIUS - indentation)
    points = np.column_stack([np.full(inside.sum(), x), y[inside], z[inside]])
    return points, force * weights / weights.sum()


def build_example_trajectory() -> Trajectory:
    """The analytic example trajectory (deterministic)."""
    mass = DENSITY * np.pi * RADIUS**2 * HEIGHT
    frames = []
    for step, force in enumerate(FORCES):
        left_points, left_forces = patch(force, -1)
        right_points, right_forces = patch(force, +1)
        points = np.vstack([left_points, right_points])
        normals = np.vstack([np.tile([1.0, 0.0, 0.0], (len(left_points), 1)),
                             np.tile([-1.0, 0.0, 0.0], (len(right_points), 1))])
        frames.append(ContactFrame(
            time=0.05 * step,
            points=points,
            normals=normals,
            normal_forces=np.concatenate([left_forces, right_forces]),
            finger_ids=np.repeat([0, 1], [len(left_points), len(right_points)]),
            object_com=COM_OFFSET,
            object_mass=mass,
            grip_force=force,
            friction_forces=np.zeros((len(points), 3)),
            closing_axis=np.array([1.0, 0.0, 0.0]),
            lateral_axis=np.array([0.0, 1.0, 0.0]),
        ))
    return Trajectory(
        frames=tuple(frames),
        torque_scale=float(np.hypot(RADIUS, HEIGHT / 2)),
        scalars={"finger_force_left_n": FORCES, "finger_force_right_n": FORCES},
        metadata={
            "source": "analytic two-pad grasp (Hertz-like elliptical patches), not a simulation",
            "script": "scripts/make_example_trajectory.py",
            "object": "cylinder R=0.03 m H=0.10 m",
            "density_kg_m3": DENSITY,
        },
    )


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    default = Path(__file__).resolve().parents[1] / "src/softgrasp/data/example_trajectory.npz"
    out = Path(argv[0]) if argv else default
    trajectory = build_example_trajectory()
    trajectory.save(out)
    counts = [f.contact_count for f in trajectory.frames]
    print(f"wrote {out}: {len(trajectory)} frames, {min(counts)}..{max(counts)} contacts")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

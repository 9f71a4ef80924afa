"""Builders for the metric tests (``docs/metrics.md#known-answers``): data in code, seeded."""

from __future__ import annotations

import numpy as np

from softgrasp.contacts import ContactFrame
from softgrasp.wrench import WrenchSpace, contact_wrenches

R = 0.03
"""Half-width of the test grasps [m] (T7 and T9 of ``docs/metrics.md#known-answers``)."""

E_Y = np.array([0.0, 1.0, 0.0])


def antipodal_space(force: float = 1.0, budget: str = "B1", **options) -> WrenchSpace:
    """T7: two hard contacts at (+-R, 0, 0), normals -+e_x, L = R, p = 0."""
    return contact_wrenches(
        [[R, 0, 0], [-R, 0, 0]], [[-1.0, 0, 0], [1.0, 0, 0]], [force, force], torque_scale=R,
        reference_point=np.zeros(3), lateral_axis=E_Y, budget=budget, **options)


def box_space(forces=(1.0, 1.0, 1.0, 1.0), budget: str = "B1", **options) -> WrenchSpace:
    """T9: four contacts at (+-R, 0, +-a), a = 0.01, normals -+e_x, L = 0.03, p = 0."""
    a = 0.01
    points = [[R, 0, a], [R, 0, -a], [-R, 0, a], [-R, 0, -a]]
    normals = [[-1.0, 0, 0]] * 2 + [[1.0, 0, 0]] * 2
    return contact_wrenches(points, normals, forces, torque_scale=0.03,
                            reference_point=np.zeros(3), lateral_axis=E_Y, budget=budget,
                            **options)


def as_b3(space: WrenchSpace) -> WrenchSpace:
    """The same rows with per-contact (L-infinity) budgets."""
    return WrenchSpace(space.wrenches, space.owner, space.reference_point, space.torque_scale,
                       "B3", space.contact_count)


def patch_grasp(contact_count: int, seed: int, *, com_offset=(0.0, 0.002, -0.005)):
    """Random two-pad patch grasp: (points, normals, forces, finger_ids, com)."""
    rng = np.random.default_rng(seed)
    left = contact_count // 2
    sides = np.where(np.arange(contact_count) < left, 1.0, -1.0)
    points = np.column_stack([R * sides + rng.normal(0, 1e-4, contact_count),
                              rng.uniform(-0.01, 0.01, (contact_count, 2))])
    normals = np.column_stack([-sides, rng.normal(0, 0.05, (contact_count, 2))])
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    forces = rng.uniform(0.5, 1.5, contact_count)
    com = np.asarray(com_offset, dtype=float) + rng.normal(0, 1e-3, 3)
    return points, normals, forces, (sides < 0).astype(np.int8), com


def patch_frame(contact_count: int = 12, seed: int = 0, *, mass: float = 0.2,
                scale: float = 1.0, **overrides) -> ContactFrame:
    """A :class:`ContactFrame` of :func:`patch_grasp` (closing axis -e_x, lateral axis e_y)."""
    points, normals, forces, fingers, com = patch_grasp(contact_count, seed)
    values = dict(time=0.0, points=points, normals=normals, normal_forces=scale * forces,
                  finger_ids=fingers, object_com=com, object_mass=mass,
                  grip_force=float(scale * forces.sum() / 2),
                  closing_axis=np.array([-1.0, 0, 0]), lateral_axis=E_Y)
    values.update(overrides)
    return ContactFrame(**values)


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random proper rotation, shape (3, 3)."""
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1
    return q

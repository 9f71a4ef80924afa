"""Grasp quality metrics on contacts you supply: no simulator, a ContactFrame built by hand.

    python examples/metrics_on_contacts.py

The metrics layer needs only contact points, inward normals, normal forces, finger ids and the
object's mass and centre of mass (object frame, z up, SI units), so contacts from another
simulator, a tactile sensor or a log can be scored the same way. Two frames:

1. one contact per finger, antipodal along x: the gravity metric has a closed form, Q_sec =
   lambda h / sqrt(1 + h^2) with h = mu cos(pi / K) (lambda the normal force per contact, K the
   cone edges), which the script checks;
2. a 2 x 2 pad per finger: a force-closure grasp; the paper-literal budget B1 makes every metric
   homogeneous in the forces, so doubling every normal force doubles epsilon and the uncapped Q
   and multiplies the 6D volume by 2^6 (checked). Q_sec itself is capped at m g r_K (r_K = 0.80,
   the inradius of the 16-direction set): more than that is not needed to hold the weight.
"""

from __future__ import annotations

import math

import numpy as np

from softgrasp.contacts import ContactFrame
from softgrasp.geometry import DESERNO_16_INRADIUS
from softgrasp.metrics import STANDARD_GRAVITY, frame_metrics

MU, EDGES = 0.8, 8              # friction coefficient, friction-cone edges
MASS = 0.2                       # object mass [kg]
HALF_WIDTH = 0.02                # the fingers touch the object at x = -+2 cm [m]
TORQUE_SCALE = 0.03              # L [m]: the largest distance from the COM to the surface


def frame(points, normals, forces, fingers) -> ContactFrame:
    """A contact frame of an object whose centre of mass is at the origin."""
    forces = np.asarray(forces, dtype=float)
    return ContactFrame(time=0.0, points=np.asarray(points, dtype=float),
                        normals=np.asarray(normals, dtype=float), normal_forces=forces,
                        finger_ids=np.asarray(fingers, dtype=np.int8), object_com=np.zeros(3),
                        object_mass=MASS, grip_force=forces.sum() / 2,
                        closing_axis=np.array([1.0, 0.0, 0.0]),  # finger 0 moves along +x
                        lateral_axis=np.array([0.0, 1.0, 0.0]))


def metrics(contacts: ContactFrame):
    return frame_metrics(contacts, torque_scale=TORQUE_SCALE, friction=MU, edge_count=EDGES,
                         budget="B1")


# 1. Two antipodal point contacts, 1 N each (normals point into the object).
force = 1.0
pair = frame([[-HALF_WIDTH, 0, 0], [HALF_WIDTH, 0, 0]], [[1, 0, 0], [-1, 0, 0]], [force, force],
             [0, 1])
m = metrics(pair)
h = MU * math.cos(math.pi / EDGES)
closed_form = force * h / math.sqrt(1 + h * h)
print(f"two contacts: Q_sec = {m.q_sec_uncapped:.6f} N (closed form {closed_form:.6f} N), "
      f"force closure {m.force_closure} (a point pair cannot resist torque about its axis)")
assert math.isclose(m.q_sec_uncapped, closed_form, rel_tol=1e-6)
assert not m.force_closure and m.epsilon == 0.0

# 2. A 2 x 2 pad per finger (1 cm apart in y and z), 2.5 N per contact: 10 N per finger.
offsets = [(dy, dz) for dy in (-0.005, 0.005) for dz in (-0.005, 0.005)]
points = ([[-HALF_WIDTH, dy, dz] for dy, dz in offsets]
          + [[HALF_WIDTH, dy, dz] for dy, dz in offsets])
normals = [[1, 0, 0]] * 4 + [[-1, 0, 0]] * 4
fingers = [0] * 4 + [1] * 4
pads = metrics(frame(points, normals, [2.5] * 8, fingers))
stronger = metrics(frame(points, normals, [5.0] * 8, fingers))
weight = MASS * STANDARD_GRAVITY
print(f"pads at 10 N per finger: epsilon {pads.epsilon:.4f} N, volume {pads.volume:.3e} N^6, "
      f"force closure {pads.force_closure}; Q_sec {pads.q_sec:.4f} N (uncapped "
      f"{pads.q_sec_uncapped:.4f} N, cap m g r_K = {weight * DESERNO_16_INRADIUS:.4f} N)")
print(f"pads at 20 N per finger: epsilon {stronger.epsilon:.4f} N, Q_sec uncapped "
      f"{stronger.q_sec_uncapped:.4f} N")
assert pads.force_closure and pads.epsilon > 0 and pads.contact_count == 8
assert math.isclose(stronger.epsilon, 2 * pads.epsilon, rel_tol=1e-9)
assert math.isclose(stronger.q_sec_uncapped, 2 * pads.q_sec_uncapped, rel_tol=1e-7)
assert math.isclose(stronger.volume, 2**6 * pads.volume, rel_tol=1e-9)
assert math.isclose(pads.q_sec, min(pads.q_sec_uncapped, weight * DESERNO_16_INRADIUS),
                    rel_tol=1e-9)
assert pads.q_dir <= weight  # Q_dir's cap is the weight m g itself
print("metrics_on_contacts: ok")

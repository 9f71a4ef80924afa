"""The README's library snippet: squeeze one grasp, score it, and shake it for its ground truth.

    python examples/quickstart.py           # as in the README (about 40 s on one core)
    python examples/quickstart.py --quick   # 5 load steps, 10 m/s^2 shake resolution (~15 s)

It ends by checking its own result: the squeeze reached DefGraspSim's target force, the gravity
metric respects its m g cap, and the ground truth is the mean of 16 failure accelerations within
[0, 50] m/s^2.
"""

from __future__ import annotations

import argparse

import numpy as np

from softgrasp.fem import Material
from softgrasp.metrics import STANDARD_GRAVITY, metrics_at_force
from softgrasp.objects import load_object
from softgrasp.sampling import sample_antipodal_grasps
from softgrasp.sim import Grasp
from softgrasp.sim.protocols import defgraspsim_target_force
from softgrasp.sim.shake import DEFAULT_MAX_ACCELERATION, simulate_grasp_test

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--quick", action="store_true", help="fewer load steps, coarse shake")
quick = parser.parse_args().quick
options = {"steps": 5, "resolution": 10.0} if quick else {}

# --- the README snippet ---------------------------------------------------------------------
mesh = load_object("tall_cylinder", "coarse")            # TetMesh, metres, z up, origin at COM
pose = sample_antipodal_grasps(mesh, count=5, rng=0).poses[0]
trajectory, shake = simulate_grasp_test(mesh, Material(), Grasp.from_pose(pose), **options)
index, quality = metrics_at_force(trajectory, trajectory.grip_force[-1], include_b3=True)
print(quality.q_sec, quality.epsilon, shake.mean)
# ---------------------------------------------------------------------------------------------

# The squeeze ends at DefGraspSim's F* (both fingers together); grip_force is the mean of the
# two fingers' normal forces, so it ends near F*/2.
target = defgraspsim_target_force(mesh, Material(), friction=0.8)
weight = mesh.volume * Material().density * STANDARD_GRAVITY  # the m g of the metric cap
print(f"{mesh.vertex_count} vertices, F* = {target:.3f} N, final grip force "
      f"{trajectory.grip_force[-1]:.3f} N, m g = {weight:.3f} N")
assert abs(trajectory.grip_force[-1] - target / 2) < 0.05 * target / 2
assert quality.force_closure and quality.epsilon > 0
assert 0 < quality.q_sec <= weight  # Q is capped at the weight it has to resist
assert quality.q_sec_b3 >= quality.q_sec - 1e-12  # the per-contact budget contains B1's
assert shake.failure_accelerations.shape == (16,)
assert np.all((shake.failure_accelerations >= 0)
              & (shake.failure_accelerations <= DEFAULT_MAX_ACCELERATION))
assert shake.mean == np.mean(shake.failure_accelerations)
assert shake.pickup.success == (set(shake.statuses) != {"no_grasp"})
print("quickstart: ok")

"""Benchmark: the time-step convergence of the contact-loss criterion (DefGraspSim's dynamic
ramp) against the quasi-static slip onset, per direction (``docs/ground-truth.md#contact-loss``).

Run: ``PYTHONPATH=src python benchmarks/contact_loss_timestep.py [--directions 4 12]
[--time-steps 2e-3 1e-3 5e-4]``

The grasp is the one of ``tests/shake`` (gmsh cylinder R = 3 cm, H = 10 cm, 1 cm edges, side
grasp at mid-height, E = 2e5 Pa, mu = 0.8, 5 N squeeze in 5 steps). Printed per direction: the
slip-onset answer (levels, Newton iterations, wall time), then the contact-loss answer, its
failure mode, the time steps and Newton iterations and the wall time for every time step.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from softgrasp.fem import Material
from softgrasp.geometry.directions import gravity_directions
from softgrasp.geometry.primitives import cylinder_tet_mesh
from softgrasp.sim import Grasp, Gripper, ProtocolSqueeze, Scene, Simulator, configure_threads
from softgrasp.sim.settings import SolverSettings
from softgrasp.sim.shake import dynamic_shake, shake_test


def side_grasp() -> Grasp:
    """Approach along +y at mid-height, fingers closing along x (object frame)."""
    X = np.eye(4)
    X[:3, :3] = np.column_stack([[1, 0, 0], [0, 0, -1], [0, 1, 0]])
    X[:3, 3] = [0, -0.10, 0]
    return Grasp(X)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--directions", type=int, nargs="+", default=[4, 12])
    parser.add_argument("--time-steps", type=float, nargs="+", default=[2e-3, 1e-3, 5e-4])
    args = parser.parse_args()
    configure_threads()
    mesh = cylinder_tet_mesh(0.03, 0.10, edge_length=0.01)
    sim = Simulator(Scene(mesh, Material(youngs_modulus=2e5), side_grasp(), Gripper()),
                    SolverSettings(friction=0.8))
    ProtocolSqueeze(target_force=5.0, steps=5).run(sim)
    table = gravity_directions(16)
    for j in args.directions:
        wall = time.perf_counter()
        outcome = shake_test(sim.model, sim.state, squeeze_force=5.0, control=sim.control,
                             options=sim.options, pickup=False, directions=table[[j]])
        quasi = outcome.result
        print(f"direction {j:2d} slip onset   {quasi.failure_accelerations[0]:7.3f} m/s^2 "
              f"({quasi.failure_modes[0]}, {quasi.levels[0]} levels, {quasi.iterations[0]} "
              f"Newton, {time.perf_counter() - wall:.1f} s)", flush=True)
        for dt in args.time_steps:
            wall = time.perf_counter()
            run = dynamic_shake(sim.model, outcome.state, outcome.control, direction=table[j],
                                options=sim.options, time_step=dt)
            print(f"direction {j:2d} contact loss {run.level:7.3f} m/s^2 at dt {dt * 1e3:g} ms "
                  f"({run.mode or 'censored'}, {run.steps} steps, {run.iterations} Newton, "
                  f"{time.perf_counter() - wall:.1f} s)", flush=True)


if __name__ == "__main__":
    main()

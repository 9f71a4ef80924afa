"""Grasp protocols: what the gripper does and when a phase is done (the physics is in
:mod:`softgrasp.sim.simulator`).

The squeeze follows DefGraspSim's ``open -> close -> squeeze`` states (``defgraspsim-protocol.md``
§1.7) quasi-statically:

1. *open*: the gripper at the grasp pose, fully open (``max_opening``, 80 mm); abort with
   :class:`~softgrasp.errors.InvalidGraspError` if any hand box already overlaps the object;
   settle the object on the platform under gravity (one load step, fingers away);
2. *close*: each finger jumps independently to first contact (CCD along its closing motion,
   refined by distance queries, stopping 0.9 d^ from the object; a finger that closes fully
   without touching raises InvalidGraspError), so finger displacements are reported relative to
   first contact;
3. *squeeze*: force control, ramping the total squeeze force (both fingers together) to the target
   in ``steps`` load steps. The default target is DefGraspSim's F* = FOS m g / mu with
   FOS = 1 + log10(E) / 10.

One :class:`~softgrasp.contacts.ContactFrame` is recorded per load step.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from softgrasp.contacts import Trajectory
from softgrasp.errors import InvalidConfigError
from softgrasp.fem.material import Material
from softgrasp.geometry.mesh import TetMesh
from softgrasp.sim.scene import Grasp, Gripper, Scene
from softgrasp.sim.settings import SolverSettings
from softgrasp.sim.simulator import DisplacementDrive, ForceDrive, Simulator, StepResult

__all__ = ["DEFGRASPSIM_GRAVITY", "ProtocolSqueeze", "defgraspsim_target_force",
           "simulate_squeeze"]

logger = logging.getLogger(__name__)

DEFGRASPSIM_GRAVITY = 9.81
"""|g| DefGraspSim uses for the target force [m/s^2]."""


def defgraspsim_target_force(mesh: TetMesh, material: Material, friction: float) -> float:
    """DefGraspSim's total squeeze force F* = (1 + log10(E) / 10) m g / mu [N].

    m = density * volume, g = 9.81 m/s^2; F* is the sum over both fingers.
    """
    if not friction > 0:
        raise InvalidConfigError(
            f"the default target force F* = FOS m g / mu needs friction > 0, got {friction}; "
            f"pass target_force explicitly for frictionless runs")
    weight = DEFGRASPSIM_GRAVITY * material.density * mesh.volume
    factor = 1.0 + math.log10(material.youngs_modulus) / 10.0
    return factor * weight / friction


@dataclass(frozen=True)
class ProtocolSqueeze:
    """Close the gripper onto the object, then ramp the squeeze force under force control.

    Attributes:
        target_force: Total squeeze force to reach [N] (both fingers together); None uses
            :func:`defgraspsim_target_force`.
        steps: Load steps of the linear ramp 0 -> target (one frame each), >= 1.
        levels: Explicit total-force levels [N] (one load step and frame each), overriding
            ``target_force`` and ``steps``, e.g. ``range(1, 21)``.
        settle: Settle the object on the platform under gravity before closing.
        name: Protocol name recorded in the metadata.

    Raises:
        InvalidConfigError: on non-finite or non-positive forces, or steps < 1.
    """

    target_force: float | None = None
    steps: int = 20
    levels: Sequence[float] | None = None
    settle: bool = True
    name: str = "squeeze"

    def __post_init__(self) -> None:
        if not (isinstance(self.steps, int | np.integer) and self.steps >= 1):
            raise InvalidConfigError(f"ProtocolSqueeze.steps must be an int >= 1, got "
                                     f"{self.steps!r}")
        if self.target_force is not None and not (math.isfinite(self.target_force)
                                                  and self.target_force > 0):
            raise InvalidConfigError(
                f"ProtocolSqueeze.target_force must be finite and > 0 N, got {self.target_force}")
        if self.levels is not None:
            levels = tuple(float(v) for v in self.levels)
            if not levels or not all(math.isfinite(v) and v > 0 for v in levels):
                raise InvalidConfigError(
                    f"ProtocolSqueeze.levels must be finite forces > 0 N, got {list(levels)}")
            object.__setattr__(self, "levels", levels)

    def force_levels(self, sim: Simulator) -> list[float]:
        """Total squeeze force of each load step [N]."""
        if self.levels is not None:
            return list(self.levels)
        target = self.target_force
        if target is None:
            target = defgraspsim_target_force(sim.mesh, sim.scene.material,
                                              sim.settings.friction)
        return [target * (i + 1) / self.steps for i in range(self.steps)]

    def run(self, sim: Simulator, *,
            callback: Callable[[int, StepResult, dict], None] | None = None) -> Trajectory:
        """Run the squeeze on ``sim`` and return its trajectory; ``sim.state`` is then squeezed.

        Args:
            sim: A fresh simulator (gripper open, object at rest).
            callback: Called after each load step with (index, step result, frame summary);
                the CLI uses it for progress output.

        Raises:
            InvalidGraspError: the gripper starts inside the object, or a finger never touches.
            SolverDivergedError: a load step did not converge.
        """
        levels = self.force_levels(sim)
        sim.check_initial_configuration()
        if self.settle and (sim.scene.platform or np.any(sim.scene.gravity)):
            result = sim.step(DisplacementDrive(0.0), step_index=-1, time_increment=0.0)
            logger.info("settled in %d Newton iterations", result.iterations)
        sim.approach()
        frames = []
        scalars: dict[str, list[float]] = {name: [] for name in (
            "applied_force_n", "grip_force_n", "closing_force_n", "finger_force_left_n",
            "finger_force_right_n", "closing_displacement_m", "ground_force_n",
            "newton_iterations", "residual_m", "wall_time_s")}
        positions, von_mises, energies = [], [], []
        for index, force in enumerate(levels):
            result = sim.step(ForceDrive(force), step_index=index, extrapolate=index > 0)
            report = sim.contact_report()
            frame = sim.contact_frame(report=report)
            frames.append(frame)
            axis = sim.closing_axis
            closing = float(-(report.finger_total[0] - report.finger_total[1]) @ axis)
            summary = {
                "applied_force_n": force,
                "grip_force_n": frame.grip_force,
                "closing_force_n": closing,
                "finger_force_left_n": frame.finger_force(0),
                "finger_force_right_n": frame.finger_force(1),
                "closing_displacement_m": result.state.closing,
                "ground_force_n": float(report.ground_normal.sum(axis=0)[2]),
                "newton_iterations": result.iterations,
                "residual_m": result.newton.step_norm,
                "wall_time_s": result.wall_time,
            }
            for name, value in summary.items():
                scalars[name].append(value)
            positions.append(result.state.positions)
            von_mises.append(sim.elastic.von_mises(result.state.positions))
            energies.append(sim.elastic.tet_energies(result.state.positions))
            summary["contact_counts"] = frame.contact_counts()
            logger.info("step %d: F = %.3f N, contacts %s, %d Newton iterations", index, force,
                        frame.contact_counts(), result.iterations)
            if callback is not None:
                callback(index, result, summary)
        fields = {"positions": np.array(positions), "von_mises": np.array(von_mises),
                  "strain_energy": np.array(energies)}
        return Trajectory(frames=tuple(frames), torque_scale=sim.mesh.max_radius,
                          scalars={k: np.asarray(v) for k, v in scalars.items()},
                          fields=fields, metadata=_metadata(sim, self, levels))


def _metadata(sim: Simulator, protocol: ProtocolSqueeze, levels: list[float]) -> dict:
    import scipy

    from softgrasp._version import __version__
    from softgrasp.sim import _ipc

    material = sim.scene.material
    return {
        "protocol": protocol.name,
        "force_levels_n": [float(v) for v in levels],
        "material": {"youngs_modulus_pa": material.youngs_modulus,
                     "poisson_ratio": material.poisson_ratio,
                     "density_kg_m3": material.density},
        "settings": sim.settings.to_dict(),
        "barrier_stiffness_pa": sim.barrier_stiffness,
        "grasp_pose": [float(v) for v in sim.scene.grasp.pose],
        "grasp_id": sim.scene.grasp.grasp_id,
        "finger_offsets_m": [float(v) for v in sim.state.finger_offsets],
        "platform_height_m": sim.scene.platform_height if sim.scene.platform else None,
        "pad_edge_length_m": sim.scene.pad_edge_length,
        "vertex_count": sim.mesh.vertex_count,
        "tet_count": sim.mesh.tet_count,
        "object_mass_kg": sim.object_mass,
        "versions": {"softgrasp": __version__, "numpy": np.__version__,
                     "scipy": scipy.__version__, "ipctk": _ipc.ipctk_version()},
    }


def simulate_squeeze(mesh: TetMesh, material: Material, grasp: Grasp, *,
                     target_force: float | None = None, steps: int = 20,
                     levels: Sequence[float] | None = None,
                     settings: SolverSettings | None = None, gripper: Gripper | None = None,
                     callback: Callable[[int, StepResult, dict], None] | None = None,
                     ) -> Trajectory:
    """Squeeze ``mesh`` at ``grasp`` and return the per-load-step contact trajectory.

    For a later hold or shake phase build the pieces yourself and keep the simulator:
    ``sim = Simulator(Scene(mesh, material, grasp)); trajectory = ProtocolSqueeze().run(sim)``;
    ``sim.state`` is then the squeezed state (``sim.anchor_friction()`` before holding).

    Args:
        mesh: Object at rest, object frame (z up, origin at the COM by DefGraspSim convention).
        material: Object material.
        grasp: Grasp pose on the object.
        target_force: Total squeeze force [N] (both fingers); None: DefGraspSim's F*.
        steps: Load steps of the ramp.
        levels: Explicit force levels [N], overriding target_force/steps.
        settings: Solver settings.
        gripper: Gripper (default: DefGraspSim-like fingers).
        callback: Per-step callback, see :meth:`ProtocolSqueeze.run`.
    """
    scene = Scene(mesh, material, grasp, Gripper() if gripper is None else gripper)
    sim = Simulator(scene, settings)
    protocol = ProtocolSqueeze(target_force=target_force, steps=steps, levels=levels)
    start = time.perf_counter()
    trajectory = protocol.run(sim, callback=callback)
    logger.info("squeeze: %d steps in %.2f s", len(trajectory), time.perf_counter() - start)
    return trajectory

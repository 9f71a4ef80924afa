"""The quasi-static (optionally implicit-Euler) FEM + IPC grasp simulator.

DOFs (``solver-notes.md`` §2): q = [u (3 vertex_count nodal displacements [m]), s], where s [m]
is a single mimic closing DOF: finger 0 moves by +(d_0 + s) * closing_axis and finger 1 by
-(d_1 + s) * closing_axis from the open pose. The per-finger offsets d_k are set once, by the
approach to first contact (each finger stops when it touches, as in DefGraspSim's ``close``
state), so s is the closing displacement *relative to first contact*. Coupling both fingers into
one DOF removes the singular "object + both fingers translate" mode.

The collision vertices are V = V_rest + reshape(J q) with a constant sparse J (selection of the
object surface DOFs and the mimic map of the finger vertices), so the contact gradient is
J^T grad B and its Hessian J^T hess B J; the generalised contact force on s is the squeeze force.

Energy of one load step:

    Psi_SNH(x) - f_body . x + B(V) + D(V - V_ref) + finger term [+ inertia],

with the finger term 1/2 k (s - s*)^2 (displacement control) or -F s (force control, F the total
squeeze force summed over both fingers).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from softgrasp.contacts import ContactFrame
from softgrasp.errors import InvalidConfigError, InvalidGraspError
from softgrasp.fem.inertia import EnergyInertia, gravity_energy, gravity_gradient, lumped_masses
from softgrasp.fem.linear_solver import BorderedSolver, make_linear_solver
from softgrasp.fem.neohookean import ElasticModel
from softgrasp.sim import _ipc
from softgrasp.sim.newton import NewtonReport, minimize
from softgrasp.sim.scene import Scene, points_in_boxes
from softgrasp.sim.settings import SolverSettings

__all__ = ["DisplacementDrive", "ForceDrive", "SimState", "Simulator", "StepResult"]

logger = logging.getLogger(__name__)

APPROACH_ITERATIONS = 60
"""Distance-query iterations allowed per finger when closing to first contact."""

CONTACT_FORCE_MIN = 1e-9
"""Per-vertex barrier forces at or below this [N] are not reported as contacts."""


@dataclass(frozen=True)
class DisplacementDrive:
    """Displacement control: penalty 1/2 k (s - closing)^2 on the closing DOF.

    Attributes:
        closing: Target closing displacement s* [m] per finger, relative to first contact.
    """

    closing: float


@dataclass(frozen=True)
class ForceDrive:
    """Force control: the energy -force * s.

    Attributes:
        force: Total squeeze force [N], summed over both fingers (each pushes with force / 2).
    """

    force: float


@dataclass(frozen=True, eq=False)
class SimState:
    """Simulator state after a step (an immutable snapshot).

    Attributes:
        time: Simulation (or load-step) time [s].
        positions: Object vertex positions [m], shape (vertex_count, 3), object frame.
        velocities: Object vertex velocities [m/s], shape (vertex_count, 3) (zero when
            quasi-static).
        closing: Closing DOF s [m] (per finger, relative to first contact).
        finger_offsets: Approach travel of fingers 0 and 1 from the open pose to first contact
            [m], shape (2,).
    """

    time: float
    positions: NDArray[np.float64]
    velocities: NDArray[np.float64]
    closing: float
    finger_offsets: NDArray[np.float64]

    def __post_init__(self) -> None:
        for name in ("positions", "velocities", "finger_offsets"):
            values = np.array(getattr(self, name), dtype=float)
            values.flags.writeable = False
            object.__setattr__(self, name, values)


@dataclass(frozen=True)
class StepResult:
    """Result of one load step.

    Attributes:
        state: The new state.
        newton: Report of the last Newton solve (after the final friction lag pass).
        iterations: Newton iterations summed over the lag passes.
        wall_time: Wall-clock time of the step [s].
        timings: Wall-clock seconds per phase summed over the passes ("elastic", "contact",
            "solve", "other").
    """

    state: SimState
    newton: NewtonReport
    iterations: int
    wall_time: float
    timings: dict[str, float] = field(default_factory=dict)


class _StepProblem:
    """The energy of one load step over q = [u, s] (see the module docstring)."""

    def __init__(self, sim: Simulator, drive: DisplacementDrive | ForceDrive,
                 inertia: EnergyInertia | None):
        self.sim = sim
        self.drive = drive
        self.inertia = inertia
        self.timings = {"elastic": 0.0, "contact": 0.0}

    def _drive(self, s: float) -> tuple[float, float, float]:
        if isinstance(self.drive, ForceDrive):
            return -self.drive.force * s, -self.drive.force, 0.0
        k = self.sim.settings.finger_stiffness
        d = s - self.drive.closing
        return 0.5 * k * d * d, k * d, k

    def energy(self, q: NDArray) -> float:
        sim = self.sim
        x = sim._object_positions(q)
        t0 = time.perf_counter()
        value = sim.elastic.energy(x) + gravity_energy(x, sim.masses, sim.body_acceleration)
        if self.inertia is not None:
            value += self.inertia.value(x)
        t1 = time.perf_counter()
        value += sim.contact.energy(sim._collision_positions(q))
        self.timings["elastic"] += t1 - t0
        self.timings["contact"] += time.perf_counter() - t1
        return float(value + self._drive(q[-1])[0])

    def energy_gradient_hessian(self, q: NDArray) -> tuple[float, NDArray, sp.csr_matrix]:
        sim = self.sim
        x = sim._object_positions(q)
        t0 = time.perf_counter()
        e_el, g_el, h_el = sim.elastic.energy_gradient_hessian(x, project=True)
        value = e_el + gravity_energy(x, sim.masses, sim.body_acceleration)
        g_u = g_el.ravel() + sim._gravity_gradient
        if self.inertia is not None:
            value += self.inertia.value(x)
            g_u = g_u + self.inertia.gradient(x).ravel()
        t1 = time.perf_counter()
        e_c, g_c, h_c = sim.contact.energy_gradient_hessian(sim._collision_positions(q))
        t2 = time.perf_counter()
        e_d, g_d, h_d = self._drive(q[-1])
        grad = np.concatenate([g_u, [g_d]]) + sim._jt @ g_c
        n = h_el.shape[0]
        shift = sim._shift.copy()
        shift[-1] += h_d
        if self.inertia is not None:
            shift[:-1] += np.repeat(self.inertia.masses, 3) / self.inertia.time_step ** 2
        # The shift goes into the elastic matrix's diagonal entries (a fixed pattern) and the
        # closing DOF's diagonal is one appended entry, so one large sparse sum remains; the
        # small contact part is sorted first, so the sum stays canonical (sorted indices).
        data = h_el.data
        data[sim.elastic.diagonal_positions] += shift[:-1]
        h = sp.csr_matrix((np.append(data, shift[-1]), np.append(h_el.indices, n),
                           np.append(h_el.indptr, h_el.indptr[-1] + 1)), shape=(n + 1, n + 1))
        contact = (sim._jt @ h_c @ sim._j).tocsr()
        contact.sort_indices()
        h = h + contact
        t3 = time.perf_counter()
        self.timings["elastic"] += (t1 - t0) + (t3 - t2)
        self.timings["contact"] += t2 - t1
        return float(value + e_c + e_d), grad, h

    def begin_line_search(self, q: NDArray, dq: NDArray) -> float:
        t0 = time.perf_counter()
        sim = self.sim
        alpha = sim.contact.begin_line_search(sim._collision_positions(q),
                                              sim._collision_positions(q + dq))
        self.timings["contact"] += time.perf_counter() - t0
        return alpha

    def end_line_search(self) -> None:
        self.sim.contact.end_line_search()

    def motion(self, q0: NDArray, q: NDArray) -> float:
        return float(np.abs(q[:-1] - q0[:-1]).max(initial=0.0))


class Simulator:
    """Quasi-static FEM + IPC simulation of one grasp (object, two rigid fingers, platform).

    Args:
        scene: Object, material, grasp, gripper, gravity, platform.
        settings: Numerical settings.

    Attributes:
        scene, settings: As given.
        elastic: The object's :class:`~softgrasp.fem.neohookean.ElasticModel`.
        masses: Lumped vertex masses [kg], shape (vertex_count,).
        contact: The ipctk adapter (private type).
        state: The current :class:`SimState`; after a squeeze it is the squeezed state a hold or
            shake phase continues from.
    """

    def __init__(self, scene: Scene, settings: SolverSettings | None = None):
        self.scene = scene
        self.settings = SolverSettings() if settings is None else settings
        if self.settings.ipc_threads is not None:
            _ipc.set_threads(self.settings.ipc_threads)
        mesh = scene.mesh
        self.mesh = mesh
        self.elastic = ElasticModel(mesh, scene.material)
        self.masses = lumped_masses(mesh, scene.material.density)
        self.object_mass = float(self.masses.sum())
        self.body_acceleration = np.array(scene.gravity, dtype=float)
        self._gravity_gradient = gravity_gradient(self.masses, self.body_acceleration).ravel()
        self.surface_ids = np.asarray(mesh.surface_vertex_ids)
        remap = np.full(mesh.vertex_count, -1, dtype=np.int64)
        remap[self.surface_ids] = np.arange(len(self.surface_ids))
        surface_faces = remap[mesh.surface_faces]
        self.closing_axis = scene.grasp.closing_axis
        self._finger_open = scene.finger_surfaces_object(scene.gripper.geometry.max_opening)
        plane = None
        if scene.platform:
            plane = (np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, scene.platform_height]))
        self.barrier_stiffness = self.settings.resolved_barrier_stiffness(
            scene.material.youngs_modulus)
        self.contact = _ipc.ContactModel(
            mesh.rest_positions[self.surface_ids], surface_faces, self._finger_open,
            plane=plane, dhat=self.settings.dhat, barrier_stiffness=self.barrier_stiffness,
            friction=self.settings.friction, eps_v=self.settings.eps_v)
        # The closing DOF is the last row: solving through the object block keeps PARDISO's
        # symbolic analysis while finger contacts come and go (see BorderedSolver).
        self.solver = BorderedSolver(_linear_solver(self.settings.linear_solver))
        self._build_map()
        n = mesh.vertex_count
        self._shift = np.concatenate([np.repeat(self.masses, 3), [self.object_mass]])
        self._shift *= self.settings.hessian_shift
        self.state = SimState(0.0, mesh.rest_positions, np.zeros((n, 3)), 0.0, np.zeros(2))
        self._set_offsets(self.state.finger_offsets)
        self._friction_anchor: NDArray | None = None
        self._last_force = 0.0
        self._last_force_step: tuple[float, NDArray] | None = None
        self.timings = {"elastic": 0.0, "contact": 0.0, "solve": 0.0, "other": 0.0}

    # ------------------------------------------------------------------ kinematics
    def _build_map(self) -> None:
        n = self.mesh.vertex_count
        ns = len(self.surface_ids)
        rows = [np.arange(3 * ns)]
        cols = [(3 * self.surface_ids[:, None] + np.arange(3)).ravel()]
        vals = [np.ones(3 * ns)]
        for k, block in enumerate(self.contact.finger_slices):
            ids = np.arange(block.start, block.stop)
            rows.append((3 * ids[:, None] + np.arange(3)).ravel())
            cols.append(np.full(3 * len(ids), 3 * n))
            sign = 1.0 if k == 0 else -1.0
            vals.append(np.tile(sign * self.closing_axis, len(ids)))
        shape = (3 * self.contact.vertex_count, 3 * n + 1)
        self._j = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                        np.concatenate(cols))), shape=shape)
        self._jt = self._j.T.tocsr()

    def _set_offsets(self, offsets: ArrayLike) -> None:
        offsets = np.asarray(offsets, dtype=float)
        rest = self.contact.rest_positions.copy()
        rest[: len(self.surface_ids)] = self.mesh.rest_positions[self.surface_ids]
        for k, block in enumerate(self.contact.finger_slices):
            sign = 1.0 if k == 0 else -1.0
            rest[block] += sign * offsets[k] * self.closing_axis
        self._collision_rest = rest

    def _object_positions(self, q: NDArray) -> NDArray:
        return self.mesh.rest_positions + q[:-1].reshape(-1, 3)

    def _collision_positions(self, q: NDArray) -> NDArray:
        return self._collision_rest + (self._j @ q).reshape(-1, 3)

    def _q(self, state: SimState) -> NDArray:
        return np.concatenate([(state.positions - self.mesh.rest_positions).ravel(),
                               [state.closing]])

    def collision_positions(self, state: SimState | None = None) -> NDArray[np.float64]:
        """Collision-vertex positions [m] (object surface, finger 0, finger 1), (k, 3)."""
        return self._collision_positions(self._q(self.state if state is None else state))

    def finger_positions(self, state: SimState | None = None) -> list[NDArray[np.float64]]:
        """Vertices of the two finger surfaces at a state [m], object frame."""
        v = self.collision_positions(state)
        return [v[block] for block in self.contact.finger_slices]

    # ------------------------------------------------------------------ checks and approach
    def check_initial_configuration(self) -> None:
        """Raise InvalidGraspError if the open gripper overlaps the object.

        Checks object vertices inside the open finger or palm boxes, boxes inside the object
        (winding number of their corners and centres) and finger/object surface intersections.
        """
        grasp = self.scene.grasp
        boxes = self.scene.boxes_object()
        x_grasp = (self.state.positions - grasp.X_object_grasp[:3, 3]) @ grasp.X_object_grasp[:3,
                                                                                              :3]
        inside = points_in_boxes(x_grasp, list(boxes.values()))
        probes = []
        for lo, hi in boxes.values():
            corners = np.array([[a, b, c] for a in (lo[0], hi[0]) for b in (lo[1], hi[1])
                                for c in (lo[2], hi[2])])
            probes.append(np.vstack([corners, (lo + hi) / 2]))
        for name, hits, probe in zip(boxes, inside, probes, strict=True):
            probe_object = probe @ grasp.X_object_grasp[:3, :3].T + grasp.X_object_grasp[:3, 3]
            if hits.any() or (_winding_numbers(probe_object, self.state.positions,
                                               self.mesh.surface_faces) > 0.5).any():
                raise InvalidGraspError(
                    f"the open gripper's {name} starts inside the object ({int(hits.sum())} "
                    f"object vertices inside its box); move the grasp out of the object")
        if self.contact.has_intersections(self.collision_positions()):
            raise InvalidGraspError("the open fingers intersect the object surface; move the "
                                    "grasp out of the object")

    def approach(self, *, gap: float | None = None) -> NDArray[np.float64]:
        """Close each finger independently until it is ``gap`` [m] from the object.

        A footprint bound gives a safe start; then each finger advances by its distance to the
        object minus ``gap`` until the distance equals ``gap`` (to 5 % of d^). Sets the finger
        offsets (so s = 0 is first contact).

        Args:
            gap: Target finger-object distance [m], default 0.9 d^ (inside the barrier band:
                both fingers touch, with a negligible force).

        Returns:
            The offsets (2,) [m].

        Raises:
            InvalidGraspError: if a finger closes fully without touching the object, or the
                fingers would cross.
        """
        dhat = self.settings.dhat
        gap = 0.9 * dhat if gap is None else float(gap)
        geometry = self.scene.gripper.geometry
        travel = geometry.max_opening
        offsets = np.array(self.state.finger_offsets, dtype=float)
        base = self.collision_positions()
        X = self.scene.grasp.X_object_grasp
        surface_grasp = (self.state.positions[self.surface_ids] - X[:3, 3]) @ X[:3, :3]
        margin = float(self.mesh.edge_lengths().max())
        for k, block in enumerate(self.contact.finger_slices):
            sign = 1.0 if k == 0 else -1.0
            lo, hi = geometry.finger_box(k, geometry.max_opening)
            # Travel of each surface vertex to the inner pad face (x = -/+ max_opening / 2).
            ahead = sign * surface_grasp[:, 0] + geometry.max_opening / 2
            near = ((np.abs(surface_grasp[:, 1]) <= hi[1] + margin)
                    & (surface_grasp[:, 2] >= lo[2] - margin)
                    & (surface_grasp[:, 2] <= hi[2] + margin) & (ahead >= -margin))
            if not near.any():
                raise InvalidGraspError(
                    f"finger {k} closes {travel * 1e3:.0f} mm without touching the object; "
                    f"the grasp centre is not on the object")
            lower = max(0.0, float(ahead[near].min()) - margin - dhat)
            # Safe: no object point in the swept footprint is closer than ``lower``. From there,
            # close by the finger-object distance minus the gap: moving by less than the
            # distance can never penetrate (no CCD needed; CCD over flat-on-flat sweeps is slow).
            moved = lower
            # Distance queries with a growing search radius (a large inflation is expensive).
            search = max(8 * dhat, 1e-3)
            distance = np.inf
            for _ in range(APPROACH_ITERATIONS):
                if moved >= travel:
                    break
                trial = base.copy()
                trial[block] += sign * moved * self.closing_axis
                distance = self.contact.finger_distance(trial, k, search=search)
                if abs(distance - gap) < 0.05 * dhat:
                    break
                if np.isfinite(distance):
                    moved += distance - gap
                else:
                    moved += search - gap
                    search = min(2 * search, margin + 2 * dhat)
            if moved >= travel or abs(distance - gap) >= 0.05 * dhat:
                raise InvalidGraspError(
                    f"finger {k} closes {travel * 1e3:.0f} mm without touching the object; "
                    f"the grasp centre is not on the object")
            distance_moved = moved
            offsets[k] += distance_moved
        if offsets.sum() >= geometry.max_opening:
            raise InvalidGraspError(
                f"the fingers would cross ({offsets.sum() * 1e3:.1f} mm of travel > "
                f"{geometry.max_opening * 1e3:.0f} mm opening) before both touch the object")
        self.state = SimState(self.state.time, self.state.positions, self.state.velocities,
                              0.0, offsets)
        self._set_offsets(offsets)
        logger.info("approach: finger offsets %.3f, %.3f mm", *(offsets * 1e3))
        return offsets

    # ------------------------------------------------------------------ stepping
    def anchor_friction(self, state: SimState | None = None) -> None:
        """Measure friction slip from ``state`` (default: now) in every later step (hold/shake).

        Without an anchor each step's reference is the previous step (standard lagged friction,
        which creeps by about eps_v per step, ``solver-notes.md`` §3.6).
        """
        self._friction_anchor = self.collision_positions(state)

    def release_friction_anchor(self) -> None:
        """Go back to previous-step friction references."""
        self._friction_anchor = None

    def step(self, drive: DisplacementDrive | ForceDrive | None = None, *, step_index: int = 0,
             time_increment: float = 1.0, extrapolate: bool = False) -> StepResult:
        """Solve one load (or time) step and advance :attr:`state`.

        Args:
            drive: Finger control; None holds the closing DOF where it is.
            step_index: Index used in error messages.
            time_increment: Added to the state time [s] (the time step when dynamic).
            extrapolate: Start Newton from the previous force step's increment, scaled by the
                force increments (a linear predictor, kept only if it is collision free and
                lowers the energy). Only for consecutive :class:`ForceDrive` steps.

        Raises:
            SolverDivergedError: if Newton fails (the state is left unchanged).
        """
        t_start = time.perf_counter()
        state = self.state
        if drive is None:
            drive = DisplacementDrive(state.closing)
        if isinstance(drive, ForceDrive) and not np.isfinite(drive.force):
            raise InvalidConfigError(f"squeeze force must be finite, got {drive.force}")
        inertia = None
        if self.settings.time_step is not None:
            inertia = EnergyInertia.from_state(self.masses, self.settings.time_step,
                                               state.positions, state.velocities)
        q = self._q(state)
        start = self._collision_positions(q)
        reference = self._friction_anchor
        self.contact.lag_friction(start, reference)
        problem = _StepProblem(self, drive, inertia)
        q_start = q.copy()
        if extrapolate and isinstance(drive, ForceDrive):
            q = self._predict(problem, q, drive.force)
        iterations = 0
        solve_time = 0.0
        report = None
        for lag_pass in range(self.settings.friction_lag_passes):
            if lag_pass > 0:
                self.contact.lag_friction(self._collision_positions(q),
                                          start if reference is None else reference)
            q, report = minimize(problem, q, settings=self.settings, solver=self.solver,
                                 step=step_index)
            iterations += report.iterations
            solve_time += report.timings["solve"]
        if isinstance(drive, ForceDrive):
            self._last_force_step = (drive.force - self._last_force, q - q_start)
            self._last_force = drive.force
        positions = self._object_positions(q)
        velocities = np.zeros_like(positions)
        if inertia is not None:
            velocities = inertia.velocities(positions, state.positions)
        self.state = SimState(state.time + time_increment, positions, velocities, float(q[-1]),
                              state.finger_offsets)
        wall = time.perf_counter() - t_start
        timings = {"elastic": problem.timings["elastic"], "contact": problem.timings["contact"],
                   "solve": solve_time}
        timings["other"] = max(0.0, wall - sum(timings.values()))
        for name, value in timings.items():
            self.timings[name] += value
        return StepResult(self.state, report, iterations, wall, timings)

    # ------------------------------------------------------------------ hold and shake
    def set_body_acceleration(self, acceleration: ArrayLike) -> None:
        """Set the body load per unit mass [m/s^2], object frame: shape (3,) or per vertex
        (vertex_count, 3).

        It starts as the scene's gravity. In the gripper frame a frame acceleration a adds
        -a (d'Alembert), so the shake test sets ``gravity - a`` (or ``-a`` with gravity off);
        the twist test sets a per-vertex Euler load, held constant during a solve.
        """
        a = np.asarray(acceleration, dtype=float)
        if a.shape not in ((3,), (self.mesh.vertex_count, 3)) or not np.isfinite(a).all():
            raise InvalidConfigError(
                f"body acceleration must be a finite (3,) or ({self.mesh.vertex_count}, 3) "
                f"array, got shape {a.shape}")
        self.body_acceleration = a.copy()
        self._gravity_gradient = gravity_gradient(self.masses, a).ravel()

    def remove_platform(self) -> None:
        """Take the platform plane away (pickup); the object is then held by the fingers only."""
        self.contact.remove_plane()

    def _predict(self, problem: _StepProblem, q: NDArray, force: float) -> NDArray:
        if self._last_force_step is None:
            return q
        previous_delta, previous_increment = self._last_force_step
        if previous_delta == 0:
            return q
        increment = (force - self._last_force) / previous_delta * previous_increment
        size = float(np.abs(increment).max(initial=0.0))
        if not 0 < size <= self.settings.max_step:
            return q
        energy = problem.energy(q)
        alpha = problem.begin_line_search(q, increment)
        try:
            trial = q + alpha * increment
            accepted = alpha > 0 and problem.energy(trial) < energy
        finally:
            problem.end_line_search()
        return trial if accepted else q

    # ------------------------------------------------------------------ reporting
    def contact_report(self, state: SimState | None = None) -> _ipc.ContactReport:
        """Per-vertex contact forces at a state (default: now), see ``ContactReport``."""
        return self.contact.report(self.collision_positions(state))

    def closing_force(self, state: SimState | None = None) -> float:
        """Generalised contact force on the closing DOF [N]: the total squeeze force.

        It includes the closing-axis component of the finger friction; at a force-controlled
        equilibrium it equals the commanded force.
        """
        report = self.contact_report(state)
        return float(-(report.finger_total[0] - report.finger_total[1]) @ self.closing_axis)

    def contact_frame(self, state: SimState | None = None, *,
                      report: _ipc.ContactReport | None = None) -> ContactFrame:
        """Finger-object contacts at a state, one contact per loaded object surface vertex.

        Point = deformed vertex position, normal = direction of the finger's barrier force on
        the vertex (into the object), normal force = its magnitude, friction = the finger's
        friction force on the vertex; object frame.
        """
        state = self.state if state is None else state
        report = self.contact_report(state) if report is None else report
        surface = state.positions[self.surface_ids]
        points, normals, forces, frictions, fingers = [], [], [], [], []
        for k in range(2):
            f = report.finger_normal[k]
            magnitude = np.linalg.norm(f, axis=1)
            active = magnitude > CONTACT_FORCE_MIN
            points.append(surface[active])
            normals.append(f[active] / magnitude[active, None])
            forces.append(magnitude[active])
            frictions.append(report.finger_friction[k][active])
            fingers.append(np.full(int(active.sum()), k, dtype=np.int8))
        forces_all = np.concatenate(forces)
        finger_ids = np.concatenate(fingers)
        per_finger = [float(forces_all[finger_ids == k].sum()) for k in range(2)]
        return ContactFrame(
            time=state.time, points=np.concatenate(points), normals=np.concatenate(normals),
            normal_forces=forces_all, finger_ids=finger_ids,
            object_com=self.mesh.center_of_mass(state.positions), object_mass=self.object_mass,
            grip_force=0.5 * sum(per_finger), friction_forces=np.concatenate(frictions),
            closing_axis=self.closing_axis, lateral_axis=self.scene.grasp.lateral_axis)


_SOLVERS: dict[str, object] = {}


def _linear_solver(name: str):
    """One solver instance per name and process (creating a PARDISO wrapper globs for MKL)."""
    if name not in _SOLVERS:
        _SOLVERS[name] = make_linear_solver(name)
    return _SOLVERS[name]


def _winding_numbers(points: NDArray, positions: NDArray, faces: NDArray) -> NDArray:
    """Generalised winding numbers of points (p, 3) w.r.t. a closed outward surface."""
    tri = positions[faces]                                  # (f, 3, 3)
    out = np.zeros(len(points))
    for i, p in enumerate(points):                           # few probe points
        a, b, c = (tri[:, j] - p for j in range(3))
        la, lb, lc = (np.linalg.norm(v, axis=1) for v in (a, b, c))
        det = np.einsum("ij,ij->i", a, np.cross(b, c))
        den = (la * lb * lc + np.einsum("ij,ij->i", a, b) * lc
               + np.einsum("ij,ij->i", b, c) * la + np.einsum("ij,ij->i", c, a) * lb)
        out[i] = np.arctan2(det, den).sum() / (2 * np.pi)
    return out

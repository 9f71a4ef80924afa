"""The simulator's values: the model built once, the state that evolves, the control that
drives a step (``docs/engine.md#model-state-control``).

DOFs (``docs/engine.md#dofs``): q = [u (3 vertex_count nodal displacements [m]), s], where s [m]
is a single mimic closing DOF: finger 0 moves by +(d_0 + s) * closing_axis and finger 1 by
-(d_1 + s) * closing_axis from the open pose. The per-finger offsets d_k are set once, by the
approach to first contact (each finger stops when it touches, as in DefGraspSim's ``close``
state), so s is the closing displacement *relative to first contact*. Coupling both fingers into
one DOF removes the singular "object + both fingers translate" mode.

The collision vertices are V = V_rest(d) + reshape(J q) with a constant sparse J (selection of the
object surface DOFs and the mimic map of the finger vertices), so the contact gradient is
J^T grad B and its Hessian J^T hess B J; the generalised contact force on s is the squeeze force.

- :class:`SimModel`: everything fixed for one grasp simulation (mesh, elastic model, masses,
  contact layers, J, the linear solver it owns), built from a
  :class:`~softgrasp.sim.scene.Scene` and :class:`~softgrasp.sim.settings.ModelSettings`.
- :class:`SimState`: positions, velocities, closing DOF, finger offsets, time and the force
  predictor's history: an immutable snapshot.
- :class:`Control`: what drives a step (finger drive, body load, platform on/off, friction
  anchor): an immutable value.

:func:`softgrasp.sim.step.step` maps (model, state, control, options) to the next state.
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from softgrasp.contacts import ContactFrame
from softgrasp.errors import InvalidConfigError, InvalidGraspError
from softgrasp.fem.inertia import lumped_masses
from softgrasp.fem.linear_solver import BorderedSolver, LinearSolver, make_linear_solver
from softgrasp.fem.neohookean import ElasticModel
from softgrasp.sim import _ipc
from softgrasp.sim._assembly import NewtonAssembly
from softgrasp.sim.scene import Scene, points_in_boxes
from softgrasp.sim.settings import ModelSettings

__all__ = ["Control", "DisplacementDrive", "Drive", "ForceDrive", "ForceHistory", "FrictionLag",
           "SimModel", "SimState"]

logger = logging.getLogger(__name__)

APPROACH_ITERATIONS = 60
"""Distance-query iterations allowed per finger when closing to first contact."""

CONTACT_FORCE_MIN = 1e-9
"""Per-vertex barrier forces at or below this [N] are not reported as contacts."""


def _finite(name: str, value: float) -> float:
    value = float(value)
    if not np.isfinite(value):
        raise InvalidConfigError(f"{name} must be finite, got {value}")
    return value


@dataclass(frozen=True)
class DisplacementDrive:
    """Displacement control: penalty 1/2 k (s - closing)^2 on the closing DOF.

    Attributes:
        closing: Target closing displacement s* [m] per finger, relative to first contact.
    """

    closing: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "closing", _finite("DisplacementDrive.closing", self.closing))


@dataclass(frozen=True)
class ForceDrive:
    """Force control: the energy -force * s.

    Attributes:
        force: Total squeeze force [N], summed over both fingers (each pushes with force / 2).
    """

    force: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "force", _finite("squeeze force (ForceDrive.force)",
                                                  self.force))


Drive = DisplacementDrive | ForceDrive
"""A finger drive."""


@dataclass(frozen=True, eq=False)
class ForceHistory:
    """The last force-controlled step, for the linear predictor of the next one.

    Attributes:
        force: Its total squeeze force [N].
        force_change: Its force increment over the force step before it [N].
        increment: Its DOF increment q_end - q_start, shape (3 vertex_count + 1,).
    """

    force: float
    force_change: float
    increment: NDArray[np.float64]

    def __post_init__(self) -> None:
        values = np.array(self.increment, dtype=float)
        values.flags.writeable = False
        object.__setattr__(self, "increment", values)


@dataclass(frozen=True, eq=False)
class SimState:
    """Everything that evolves, as an immutable snapshot.

    Attributes:
        time: Simulation (or load-step) time [s].
        positions: Object vertex positions [m], shape (vertex_count, 3), object frame.
        velocities: Object vertex velocities [m/s], shape (vertex_count, 3) (zero when
            quasi-static).
        closing: Closing DOF s [m] (per finger, relative to first contact).
        finger_offsets: Approach travel of fingers 0 and 1 from the open pose to first contact
            [m], shape (2,).
        force_history: The last force-controlled step (the predictor's history), or None.
    """

    time: float
    positions: NDArray[np.float64]
    velocities: NDArray[np.float64]
    closing: float
    finger_offsets: NDArray[np.float64]
    force_history: ForceHistory | None = None

    def __post_init__(self) -> None:
        for name in ("positions", "velocities", "finger_offsets"):
            values = np.array(getattr(self, name), dtype=float)
            values.flags.writeable = False
            object.__setattr__(self, name, values)
        if self.positions.ndim != 2 or self.positions.shape[1] != 3:
            raise InvalidConfigError(f"SimState.positions must be (vertex_count, 3), got "
                                     f"{self.positions.shape}")
        if self.velocities.shape != self.positions.shape or self.finger_offsets.shape != (2,):
            raise InvalidConfigError(
                f"SimState.velocities must match positions {self.positions.shape} and "
                f"finger_offsets be (2,), got {self.velocities.shape} and "
                f"{self.finger_offsets.shape}")


@dataclass(frozen=True, eq=False)
class Control:
    """What drives a step, as an immutable value (``docs/engine.md#model-state-control``).

    Attributes:
        drive: The finger drive; None holds the closing DOF where the state has it.
        body_acceleration: Body load per unit mass [m/s^2], object frame: shape (3,) or per
            vertex (vertex_count, 3). Gravity is ``scene.gravity``; in the gripper frame a frame
            acceleration a adds -a (d'Alembert), so the shake uses ``-a`` with gravity off.
        platform: Whether the platform plane supports the object (the scene must have one).
        friction_anchor: State that friction slip is measured from in every step (hold,
            shake); None measures it from each step's start (standard lagged friction, which
            creeps by about eps_v per step).

    Raises:
        InvalidConfigError: on a non-finite or wrongly shaped body acceleration.
    """

    drive: Drive | None
    body_acceleration: NDArray[np.float64]
    platform: bool
    friction_anchor: SimState | None = None

    def __post_init__(self) -> None:
        a = np.array(self.body_acceleration, dtype=float)
        if not ((a.shape == (3,) or (a.ndim == 2 and a.shape[1] == 3))
                and np.isfinite(a).all()):
            raise InvalidConfigError(
                f"body acceleration must be a finite (3,) or (vertex_count, 3) array, got "
                f"shape {a.shape}")
        a.flags.writeable = False
        object.__setattr__(self, "body_acceleration", a)
        if self.drive is not None and not isinstance(self.drive, DisplacementDrive | ForceDrive):
            raise InvalidConfigError(f"Control.drive must be a DisplacementDrive, a ForceDrive "
                                     f"or None, got {self.drive!r}")
        if not isinstance(self.platform, bool | np.bool_):
            raise InvalidConfigError(f"Control.platform must be a bool, got {self.platform!r}")
        object.__setattr__(self, "platform", bool(self.platform))


@dataclass(frozen=True, eq=False)
class FrictionLag:
    """Where a solve linearised friction (collision-vertex positions, (k, 3) [m]).

    Attributes:
        positions: Normal forces and tangent bases were taken at these positions.
        reference: Friction slip is measured from these positions.
    """

    positions: NDArray[np.float64]
    reference: NDArray[np.float64]


APPROACH_BRACKET_ITERATIONS = 40
"""Further distance queries of the bracketed approach (:func:`_bracketed_approach`)."""
APPROACH_BRACKET_WIDTH = 1e-9
"""Travel bracket [m] below which the bracketed approach takes the distance to jump across the
gap."""


def _bracketed_approach(distance_at: Callable[[float], float],
                        samples: list[tuple[float, float]], gap: float, tolerance: float,
                        travel: float) -> tuple[float, float]:
    """Travel [m] at which a finger is ``gap`` from the object, by bisection, when closing by
    the measured distance does not settle: a pad that meets a slanted face or a corner sees its
    distance shrink by only a fraction of each step (or jump across the gap), so the plain
    iteration crawls or cycles. ``samples`` are the (travel, distance) pairs measured so far.

    Returns (travel, distance) within the tolerance of the gap when found. Where the distance
    jumps across the gap (a new feature of the object comes into reach between two travels less
    than ``APPROACH_BRACKET_WIDTH`` apart, or the queries run out with the gap bracketed), the
    farther side of the bracket: the finger then stops short of the gap, at a larger distance;
    the caller checks it lies inside the barrier band. Otherwise the last sample.
    """
    def bracket() -> tuple[float | None, float | None]:
        far = [m for m, d in samples if d > gap]
        near = [m for m, d in samples if d < gap]
        return (max(far) if far else None), (min(near) if near else None)

    low, high = bracket()
    moved, distance = samples[-1]
    step = 2.0 * max(distance - gap, tolerance)
    for _ in range(APPROACH_BRACKET_ITERATIONS):
        if low is None:            # every sample is inside the gap: back off
            moved = (high or 0.0) - step
            step *= 2.0
        elif high is None or high <= low:   # every sample is outside: overshoot, doubling
            moved = low + step
            step *= 2.0
        else:
            moved = 0.5 * (low + high)
        if moved >= travel and low is not None and low < travel:
            moved = 0.5 * (low + travel)   # approach the full opening from below
        if not 0.0 <= moved < travel:
            break
        distance = distance_at(moved)
        if abs(distance - gap) < tolerance:
            return moved, distance
        low, high = bracket()
        if low is not None and high is not None and 0 <= high - low < APPROACH_BRACKET_WIDTH:
            break
    if low is not None and high is not None and low < high:
        return low, min(d for m, d in samples if m == low)
    return moved, distance


class SimModel:
    """Everything that stays fixed during one grasp simulation, built once.

    Args:
        scene: Object, material, grasp, gripper, gravity, platform.
        settings: Build-time settings (contact layer, energy constants, linear solver).
        linear_solver: A solver instance for the model to own (default: a new one from
            ``settings.linear_solver``); it is wrapped in a
            :class:`~softgrasp.fem.linear_solver.BorderedSolver`.

    Attributes:
        scene, settings: As given.
        mesh: ``scene.mesh``.
        elastic: The object's :class:`~softgrasp.fem.neohookean.ElasticModel`.
        masses: Lumped vertex masses [kg], shape (vertex_count,).
        object_mass: Their sum [kg].
        surface_ids: Object surface vertex ids (the first collision vertices), shape (k,).
        closing_axis: Closing direction of finger 0, object frame, unit (3,).
        contact_parameters: The resolved contact layer (d^, kappa, reference pressure, approach
            gap; ``docs/engine.md#barrier-rule``).
        dhat: d^ [m] actually used.
        barrier_stiffness: kappa [Pa] actually used.
        platform_height: z of the platform plane [m] (object frame; used when the scene has
            a platform).
        hessian_shift: Levenberg shift added to the Hessian's diagonal, ``hessian_shift`` times
            the lumped masses (the object's mass for s), shape (3 vertex_count + 1,).
        contact: The ipctk adapter (private type); it holds no evolving state.
        solver: The bordered linear solver this model owns (its symbolic analysis is a cache).

    The model keeps only caches (the solver's analysis, the last friction linearisation), never
    logical state: :func:`~softgrasp.sim.step.step` gives the same answer for the same
    (state, control, options) whatever ran before.
    """

    def __init__(self, scene: Scene, settings: ModelSettings | None = None, *,
                 linear_solver: LinearSolver | None = None):
        if not isinstance(scene, Scene):
            raise InvalidConfigError(f"SimModel needs a Scene, got {type(scene).__name__}")
        self.scene = scene
        self.settings = ModelSettings() if settings is None else settings
        if not isinstance(self.settings, ModelSettings):
            raise InvalidConfigError(
                f"SimModel settings must be ModelSettings, got {type(self.settings).__name__} "
                f"(SolverSettings.model_settings gives them)")
        mesh = scene.mesh
        self.mesh = mesh
        self.elastic = ElasticModel(mesh, scene.material)
        self.masses = lumped_masses(mesh, scene.material.density)
        self.masses.flags.writeable = False
        self.object_mass = float(self.masses.sum())
        self.shortest_edge = float(mesh.edge_lengths().min())  # [m], rest
        self.surface_ids = np.asarray(mesh.surface_vertex_ids)
        remap = np.full(mesh.vertex_count, -1, dtype=np.int64)
        remap[self.surface_ids] = np.arange(len(self.surface_ids))
        surface_faces = remap[mesh.surface_faces]
        self.closing_axis = scene.grasp.closing_axis
        finger_open = scene.finger_surfaces_object(scene.gripper.geometry.max_opening)
        material = scene.material
        self.contact_parameters = self.settings.resolve_contact(
            edge_length=scene.surface_edge_length, youngs_modulus=material.youngs_modulus,
            density=material.density, volume=mesh.volume)
        self.dhat = self.contact_parameters.dhat
        self.barrier_stiffness = self.contact_parameters.barrier_stiffness
        self.platform_height = scene.platform_height(self.contact_parameters.approach_gap)
        plane = None
        if scene.platform:
            plane = (np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, self.platform_height]))
        self.contact = _ipc.ContactModel(
            mesh.rest_positions[self.surface_ids], surface_faces, finger_open,
            plane=plane, dhat=self.dhat, barrier_stiffness=self.barrier_stiffness,
            friction=self.settings.friction, eps_v=self.settings.eps_v)
        # The closing DOF is the last row: solving through the object block keeps PARDISO's
        # symbolic analysis while finger contacts come and go (see BorderedSolver).
        inner = make_linear_solver(self.settings.linear_solver) if linear_solver is None \
            else linear_solver
        self.solver = BorderedSolver(inner)
        self._j, self._jt = self._kinematic_map()
        # J row by row (one entry each): the DOF it reads and its weight, for J q without the
        # sparse product (docs/engine.md#newton-cost).
        self._j_columns = self._j.indices.astype(np.int64)
        self._j_weights = self._j.data.copy()
        shift = np.concatenate([np.repeat(self.masses, 3), [self.object_mass]])
        self.hessian_shift = shift * self.settings.hessian_shift
        self.hessian_shift.flags.writeable = False

    # ------------------------------------------------------------------ kinematics
    def _kinematic_map(self) -> tuple[sp.csr_matrix, sp.csr_matrix]:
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
        j = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=shape)
        return j, j.T.tocsr()

    @cached_property
    def assembly(self) -> NewtonAssembly:
        """The Newton matrix's fixed-pattern assembly (built on first use)."""
        return NewtonAssembly(self.elastic, self._j)

    @property
    def kinematic_map(self) -> sp.csr_matrix:
        """J (3 collision vertex count, 3 vertex_count + 1): collision motion per DOF."""
        return self._j

    @property
    def kinematic_map_transpose(self) -> sp.csr_matrix:
        """J^T, CSR (maps collision-vertex gradients to DOF gradients)."""
        return self._jt

    @property
    def has_platform(self) -> bool:
        """Whether the scene has a platform (a control may still switch it off)."""
        return self.contact.has_platform

    def collision_rest(self, finger_offsets: ArrayLike) -> NDArray[np.float64]:
        """Collision-vertex positions at q = 0 with the fingers at ``finger_offsets`` [m], (k, 3).
        """
        offsets = np.asarray(finger_offsets, dtype=float)
        rest = self.contact.rest_positions.copy()
        rest[: len(self.surface_ids)] = self.mesh.rest_positions[self.surface_ids]
        for k, block in enumerate(self.contact.finger_slices):
            sign = 1.0 if k == 0 else -1.0
            rest[block] += sign * offsets[k] * self.closing_axis
        return rest

    def dofs(self, state: SimState) -> NDArray[np.float64]:
        """q = [u, s] of a state, shape (3 vertex_count + 1,)."""
        return np.concatenate([(state.positions - self.mesh.rest_positions).ravel(),
                               [state.closing]])

    def object_positions(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Object vertex positions [m] (vertex_count, 3) of DOFs q."""
        return self.mesh.rest_positions + q[:-1].reshape(-1, 3)

    def collision_displacements(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """reshape(J q) [m], (collision vertex count, 3): the motion of the collision vertices
        for DOFs q, the same numbers as the sparse product (which adds each row's one term to
        zero)."""
        return (self._j_weights * q[self._j_columns] + 0.0).reshape(-1, 3)

    def collision_positions(self, state: SimState) -> NDArray[np.float64]:
        """Collision-vertex positions [m] (object surface, finger 0, finger 1), (k, 3)."""
        return self.collision_rest(state.finger_offsets) + self.collision_displacements(
            self.dofs(state))

    def finger_positions(self, state: SimState) -> list[NDArray[np.float64]]:
        """Vertices of the two finger surfaces at a state [m], object frame."""
        v = self.collision_positions(state)
        return [v[block] for block in self.contact.finger_slices]

    # ------------------------------------------------------------------ values
    def initial_state(self) -> SimState:
        """The object at rest, the gripper open (time 0, no finger offsets)."""
        n = self.mesh.vertex_count
        return SimState(0.0, self.mesh.rest_positions, np.zeros((n, 3)), 0.0, np.zeros(2))

    def control(self, drive: Drive | None = None, *, body_acceleration: ArrayLike | None = None,
                platform: bool | None = None, friction_anchor: SimState | None = None
                ) -> Control:
        """A control for this model: by default gravity, the scene's platform, no anchor.

        Raises:
            InvalidConfigError: a per-vertex body acceleration of the wrong vertex count, or
                the platform asked for in a scene without one.
        """
        a = self.scene.gravity if body_acceleration is None else body_acceleration
        control = Control(drive, np.asarray(a, dtype=float),
                          self.has_platform if platform is None else platform, friction_anchor)
        self.check_control(control)
        return control

    def check_control(self, control: Control) -> None:
        """Raise InvalidConfigError if ``control`` does not fit this model."""
        a = control.body_acceleration
        n = self.mesh.vertex_count
        if a.ndim == 2 and a.shape != (n, 3):
            raise InvalidConfigError(
                f"body acceleration must be a finite (3,) or ({n}, 3) array, got shape "
                f"{a.shape}")
        if control.platform and not self.has_platform:
            raise InvalidConfigError("the control asks for the platform, but the scene has "
                                     "none; use platform=False (or Scene(platform=True))")

    # ------------------------------------------------------------------ checks and approach
    def check_initial_configuration(self, state: SimState) -> None:
        """Raise InvalidGraspError if the open gripper overlaps the object at ``state``.

        Checks object vertices inside the open finger or palm boxes, boxes inside the object
        (winding number of their corners and centres) and finger/object surface intersections.
        """
        grasp = self.scene.grasp
        boxes = self.scene.boxes_object()
        X = grasp.X_object_grasp
        x_grasp = (state.positions - X[:3, 3]) @ X[:3, :3]
        inside = points_in_boxes(x_grasp, list(boxes.values()))
        probes = []
        for lo, hi in boxes.values():
            corners = np.array([[a, b, c] for a in (lo[0], hi[0]) for b in (lo[1], hi[1])
                                for c in (lo[2], hi[2])])
            probes.append(np.vstack([corners, (lo + hi) / 2]))
        for name, hits, probe in zip(boxes, inside, probes, strict=True):
            probe_object = probe @ X[:3, :3].T + X[:3, 3]
            if hits.any() or (_winding_numbers(probe_object, state.positions,
                                               self.mesh.surface_faces) > 0.5).any():
                raise InvalidGraspError(
                    f"the open gripper's {name} starts inside the object ({int(hits.sum())} "
                    f"object vertices inside its box); move the grasp out of the object")
        if self.contact.has_intersections(self.collision_positions(state)):
            raise InvalidGraspError("the open fingers intersect the object surface; move the "
                                    "grasp out of the object")

    def approach(self, state: SimState, *, gap: float | None = None) -> SimState:
        """Close each finger independently until it is ``gap`` [m] from the object.

        A footprint bound gives a safe start; then each finger advances by its distance to the
        object minus ``gap`` until the distance equals ``gap`` (to 5 % of d^ - gap).

        The closing DOF counts from the barrier's onset (``docs/engine.md#barrier-rule``): the
        returned offsets put each finger at distance d^ from the object (zero force) when
        s = 0, and the returned s = d^ - gap (the mean over both fingers) keeps the fingers
        where the approach left them. So s is the finger travel since touching, as if the
        contact layer had no thickness.

        Args:
            state: The state to close onto (its finger offsets and s are the start).
            gap: Target finger-object distance [m], default the model's approach gap (inside
                the barrier band: both fingers touch, with a barrier pressure of a tenth of the
                reference pressure).

        Returns:
            ``state`` with the new finger offsets and s.

        Raises:
            InvalidGraspError: if a finger closes fully without touching the object, or the
                fingers would cross.
        """
        dhat = self.dhat
        gap = self.contact_parameters.approach_gap if gap is None else float(gap)
        if not 0 < gap < dhat:
            raise InvalidConfigError(f"the approach gap must lie in (0, d^ = {dhat:.3e} m), got "
                                     f"{gap!r} m")
        tolerance = 0.05 * (dhat - gap)
        geometry = self.scene.gripper.geometry
        travel = geometry.max_opening
        offsets = np.array(state.finger_offsets, dtype=float) + state.closing
        base = self.collision_positions(state)
        X = self.scene.grasp.X_object_grasp
        surface_grasp = (state.positions[self.surface_ids] - X[:3, 3]) @ X[:3, :3]
        margin = float(self.mesh.edge_lengths().max())
        deficits = np.zeros(2)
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
            samples: list[tuple[float, float]] = []

            def distance_at(travelled: float, radius: float, block: slice = block,
                            sign: float = sign, k: int = k,
                            samples: list[tuple[float, float]] = samples) -> float:
                trial = base.copy()
                trial[block] += sign * travelled * self.closing_axis
                found = self.contact.finger_distance(trial, k, search=radius)
                samples.append((travelled, found))
                return found

            for _ in range(APPROACH_ITERATIONS):
                if moved >= travel:
                    break
                distance = distance_at(moved, search)
                if abs(distance - gap) < tolerance:
                    break
                if np.isfinite(distance):
                    moved += distance - gap
                else:
                    moved += search - gap
                    search = min(2 * search, margin + 2 * dhat)
            if moved < travel and abs(distance - gap) >= tolerance and np.isfinite(distance):
                moved, distance = _bracketed_approach(
                    functools.partial(distance_at, radius=search), samples, gap, tolerance,
                    travel)
            # Stopped short of the gap where the distance jumps across it: inside the barrier
            # band, touching with less than the approach's pressure (the squeeze closes the rest).
            short = moved < travel and gap <= distance < dhat
            reached = abs(distance - gap) < tolerance or short
            if moved < travel and np.isfinite(distance) and distance < gap and not reached:
                raise InvalidGraspError(
                    f"finger {k} stays {distance * 1e3:.3f} mm from the object however far it "
                    f"closes or opens (its side or back, not its pad, faces the object); move "
                    f"the grasp so that the open fingers clear the object")
            if moved >= travel or not reached:
                raise InvalidGraspError(
                    f"finger {k} closes {travel * 1e3:.0f} mm without touching the object; "
                    f"the grasp centre is not on the object")
            offsets[k] += moved
            deficits[k] = dhat - distance
        if offsets.sum() >= geometry.max_opening:
            raise InvalidGraspError(
                f"the fingers would cross ({offsets.sum() * 1e3:.1f} mm of travel > "
                f"{geometry.max_opening * 1e3:.0f} mm opening) before both touch the object")
        # The barrier's onset is d^ - distance of travel back (exactly so when the nearest
        # object point faces a pad's face); one shared s keeps both fingers where they are.
        closing = float(deficits.mean())
        offsets -= closing
        logger.info("approach: finger offsets %.4f, %.4f mm, s = %.3e m", *(offsets * 1e3),
                    closing)
        return SimState(state.time, state.positions, state.velocities, closing, offsets,
                        state.force_history)

    # ------------------------------------------------------------------ reporting
    def contact_report(self, state: SimState, *, friction: FrictionLag | None = None,
                       platform: bool | None = None) -> _ipc.ContactReport:
        """Per-vertex contact forces at a state (see ``ContactReport``).

        Args:
            state: The state.
            friction: The friction linearisation whose forces to report (a step's
                :attr:`~softgrasp.sim.step.StepResult.friction`); None reports no friction
                (the state is its own reference: no slip).
            platform: Include the platform's forces; default: whether the scene has one.
        """
        platform = self.has_platform if platform is None else bool(platform)
        lag = None if friction is None else friction.positions
        reference = None if friction is None else friction.reference
        return self.contact.report(self.collision_positions(state), lag_positions=lag,
                                   reference=reference, platform=platform)

    def closing_force(self, report: _ipc.ContactReport) -> float:
        """Generalised contact force on the closing DOF [N] in a report: the total squeeze
        force.

        It includes the closing-axis component of the finger friction; at a force-controlled
        equilibrium it equals the commanded force.
        """
        return float(-(report.finger_total[0] - report.finger_total[1]) @ self.closing_axis)

    def contact_frame(self, state: SimState, report: _ipc.ContactReport) -> ContactFrame:
        """Finger-object contacts at a state, one contact per loaded object surface vertex.

        Point = deformed vertex position, normal = direction of the finger's barrier force on
        the vertex (into the object), normal force = its magnitude, friction = the finger's
        friction force on the vertex (from ``report``); object frame.
        """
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

    def patch_slip(self, positions: NDArray[np.float64], anchor: NDArray[np.float64],
                   finger_normal: NDArray[np.float64]) -> NDArray[np.float64]:
        """How far each finger's contact patch has slid on its pad since ``anchor`` [m], (2,).

        |sum_i lambda_i P (x_i - x_i^anchor)| / sum_i lambda_i over the object surface
        vertices i that finger k loads (lambda_i > CONTACT_FORCE_MIN), P the projection onto
        the pad plane (normal to the closing axis): the patch's translation at its centre of
        pressure; 0 for a finger without contact.

        Args:
            positions: Object vertex positions [m], (n, 3).
            anchor: Object vertex positions the slide is measured from [m], (n, 3).
            finger_normal: Per-vertex finger normal forces [N] that weight the vertices,
                (2, surface_count, 3).
        """
        axis = self.closing_axis
        moved = (positions - anchor)[self.surface_ids]
        moved = moved - np.outer(moved @ axis, axis)
        slides = np.zeros(2)
        for k in range(2):
            weights = np.linalg.norm(finger_normal[k], axis=1)
            weights[weights <= CONTACT_FORCE_MIN] = 0.0
            if weights.sum() > 0:
                slides[k] = float(np.linalg.norm(weights @ moved) / weights.sum())
        return slides

    def finger_contact_counts(self, state: SimState) -> tuple[int, int]:
        """Loaded object vertices per finger at a state (normal forces only)."""
        report = self.contact_report(state, platform=False)
        left, right = (int((np.linalg.norm(report.finger_normal[k], axis=1)
                            > CONTACT_FORCE_MIN).sum()) for k in range(2))
        return left, right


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

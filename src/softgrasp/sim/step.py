"""One load (or time) step: ``step(model, state, control, options) -> StepResult``
(``docs/engine.md#step``).

Energy of one step over q = [u, s] (``docs/engine.md#energy``):

    Psi_SNH(x) - f_body . x + B(V) + D(V - V_ref) + finger term [+ inertia],

with the finger term 1/2 k (s - s*)^2 (displacement control) or -F s (force control, F the total
squeeze force summed over both fingers). The friction D is lagged: normal forces and tangent
bases are taken at the step's start (and, with more lag passes, at the previous pass's result),
slip is measured from the control's friction anchor or from the step's start.

:func:`step` is a function of its arguments only: the model keeps caches (the solver's symbolic
analysis, the last friction linearisation) but no logical state, and everything a step changes
is in the returned :class:`StepResult`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from softgrasp.errors import InvalidConfigError
from softgrasp.fem.inertia import EnergyInertia, gravity_energy, gravity_gradient
from softgrasp.fem.linear_solver import SolverMatrix
from softgrasp.sim import _ipc
from softgrasp.sim.model import (
    Control,
    DisplacementDrive,
    ForceDrive,
    ForceHistory,
    FrictionLag,
    SimModel,
    SimState,
)
from softgrasp.sim.newton import NewtonReport, minimize
from softgrasp.sim.settings import LAG_RELAXATION_FLOOR, LagUpdate, SolveOptions

__all__ = ["StepResult", "step"]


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
        friction: The final pass's friction linearisation: pass it to
            :meth:`~softgrasp.sim.model.SimModel.contact_report` for the friction forces of
            ``state``.
        lag_passes: Friction lag passes run.
        lag_change: With ``SolveOptions.friction_lag_tolerance``: the last pass's relative
            change of the contact normal forces (its result against its lag); NaN without.
        lag_converged: Whether that change is within the tolerance (True without one). A
            step whose lag did not converge in ``friction_lag_passes`` passes still returns
            its last pass; the caller decides what that means.
    """

    state: SimState
    newton: NewtonReport
    iterations: int
    wall_time: float
    timings: dict[str, float] = field(default_factory=dict)
    friction: FrictionLag | None = None
    lag_passes: int = 1
    lag_change: float = math.nan
    lag_converged: bool = True


def _normal_forces(model: SimModel, positions: NDArray, control: Control) -> NDArray:
    """Contact normal force of every object surface vertex at collision positions [N]:
    fingers and (if on) platform, shape (3, surface_count, 3)."""
    report = model.contact.report(positions, platform=control.platform)
    return np.concatenate([report.finger_normal, report.ground_normal[None]])


def _aitken_relaxation(relaxation: float, last: NDArray | None, residual: NDArray) -> float:
    """The next relaxation of :attr:`~softgrasp.sim.settings.LagUpdate.AITKEN` from the last
    one and the last two lag residuals (collision positions (n, 3), result minus lag) [m].

    Irons-Tuck: the secant estimate, along the change of the residual, of the relaxation that
    zeroes it. A residual that keeps its direction and shrinks fast (a lag that converges
    unrelaxed) keeps w near 1; one that flips sign (a period-2 oscillation) gives w near 1/2.
    """
    if last is None:
        return relaxation
    difference = residual - last
    squared = float(np.vdot(difference, difference))
    if not squared > 0.0:
        return relaxation
    estimate = -relaxation * float(np.vdot(last, difference)) / squared
    return min(max(estimate, LAG_RELAXATION_FLOOR), 1.0)


def _force_change(forces: NDArray, reference: NDArray) -> float:
    """Relative change of per-vertex normal force vectors: sum |f - f_ref| / sum |f|."""
    total = float(np.linalg.norm(forces, axis=-1).sum())
    moved = float(np.linalg.norm(forces - reference, axis=-1).sum())
    if total == 0.0:
        return 0.0 if moved == 0.0 else math.inf
    return moved / total


FORCE_FLOOR = 1e-10
"""Forces below this fraction of E L^2 (the force that strains the object by 1e-10) count as
round-off in the load scale of the convergence rule (``docs/engine.md#convergence-rule``)."""


ELASTIC_HESSIAN_REUSE = 0.01
"""A step reuses its last elastic Hessian while no vertex has moved farther than this fraction
of the mesh's shortest rest edge since it was computed: strains then differ by at most about
twice that, and so does the Hessian, while the gradient (which decides convergence) is always
exact (docs/engine.md#newton-cost)."""


def _force_sum(vector: NDArray) -> float:
    """Sum of the per-vertex force magnitudes of a DOF vector (3 n + 1,) plus |closing| [N]."""
    return float(np.linalg.norm(vector[:-1].reshape(-1, 3), axis=1).sum() + abs(vector[-1]))


PLATFORM_NORMAL = np.array([0.0, 0.0, 1.0])
"""The platform plane's normal in the object frame (the plane is z = const below the object)."""


def _held_modes(model: SimModel, state: SimState, platform: bool) -> NDArray:
    """The rigid modes a frictionless solve holds, (3 n + 1, k), zero on the closing DOF.
    Without the platform: the translations along the lateral and approach axes, where
    frictionless pads exert no force, and the three rotations about the centre of mass, whose
    equilibrium the pads leave neutral or ambiguous (five). On the platform: the translation in
    its plane across the closing axis and the spin about its normal, which neither the pads nor a
    frictionless platform resist (two). The translation along the closing axis stays free
    (``docs/engine.md#rigid-modes``)."""
    x = state.positions
    centre = model.masses @ x / model.object_mass
    grasp = model.scene.grasp
    if platform:
        # Resting on it, the object's tilts are the platform's to resist (or to let it tip).
        across = np.cross(PLATFORM_NORMAL, model.closing_axis)
        size = float(np.linalg.norm(across))
        translations = [across / size] if size > 1e-6 else []
        axes = [PLATFORM_NORMAL]
    else:
        translations = [grasp.lateral_axis, grasp.approach_axis]
        axes = list(np.eye(3))
    fields = [np.broadcast_to(t, x.shape) for t in translations]
    fields += [np.cross(axis, x - centre) for axis in axes]
    return np.column_stack([np.append(np.asarray(f).ravel(), 0.0) for f in fields])


class _StepProblem:
    """The energy of one load step over q = [u, s] (see the module docstring)."""

    def __init__(self, model: SimModel, state: SimState, control: Control,
                 inertia: EnergyInertia | None, contact: _ipc.ContactEnergy):
        self.model = model
        self.drive = DisplacementDrive(state.closing) if control.drive is None else control.drive
        self.acceleration = control.body_acceleration
        self.gravity_gradient = gravity_gradient(model.masses, self.acceleration).ravel()
        self.inertia = inertia
        self.contact = contact
        self.collision_rest = model.collision_rest(state.finger_offsets)
        self.timings = {"elastic": 0.0, "contact": 0.0}
        # The last elastic Hessian (positions, CSR data) and how far it may be reused.
        self._elastic_hessian: tuple[NDArray, NDArray] | None = None
        self._reuse_motion = ELASTIC_HESSIAN_REUSE * model.shortest_edge
        # The convergence rule's load scale: body loads are constant, contact, drive and
        # inertia forces are taken at each assembly.
        self.body_load = float(np.linalg.norm(self.gravity_gradient.reshape(-1, 3),
                                              axis=1).sum())
        self.size = float(model.mesh.max_radius)
        self.force_floor = FORCE_FLOOR * model.scene.material.youngs_modulus * self.size ** 2
        self.mass_diagonal = np.append(np.repeat(model.masses, 3), model.object_mass)
        drive_force = abs(self.drive.force) if isinstance(self.drive, ForceDrive) else 0.0
        self.energy_scale = (model.scene.material.youngs_modulus * model.mesh.volume
                             + (self.body_load + drive_force) * self.size)
        self.load = self.body_load
        self.rigid_modes = None
        if model.settings.friction == 0:
            modes = _held_modes(model, state, control.platform)
            # A body load that does work along these modes is a real load nothing can carry:
            # no hold then, and Newton finds no equilibrium, as it should. (Uniform gravity does
            # none along a rotation about the centre of mass, nor along the platform's plane.)
            work = modes.T @ np.append(self.gravity_gradient, 0.0)  # [J] per unit mode
            if np.abs(work).max(initial=0.0) <= 1e-9 * max(self.body_load,
                                                           self.force_floor) * self.size:
                self.rigid_modes = modes

    @classmethod
    def at(cls, model: SimModel, state: SimState, control: Control) -> _StepProblem:
        """The quasi-static step energy with friction lagged at ``state`` (as a step's first
        pass lags it)."""
        start = model.collision_positions(state)
        reference = (None if control.friction_anchor is None
                     else model.collision_positions(control.friction_anchor))
        contact = model.contact.energy_term(start, reference, platform=control.platform)
        return cls(model, state, control, None, contact)

    def collision_positions(self, q: NDArray) -> NDArray:
        return self.collision_rest + self.model.collision_displacements(q)

    def _drive(self, s: float) -> tuple[float, float, float]:
        if isinstance(self.drive, ForceDrive):
            return -self.drive.force * s, -self.drive.force, 0.0
        k = self.model.settings.finger_stiffness
        d = s - self.drive.closing
        return 0.5 * k * d * d, k * d, k

    def energy(self, q: NDArray) -> float:
        model = self.model
        x = model.object_positions(q)
        t0 = time.perf_counter()
        value = model.elastic.energy(x) + gravity_energy(x, model.masses, self.acceleration)
        if self.inertia is not None:
            value += self.inertia.value(x)
        t1 = time.perf_counter()
        value += self.contact.energy(self.collision_positions(q))
        self.timings["elastic"] += t1 - t0
        self.timings["contact"] += time.perf_counter() - t1
        return float(value + self._drive(q[-1])[0])

    def energy_gradient(self, q: NDArray) -> tuple[float, NDArray]:
        model = self.model
        x = model.object_positions(q)
        t0 = time.perf_counter()
        e_el, g_el = model.elastic.energy_gradient(x)
        value = e_el + gravity_energy(x, model.masses, self.acceleration)
        g_u = g_el.ravel() + self.gravity_gradient
        g_inertia = None
        if self.inertia is not None:
            value += self.inertia.value(x)
            g_inertia = self.inertia.gradient(x).ravel()
            g_u = g_u + g_inertia
        t1 = time.perf_counter()
        e_c, g_c, _ = self.contact.derivatives(self.collision_positions(q), hessians=False)
        t2 = time.perf_counter()
        e_d, g_d, _ = self._drive(q[-1])
        g_contact = model.kinematic_map_transpose @ g_c
        grad = np.concatenate([g_u, [g_d]]) + g_contact
        self.load = self.body_load + _force_sum(g_contact) + abs(g_d)
        if g_inertia is not None:
            self.load += _force_sum(np.append(g_inertia, 0.0))
        self.timings["elastic"] += (t1 - t0) + (time.perf_counter() - t2)
        self.timings["contact"] += t2 - t1
        return float(value + e_c + e_d), grad

    def hessian(self, q: NDArray) -> SolverMatrix:
        # Apart from the gradient: a converged solve's last assembly needs no Hessian, and the
        # elastic Hessian costs about 17x its gradient; it is reused while the iterates stay
        # within ELASTIC_HESSIAN_REUSE of where it was computed (docs/engine.md#newton-cost).
        model = self.model
        t0 = time.perf_counter()
        x = model.object_positions(q)
        last = self._elastic_hessian
        if last is not None and float(np.abs(x - last[0]).max()) < self._reuse_motion:
            h_data = last[1].copy()
        else:
            _, _, h_data = model.elastic.energy_gradient_hessian_data(x, project=True)
            self._elastic_hessian = (x.copy(), h_data.copy())
        t1 = time.perf_counter()
        h_c = self.contact.hessians(self.collision_positions(q))
        t2 = time.perf_counter()
        shift = model.hessian_shift.copy()
        shift[-1] += self._drive(q[-1])[2]
        if self.inertia is not None:
            shift[:-1] += np.repeat(self.inertia.masses, 3) / self.inertia.time_step ** 2
        # The shift goes into the elastic matrix's diagonal entries (a fixed pattern); the
        # contact Hessians are scattered through J into the same pattern and the closing DOF's
        # border (docs/engine.md#newton-cost).
        h_data[model.elastic.diagonal_positions] += shift[:-1]
        h: SolverMatrix | None = model.assembly.assemble(h_data, float(shift[-1]), h_c)
        if h is None:
            h = _general_matrix(model, h_data, float(shift[-1]), h_c)
        self.timings["elastic"] += (t1 - t0) + (time.perf_counter() - t2)
        self.timings["contact"] += t2 - t1
        return h

    def energy_gradient_hessian(self, q: NDArray) -> tuple[float, NDArray, SolverMatrix]:
        energy, grad = self.energy_gradient(q)
        return energy, grad, self.hessian(q)

    def force_residual(self, gradient: NDArray) -> tuple[float, float]:
        """Total unbalanced force [N] and the load scale [N] of the last assembly: the body
        loads, contact forces, drive force and inertia forces, each as a sum of per-vertex
        magnitudes, plus a round-off floor (``docs/engine.md#convergence-rule``)."""
        return _force_sum(gradient), float(self.load + self.force_floor)

    def begin_line_search(self, q: NDArray, dq: NDArray) -> float:
        t0 = time.perf_counter()
        alpha = self.contact.begin_line_search(self.collision_positions(q),
                                               self.collision_positions(q + dq))
        self.timings["contact"] += time.perf_counter() - t0
        return alpha

    def end_line_search(self) -> None:
        self.contact.end_line_search()

    # Motion cut-offs (SolveOptions.max_motion, max_patch_slip), set by step().
    max_motion: float | None = None
    max_patch_slip: float | None = None
    patch_anchor: NDArray | None = None
    """Object positions of the friction anchor [m], (n, 3)."""
    patch_normal: NDArray | None = None
    """Finger normal forces the pass is lagged at [N], (2, surface_count, 3)."""

    def runaway(self, q0: NDArray, q: NDArray) -> str | None:
        if self.max_motion is not None:
            moved = float(np.abs(q[:-1] - q0[:-1]).max(initial=0.0))
            if moved > self.max_motion:
                return (f"motion grows without bound ({moved * 1e3:.1f} mm > "
                        f"{self.max_motion * 1e3:.1f} mm in one solve)")
        if (self.max_patch_slip is not None and self.patch_anchor is not None
                and self.patch_normal is not None):
            slid = float(self.model.patch_slip(self.model.object_positions(q),
                                               self.patch_anchor, self.patch_normal).max())
            if slid > self.max_patch_slip:
                return (f"the contact patch slides without bound ({slid * 1e3:.1f} mm > "
                        f"{self.max_patch_slip * 1e3:.1f} mm from the friction anchor)")
        return None


def _general_matrix(model: SimModel, elastic_data: NDArray, closing_diagonal: float,
                    contact_hessians: list[sp.csc_matrix]) -> sp.csr_matrix:
    """The whole Newton matrix by sparse sums and the product J^T H J, for what the fixed
    pattern cannot hold (object self-contact, exact zeros); canonical CSR."""
    indptr, indices = model.elastic.hessian_pattern
    n = len(indptr) - 1
    h = sp.csr_matrix((np.append(elastic_data, closing_diagonal), np.append(indices, n),
                       np.append(indptr, indptr[-1] + 1)), shape=(n + 1, n + 1))
    hc = _ipc.summed_hessian(contact_hessians, 3 * model.contact.vertex_count)
    # The small contact part is sorted before the one large sparse sum: the sum stays canonical.
    contact = (model.kinematic_map_transpose @ hc @ model.kinematic_map).tocsr()
    contact.sort_indices()
    return h + contact


def _predict(problem: _StepProblem, q: NDArray, force: float, history: ForceHistory | None,
             max_step: float) -> NDArray:
    """Start from the previous force step's increment scaled by the force increments, if that
    start is collision free and lowers the energy."""
    if history is None or history.force_change == 0:
        return q
    increment = (force - history.force) / history.force_change * history.increment
    size = float(np.abs(increment).max(initial=0.0))
    if not 0 < size <= max_step:
        return q
    energy = problem.energy(q)
    alpha = problem.begin_line_search(q, increment)
    try:
        trial = q + alpha * increment
        accepted = alpha > 0 and problem.energy(trial) < energy
    finally:
        problem.end_line_search()
    return trial if accepted else q


def step(model: SimModel, state: SimState, control: Control,
         options: SolveOptions | None = None, *, index: int = 0,
         stage: str | None = None) -> StepResult:
    """Solve one load (or time) step from ``state`` under ``control``.

    Args:
        model: The model.
        state: The state the step starts from (its positions are collision free).
        control: Finger drive, body load, platform, friction anchor.
        options: Newton, friction lag and time-step options (default :class:`SolveOptions`).
        index: Step index used in error messages.
        stage: What the step is, in words, for error messages (default "step <index>").

    Returns:
        The new state and the solve's report. Nothing else changes: the same arguments give the
        same result whatever ran before.

    Raises:
        SolverDivergedError: if Newton fails.
        InvalidConfigError: if the control does not fit the model, or ``options.extrapolate``
            is set without a force drive.
    """
    t_start = time.perf_counter()
    options = SolveOptions() if options is None else options
    model.check_control(control)
    if options.extrapolate and not isinstance(control.drive, ForceDrive):
        raise InvalidConfigError("SolveOptions.extrapolate needs a ForceDrive (the predictor "
                                 f"scales the last force step), got {control.drive!r}")
    inertia = None
    if options.time_step is not None:
        inertia = EnergyInertia.from_state(model.masses, options.time_step, state.positions,
                                           state.velocities)
    q = model.dofs(state)
    rest = model.collision_rest(state.finger_offsets)
    start = rest + model.collision_displacements(q)
    anchor = control.friction_anchor
    reference = start if anchor is None else model.collision_positions(anchor)
    lag = FrictionLag(start, reference)
    contact = model.contact.energy_term(lag.positions, lag.reference, platform=control.platform)
    problem = _StepProblem(model, state, control, inertia, contact)
    problem.max_motion = options.max_motion
    watch_patch = options.max_patch_slip is not None and anchor is not None
    if watch_patch:
        assert anchor is not None  # watch_patch
        problem.max_patch_slip = options.max_patch_slip
        problem.patch_anchor = anchor.positions
    q_start = q.copy()
    if options.extrapolate and isinstance(control.drive, ForceDrive):  # checked above
        q = _predict(problem, q, control.drive.force, state.force_history, options.max_step)
    iterations = 0
    solve_time = 0.0
    report = None
    tolerance = options.friction_lag_tolerance
    relaxation = options.friction_lag_relaxation
    adaptive = options.friction_lag_update is LagUpdate.AITKEN
    lag_forces = None if tolerance is None else _normal_forces(model, lag.positions, control)
    result_forces = lag_forces
    change = math.nan
    passes = 0
    last_residual: NDArray | None = None
    for lag_pass in range(options.friction_lag_passes):
        if lag_pass > 0:
            result = problem.collision_positions(q)
            lag_residual = result - lag.positions
            if adaptive:
                relaxation = _aitken_relaxation(relaxation, last_residual, lag_residual)
                last_residual = lag_residual
            positions = (result if relaxation == 1.0
                         else lag.positions + relaxation * lag_residual)
            lag = FrictionLag(positions, reference)
            problem.contact = model.contact.energy_term(lag.positions, lag.reference,
                                                        platform=control.platform)
            if tolerance is not None:
                lag_forces = (result_forces if relaxation == 1.0
                              else _normal_forces(model, positions, control))
        if watch_patch:
            # The patch is weighted by the normal forces this pass is lagged at.
            problem.patch_normal = (_normal_forces(model, lag.positions, control)[:2]
                                    if lag_forces is None else lag_forces[:2])
        q, report = minimize(problem, q, options=options, solver=model.solver, step=index,
                             stage=stage)
        iterations += report.iterations
        solve_time += report.timings["solve"]
        passes += 1
        if tolerance is not None and lag_forces is not None:
            result_forces = _normal_forces(model, problem.collision_positions(q), control)
            change = _force_change(result_forces, lag_forces)
            if change <= tolerance:
                break
    assert report is not None  # friction_lag_passes >= 1
    history = state.force_history
    if isinstance(problem.drive, ForceDrive):
        last = 0.0 if history is None else history.force
        force = problem.drive.force
        history = ForceHistory(force, force - last, q - q_start)
    positions = model.object_positions(q)
    velocities = np.zeros_like(positions)
    if inertia is not None:
        velocities = inertia.velocities(positions, state.positions)
    new_state = SimState(state.time + options.resolved_time_increment, positions, velocities,
                         float(q[-1]), state.finger_offsets, history)
    wall = time.perf_counter() - t_start
    timings = {"elastic": problem.timings["elastic"], "contact": problem.timings["contact"],
               "solve": solve_time}
    timings["other"] = max(0.0, wall - sum(timings.values()))
    converged = tolerance is None or change <= tolerance
    return StepResult(new_state, report, iterations, wall, timings, lag, passes, change,
                      converged)

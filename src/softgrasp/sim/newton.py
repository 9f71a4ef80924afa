"""Projected Newton with a CCD-bounded Armijo line search (``docs/engine.md#newton``).

The problem supplies the energy, its gradient and a PSD (projected + shifted) Hessian, the
largest collision-free fraction of a step, and the two numbers of the convergence rule: the
total unbalanced force of a gradient and the load scale it is judged against
(``docs/engine.md#convergence-rule``). Each iteration:

1. assemble E, g and H at q; **converged** when the unbalanced force is at most
   ``residual_tolerance`` times the load scale: this is the only way a solve ends well;
2. add the Levenberg-Marquardt shift lambda M with lambda = residual / (M L) (it vanishes at
   convergence, so Newton stays quadratic there, and it bounds the step of an unsupported rigid
   mode to about the object's size L) and solve (H + lambda M) dq = -g;
3. clamp |dq|_inf to ``max_step`` (unbounded steps crash CCD, ``docs/engine.md#ipctk-traps``);
4. alpha = CCD fraction, then Armijo backtracking from alpha (the line-search energies reuse the
   CCD candidates).

A solve that is not converged when the iterations run out, whose line search finds no decrease
(step fraction below ``min_step_fraction`` or 40 halvings), whose energy becomes non-finite or
whose factorisation fails raises :class:`~softgrasp.errors.SolverDivergedError` with the
unbalanced force [N], its tolerance and the iterations: there is no other exit.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from softgrasp.errors import SolverDivergedError
from softgrasp.fem.linear_solver import (
    LinearSolveError,
    LinearSolver,
    SolverMatrix,
    add_diagonal,
)
from softgrasp.sim.settings import SolveOptions

__all__ = ["NewtonProblem", "NewtonReport", "minimize"]

logger = logging.getLogger(__name__)

ARMIJO = 1e-4
BACKTRACK = 0.5
MAX_BACKTRACKS = 40
ENERGY_ROUNDOFF = 1e-15
"""Round-off of the step energy relative to the problem's energy scale (about E V)."""
RESIDUAL_BACKTRACKS = 8
"""Halvings of the fallback line search on the force residual (when the energy cannot tell)."""
RIGID_REACTION_LIMIT = 5e-2
"""The held rigid modes may carry at most this fraction of the load scale at the solution (the
tangential and torque artefacts of faceted contact; measured: at most 1.1 % on a 315-vertex
sphere, 0.1 % at 1744 vertices): more means the contact pushes the object out, not an
artefact."""
BLOW_UP_SIZES = 10.0
"""A Newton direction longer than this many object sizes is named in a divergence message as an
unsupported rigid mode (the object has no equilibrium nearby)."""


class NewtonProblem(Protocol):
    """An energy to minimise over a flat DOF vector q."""

    def energy(self, q: NDArray[np.float64]) -> float:
        """Total energy [J]."""
        ...

    def energy_gradient_hessian(self, q: NDArray[np.float64]
                                ) -> tuple[float, NDArray[np.float64], SolverMatrix]:
        """Energy [J], gradient (dof,) and symmetric positive-definite Hessian (dof, dof), in a
        form the solver takes."""
        ...

    def energy_gradient(self, q: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        """The energy and gradient of :meth:`energy_gradient_hessian` without the Hessian (and
        the load scale it sets)."""
        ...

    def hessian(self, q: NDArray[np.float64]) -> SolverMatrix:
        """The Hessian of :meth:`energy_gradient_hessian` at q."""
        ...

    def force_residual(self, gradient: NDArray[np.float64]) -> tuple[float, float]:
        """Total unbalanced force [N] of ``gradient`` and the load scale [N] of the last
        :meth:`energy_gradient_hessian` (``docs/engine.md#convergence-rule``)."""
        ...

    @property
    def mass_diagonal(self) -> NDArray[np.float64]:
        """Lumped mass of each DOF [kg] (dof,): the metric of the Levenberg-Marquardt shift."""
        ...

    @property
    def rigid_modes(self) -> NDArray[np.float64] | None:
        """Rigid modes to hold, (dof, k) columns r_j, or None: Newton keeps r_j . M dq = 0
        and reports the reaction (``docs/engine.md#rigid-modes``)."""
        ...

    @property
    def energy_scale(self) -> float:
        """Magnitude of the terms the energy sums [J] (about E V): sets its round-off."""
        ...

    @property
    def size(self) -> float:
        """Size L of the physical body [m]: an unsupported mode's step is bounded to about L."""
        ...

    def begin_line_search(self, q: NDArray[np.float64], dq: NDArray[np.float64]) -> float:
        """Largest collision-free fraction of the step q -> q + dq, in [0, 1]."""
        ...

    def end_line_search(self) -> None:
        """Release whatever :meth:`begin_line_search` prepared."""
        ...

    def runaway(self, q0: NDArray[np.float64], q: NDArray[np.float64]) -> str | None:
        """Why the solve from ``q0`` should stop at the iterate ``q`` as running away (a motion
        cut-off the options set), in words, or None to go on."""
        ...


@dataclass(frozen=True)
class NewtonReport:
    """Outcome of one Newton solve (a report is only made for a converged solve).

    Attributes:
        converged: True (a solve that does not converge raises instead).
        iterations: Newton iterations (linear solves) taken; 0 when the start was converged.
        residual: Total unbalanced force at the solution [N] (``docs/engine.md#convergence-rule``).
        tolerance: What it had to be below: ``residual_tolerance`` times the load scale [N].
        step_norm: |dq|_inf of the last step taken [m] (0 without a step).
        gradient_norm: |g|_inf at the solution [N].
        energy: Final energy [J].
        backtracks: Line-search halvings in total.
        min_ccd_fraction: Smallest CCD step fraction seen (1 = never limited).
        max_direction: Largest unclamped Newton direction |dq|_inf seen [m].
        rigid_reaction: Force that holds the constrained rigid modes at the solution [N] (0
            without; ``docs/engine.md#rigid-modes``).
        held_modes: Rigid modes held (``NewtonProblem.rigid_modes``).
        timings: Wall-clock seconds per phase ("assemble", "solve", "line_search").
    """

    converged: bool
    iterations: int
    residual: float
    tolerance: float
    step_norm: float
    gradient_norm: float
    energy: float
    backtracks: int
    min_ccd_fraction: float
    max_direction: float = 0.0
    rigid_reaction: float = 0.0
    held_modes: int = 0
    timings: dict[str, float] = field(default_factory=dict)


def minimize(problem: NewtonProblem, q0: NDArray[np.float64], *, options: SolveOptions,
             solver: LinearSolver, step: int = 0, stage: str | None = None
             ) -> tuple[NDArray[np.float64], NewtonReport]:
    """Minimise ``problem`` from ``q0`` by projected Newton.

    Args:
        problem: Energy, derivatives, force residual, CCD bound.
        q0: Start DOFs (dof,), collision free.
        options: Residual tolerance, iteration limit, step clamp, minimum step fraction (the
            motion cut-offs are the problem's, :meth:`NewtonProblem.runaway`).
        solver: Sparse SPD solver.
        step: Load-step index, for error messages.
        stage: What is being solved, in words, for error messages (default "step <step>").

    Returns:
        The minimiser (dof,) and a :class:`NewtonReport`.

    Raises:
        SolverDivergedError: not converged in ``max_newton_iterations``, a line search without
            decrease, a failed factorisation, a non-finite energy or a run-away iterate.
    """
    q = np.array(q0, dtype=float)
    timings = {"assemble": 0.0, "solve": 0.0, "line_search": 0.0}
    backtracks = 0
    min_ccd = 1.0
    step_norm = 0.0
    max_direction = 0.0
    mass = problem.mass_diagonal
    shift_scale = 1.0 / (float(mass[:-1].sum()) / 3.0 * problem.size)
    modes = problem.rigid_modes
    # Constraint rows C = r^T M: C dq = 0 keeps the mass-weighted rigid motion fixed, and the
    # reaction C^T mu that holds it is a body load (a d'Alembert force) on the object.
    constraint = None if modes is None else (mass[:, None] * modes).T
    reaction = 0.0

    def blow_up() -> str:
        if max_direction > BLOW_UP_SIZES * problem.size:
            return (f"; the Newton direction reached {max_direction:.3g} m, "
                    f"{max_direction / problem.size:.3g} object sizes: a rigid mode without "
                    f"support (no equilibrium nearby)")
        return ""

    assembled = None
    for iteration in range(options.max_newton_iterations + 1):
        t0 = time.perf_counter()
        # The Hessian only once the gradient says the iterate has not converged.
        h: SolverMatrix | None
        if assembled is None:
            energy, g = problem.energy_gradient(q)
            h = None
        else:
            energy, g, h = assembled
        assembled = None
        t1 = time.perf_counter()
        timings["assemble"] += t1 - t0
        g_norm = float(np.abs(g).max(initial=0.0))
        if not (np.isfinite(energy) and np.isfinite(g).all()):
            raise SolverDivergedError("energy or gradient is not finite", residual=g_norm,
                                      iterations=iteration, step=step, stage=stage)
        free = g
        if constraint is not None:
            # The part of g the constrained modes hold (least squares in the constraint rows).
            mu = np.linalg.lstsq(constraint @ constraint.T, constraint @ g, rcond=None)[0]
            free = g - constraint.T @ mu
            reaction = problem.force_residual(constraint.T @ mu)[0]
        residual, scale = problem.force_residual(free)
        tolerance = float(options.residual_tolerance * scale)
        if residual <= tolerance:
            if reaction > RIGID_REACTION_LIMIT * scale:
                raise SolverDivergedError(
                    f"no equilibrium: {reaction:.3e} N (> {RIGID_REACTION_LIMIT:g} x the load "
                    f"scale {scale:.3e} N) hold the rigid modes the frictionless contact does "
                    f"not fix (the object would slide or turn away)", residual=reaction,
                    iterations=iteration, step=step, stage=stage)
            held = 0 if constraint is None else constraint.shape[0]
            return q, NewtonReport(True, iteration, residual, tolerance, step_norm, g_norm,
                                   energy, backtracks, min_ccd, max_direction, reaction,
                                   held, timings)
        if iteration == options.max_newton_iterations:
            break
        if h is None:
            t_h = time.perf_counter()
            h = problem.hessian(q)
            t1 = time.perf_counter()  # the solve's clock starts after the Hessian
            timings["assemble"] += t1 - t_h
        # Levenberg-Marquardt: lambda = residual / (M L) [1/s^2] moves a free body under its
        # whole unbalanced force by about L, and vanishes as the residual does.
        h = add_diagonal(h, residual * shift_scale * mass)
        try:
            if constraint is None:
                dq = -solver.solve(h, g)
            else:
                # Newton step on C dq = 0: dq = -Y_g + Y_C (C Y_C)^-1 C Y_g, one factorisation.
                y = solver.solve(h, np.column_stack([g, constraint.T]))
                y_g, y_c = y[:, 0], y[:, 1:]
                dq = -y_g + y_c @ np.linalg.solve(constraint @ y_c, constraint @ y_g)
        except LinearSolveError as error:
            raise SolverDivergedError(f"linear solve failed: {error}", residual=residual,
                                      iterations=iteration, step=step,
                                      stage=stage) from error
        t2 = time.perf_counter()
        timings["solve"] += t2 - t1
        step_norm = float(np.abs(dq).max(initial=0.0))
        if not np.isfinite(step_norm):
            raise SolverDivergedError("Newton direction is not finite", residual=residual,
                                      iterations=iteration, step=step, stage=stage)
        max_direction = max(max_direction, step_norm)
        if step_norm > options.max_step:
            dq *= options.max_step / step_norm
            step_norm = options.max_step
        alpha = problem.begin_line_search(q, dq)
        ccd = alpha
        min_ccd = min(min_ccd, alpha)
        slope = float(g @ dq)
        # What the energy can resolve: a stiff object's elastic energy sums per-tet terms of
        # order E V that cancel, so its round-off is ENERGY_ROUNDOFF E V, not relative to |E|.
        noise = 1e-12 * abs(energy) + ENERGY_ROUNDOFF * problem.energy_scale
        accepted = False
        try:
            while alpha >= options.min_step_fraction and -slope * alpha > noise:
                trial = q + alpha * dq
                e_trial = problem.energy(trial)
                if np.isfinite(e_trial) and e_trial <= energy + ARMIJO * alpha * slope + noise:
                    accepted = True
                    break
                alpha *= BACKTRACK
                backtracks += 1
        finally:
            problem.end_line_search()
        if not accepted and ccd >= options.min_step_fraction:
            # The energy cannot tell (the decrement is below its round-off): the force
            # residual, which has no such cancellation, judges the step instead.
            alpha = ccd
            for _ in range(RESIDUAL_BACKTRACKS):
                trial = q + alpha * dq
                candidate = problem.energy_gradient_hessian(trial)
                g_trial = candidate[1]
                if constraint is not None and np.isfinite(g_trial).all():
                    g_trial = g_trial - constraint.T @ np.linalg.lstsq(
                        constraint @ constraint.T, constraint @ g_trial, rcond=None)[0]
                if (np.isfinite(candidate[0]) and np.isfinite(g_trial).all()
                        and problem.force_residual(g_trial)[0] < (1.0 - ARMIJO * alpha) * residual):
                    accepted, assembled = True, candidate
                    break
                alpha *= BACKTRACK
                backtracks += 1
        timings["line_search"] += time.perf_counter() - t2
        if not accepted:
            raise SolverDivergedError(
                f"line search found no decrease of the energy or the force residual (step "
                f"fraction {alpha:.3e}, |dq| = {step_norm:.3e} m, decrement {-slope:.3e} J at "
                f"energy {energy:.6e} J) with an unbalanced force of {residual:.3e} N > "
                f"{tolerance:.3e} N{blow_up()}",
                residual=residual, iterations=iteration + 1, step=step, stage=stage)
        q = trial
        runaway = problem.runaway(q0, q)
        if runaway is not None:
            raise SolverDivergedError(runaway, residual=residual, iterations=iteration + 1,
                                      step=step, stage=stage)
        logger.debug("newton %d: E=%.9e r=%.3e N (tol %.3e) |g|=%.3e |dq|=%.3e alpha=%.3g",
                     iteration, energy, residual, tolerance, g_norm, step_norm, alpha)
    raise SolverDivergedError(
        f"Newton did not converge in {options.max_newton_iterations} iterations (unbalanced "
        f"force {residual:.3e} N > {tolerance:.3e} N = {options.residual_tolerance:g} x the "
        f"load scale {scale:.3e} N){blow_up()}",
        residual=residual, iterations=options.max_newton_iterations, step=step, stage=stage)

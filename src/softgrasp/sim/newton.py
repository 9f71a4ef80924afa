"""Projected Newton with a CCD-bounded Armijo line search (``docs/engine.md#newton``).

The problem supplies the energy, its gradient and a PSD (projected + shifted) Hessian, and the
largest collision-free fraction of a step. Each iteration:

1. solve H dq = -g with a sparse Cholesky factorisation;
2. converged if |dq|_inf < tol (the tiny step is still taken when collision free);
3. clamp |dq|_inf to ``max_step`` (unbounded steps crash CCD, ``docs/engine.md#ipctk-traps``);
4. alpha = CCD fraction, then Armijo backtracking from alpha (the line-search energies reuse the
   CCD candidates).

A solve that does not converge within ``max_newton_iterations``, whose step collapses (alpha below
``min_step_fraction``) or whose energy becomes non-finite raises
:class:`~softgrasp.errors.SolverDivergedError` with the step, residual and iterations.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from softgrasp.errors import SolverDivergedError
from softgrasp.fem.linear_solver import LinearSolveError, LinearSolver, SolverMatrix
from softgrasp.sim.settings import SolveOptions

__all__ = ["NewtonProblem", "NewtonReport", "minimize"]

logger = logging.getLogger(__name__)

ARMIJO = 1e-4
BACKTRACK = 0.5
MAX_BACKTRACKS = 40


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

    def begin_line_search(self, q: NDArray[np.float64], dq: NDArray[np.float64]) -> float:
        """Largest collision-free fraction of the step q -> q + dq, in [0, 1]."""
        ...

    def end_line_search(self) -> None:
        """Release whatever :meth:`begin_line_search` prepared."""
        ...

    def motion(self, q0: NDArray[np.float64], q: NDArray[np.float64]) -> float:
        """Largest coordinate change [m] of the physical body between two iterates."""
        ...


@dataclass(frozen=True)
class NewtonReport:
    """Outcome of one Newton solve.

    Attributes:
        converged: Whether |dq|_inf fell below the tolerance.
        iterations: Newton iterations (linear solves) taken.
        step_norm: Last |dq|_inf [m].
        gradient_norm: Last |g|_inf [N].
        energy: Final energy [J].
        backtracks: Line-search halvings in total.
        min_ccd_fraction: Smallest CCD step fraction seen (1 = never limited).
        timings: Wall-clock seconds per phase ("assemble", "solve", "line_search").
    """

    converged: bool
    iterations: int
    step_norm: float
    gradient_norm: float
    energy: float
    backtracks: int
    min_ccd_fraction: float
    timings: dict[str, float] = field(default_factory=dict)


def minimize(problem: NewtonProblem, q0: NDArray[np.float64], *, options: SolveOptions,
             solver: LinearSolver, step: int = 0) -> tuple[NDArray[np.float64], NewtonReport]:
    """Minimise ``problem`` from ``q0`` by projected Newton.

    Args:
        problem: Energy, derivatives and CCD bound.
        q0: Start DOFs (dof,), collision free.
        options: Tolerance, iteration limit, step clamp, minimum step fraction, motion cut-off.
        solver: Sparse SPD solver.
        step: Load-step index, for error messages.

    Returns:
        The minimiser (dof,) and a :class:`NewtonReport`.

    Raises:
        SolverDivergedError: no convergence, a collapsed step, a failed factorisation or a
            non-finite energy.
    """
    q = np.array(q0, dtype=float)
    timings = {"assemble": 0.0, "solve": 0.0, "line_search": 0.0}
    backtracks = 0
    min_ccd = 1.0
    step_norm = np.inf
    g_norm = np.inf
    energy = np.nan
    for iteration in range(options.max_newton_iterations):
        t0 = time.perf_counter()
        energy, g, h = problem.energy_gradient_hessian(q)
        t1 = time.perf_counter()
        timings["assemble"] += t1 - t0
        g_norm = float(np.abs(g).max(initial=0.0))
        if not (np.isfinite(energy) and np.isfinite(g).all()):
            raise SolverDivergedError("energy or gradient is not finite", step=step,
                                      residual=g_norm, iterations=iteration)
        try:
            dq = -solver.solve(h, g)
        except LinearSolveError as error:
            raise SolverDivergedError(f"linear solve failed: {error}", step=step,
                                      residual=g_norm, iterations=iteration) from error
        t2 = time.perf_counter()
        timings["solve"] += t2 - t1
        step_norm = float(np.abs(dq).max(initial=0.0))
        if not np.isfinite(step_norm):
            raise SolverDivergedError("Newton direction is not finite", step=step,
                                      residual=g_norm, iterations=iteration)
        if step_norm < options.newton_tolerance:
            # Take the (tiny) final step when it is collision free: Newton's quadratic
            # convergence then removes most of the residual force left by the |dq| criterion.
            alpha = problem.begin_line_search(q, dq)
            problem.end_line_search()
            if alpha >= 1.0:
                q = q + dq
            timings["line_search"] += time.perf_counter() - t2
            return q, NewtonReport(True, iteration + 1, step_norm, g_norm, energy, backtracks,
                                   min_ccd, timings)
        if step_norm > options.max_step:
            dq *= options.max_step / step_norm
        alpha = problem.begin_line_search(q, dq)
        min_ccd = min(min_ccd, alpha)
        slope = float(g @ dq)
        accepted = False
        try:
            for _ in range(MAX_BACKTRACKS):
                if alpha < options.min_step_fraction:
                    break
                trial = q + alpha * dq
                e_trial = problem.energy(trial)
                noise = 1e-12 * (abs(energy) + abs(e_trial))
                if np.isfinite(e_trial) and e_trial <= energy + ARMIJO * alpha * slope + noise:
                    accepted = True
                    break
                alpha *= BACKTRACK
                backtracks += 1
        finally:
            problem.end_line_search()
        timings["line_search"] += time.perf_counter() - t2
        if not accepted:
            if step_norm < 10 * options.newton_tolerance:
                # Energy round-off stalls the line search this close to the tolerance: accept.
                logger.warning("step %d: line search stalled at |dq| = %.2e m (< 10 tol); "
                               "accepted as converged", step, step_norm)
                return q, NewtonReport(True, iteration + 1, step_norm, g_norm, energy,
                                       backtracks, min_ccd, timings)
            raise SolverDivergedError(
                f"line search collapsed (step fraction {alpha:.3e}, |dq| = {step_norm:.3e} m, "
                f"decrement {-slope:.3e} J at energy {energy:.6e} J)",
                step=step, residual=step_norm, iterations=iteration + 1)
        q = trial
        if options.max_motion is not None:
            moved = problem.motion(q0, q)
            if moved > options.max_motion:
                raise SolverDivergedError(
                    f"motion grows without bound ({moved * 1e3:.1f} mm > "
                    f"{options.max_motion * 1e3:.1f} mm in one solve)", step=step,
                    residual=step_norm, iterations=iteration + 1)
        logger.debug("newton %d: E=%.9e |g|=%.3e |dq|=%.3e alpha=%.3g", iteration, energy,
                     g_norm, step_norm, alpha)
    raise SolverDivergedError(
        f"Newton did not converge in {options.max_newton_iterations} iterations "
        f"(|dq| = {step_norm:.3e} m > {options.newton_tolerance:g} m)",
        step=step, residual=step_norm, iterations=options.max_newton_iterations)

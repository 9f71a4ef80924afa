"""Sparse symmetric positive-definite solvers for the Newton step.

Every solver takes a symmetric positive-definite ``scipy.sparse`` matrix (CSR preferred; both
triangles stored, as :class:`~softgrasp.fem.neohookean.ElasticModel` returns it) and a right-hand
side, factorises, solves and returns the solution. A matrix that is not positive definite (or a
factorisation that fails) raises :class:`LinearSolveError`; there is no silent fallback.

Implementations:

- :class:`CholespySolver`: CHOLMOD supernodal Cholesky from the ``cholespy`` wheel (bundles
  CHOLMOD; pip only). It re-analyses and re-factorises on every call (its API has no separate
  numeric refactorisation).
- :class:`PardisoSolver`: MKL PARDISO via ``pypardiso`` (pip; pulls the ``mkl`` wheels), as a
  real SPD matrix (mtype 2, upper triangle), reusing its symbolic analysis. Its
  :meth:`~PardisoSolver.solve_upper` takes the upper triangle alone. Optional.
- :class:`BorderedSolver`: wraps any of them for a matrix with a dense last row and column (the
  simulator's closing DOF) by block elimination, so the factorised block keeps its pattern. It
  takes a full matrix or a :class:`BorderedMatrix` (the parts, as the simulator assembles them).
- :class:`ScipySolver`: SciPy's SuperLU (``splu`` in symmetric mode, minimum degree on A^T + A);
  always available, the fallback. Positive definiteness is checked from the pivots.

Default (``make_linear_solver("auto")``): **pardiso** when ``pypardiso`` imports, else SciPy
SuperLU, else cholespy. Measured with ``benchmarks/linear_solvers.py`` (one ``solve`` call =
conversion + factorisation + solve of the projected elastic Hessian + 1e-6 M of a squeezed
structured box; median of 9; shared 2-vCPU machine with load 3-4, so +-30 %;
``MKL_NUM_THREADS=1``; CPU ms):

    =====  =======  ====================  ========  ==========  =============
    DOF    pardiso  pardiso (re-analyse)  cholespy  scipy splu  scipy spsolve
    =====  =======  ====================  ========  ==========  =============
    1323       2.5                   5.9       9.6        11.8           16.9
    4719      21.9                  33.0     141.4       159.3          175.5
    8619      49.1                  81.9     558.0       546.1          551.3
    =====  =======  ====================  ========  ==========  =============

PARDISO is 5-11x faster than ``spsolve`` at 4.7k-8.6k DOF (the sizes where the solve dominates a
Newton iteration), single-threaded, and uses both cores when allowed. cholespy is no faster than
SuperLU at 8.6k DOF: its wheel bundles the reference (netlib) BLAS (``cholespy.libs/libblas``),
a slow BLAS for supernodal factorisation, and it re-analyses on every call.
``pypardiso`` pulls the ``mkl`` wheels (about 1 GB installed, x86-64 Linux/Windows only), so it is
optional. Without it ``auto`` picks SuperLU: over six runs at 8.6k DOF it was as fast as or
20-40 % faster than cholespy (434-636 against 551-1183 ms wall), tied at 4.7k, and 1.2-1.5x
slower only at 1.3k DOF (11-21 against 10-15 ms), where the solve is cheap anyway.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, TypeAlias, runtime_checkable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike, NDArray

from softgrasp.errors import InvalidConfigError, SoftGraspError

__all__ = [
    "BorderedMatrix",
    "BorderedSolver",
    "CholespySolver",
    "LinearSolveError",
    "LinearSolver",
    "PardisoSolver",
    "ScipySolver",
    "SolverMatrix",
    "add_diagonal",
    "available_linear_solvers",
    "make_linear_solver",
    "set_mkl_threads",
]


class LinearSolveError(SoftGraspError, RuntimeError):
    """A sparse factorisation failed, typically because the matrix is not positive definite."""


@dataclass(frozen=True, eq=False)
class BorderedMatrix:
    """A symmetric matrix A = [[K, c], [c^T, d]] kept as its parts, as an assembler that knows
    the structure produces it (the simulator's Newton matrix, ``docs/engine.md#bordered-solve``).

    :class:`BorderedSolver` solves it without extracting the parts from a full matrix; every
    other solver takes :meth:`tocsr`.

    Attributes:
        block: K (m, m), canonical CSR (sorted indices, no duplicates, no stored zeros), both
            triangles.
        border: c, shape (m,) (exact zeros where A stores no entry).
        corner: d.
        upper: K's upper triangle (canonical CSR, int32 indices), if the assembler has it
            (PARDISO reads only that); None derives it from ``block`` when needed.
    """

    block: sp.csr_matrix
    border: NDArray[np.float64]
    corner: float
    upper: sp.csr_matrix | None = None

    @property
    def shape(self) -> tuple[int, int]:
        """(m + 1, m + 1)."""
        n = self.block.shape[0] + 1
        return n, n

    def tocsr(self) -> sp.csr_matrix:
        """A as one canonical CSR matrix (m + 1, m + 1); zero border entries are not stored."""
        m = self.block.shape[0]
        columns = np.flatnonzero(self.border)
        border = sp.csr_matrix((self.border[columns], columns, [0, len(columns)]), shape=(1, m))
        return sp.bmat([[self.block, border.T], [border, sp.csr_matrix([[self.corner]])]],
                       format="csr")


SolverMatrix: TypeAlias = "sp.spmatrix | sp.sparray | BorderedMatrix"
"""What :meth:`LinearSolver.solve` takes: a sparse matrix, or a :class:`BorderedMatrix`."""


@runtime_checkable
class LinearSolver(Protocol):
    """Solves A x = b for a sparse symmetric positive-definite A."""

    name: str

    def solve(self, matrix: SolverMatrix, rhs: ArrayLike) -> NDArray[np.float64]:
        """Return x with ``matrix @ x = rhs``; ``rhs`` shape (n,) or (n, k).

        Raises:
            LinearSolveError: if the matrix is not positive definite or factorisation fails.
        """
        ...


_DIAGONAL_POSITIONS: list[tuple[NDArray, NDArray, NDArray]] = []
"""(indptr, indices, diagonal positions) of the last few patterns :func:`add_diagonal` saw: a
Newton solve shifts matrices of one fixed pattern (the same index arrays) every iteration."""


def _diagonal_positions(matrix: sp.csr_matrix) -> NDArray:
    for indptr, indices, positions in _DIAGONAL_POSITIONS:
        if matrix.indptr is indptr and matrix.indices is indices:
            return positions
    positions = np.flatnonzero(matrix.indices == _row_ids(matrix.indptr))
    # The arrays are held here, so an identity match is never a recycled id.
    _DIAGONAL_POSITIONS[:] = [(matrix.indptr, matrix.indices, positions),
                              *_DIAGONAL_POSITIONS[:3]]
    return positions


def _plus_diagonal(matrix: sp.csr_matrix, diagonal: NDArray[np.float64]) -> sp.csr_matrix:
    """``matrix + diag(diagonal)`` for a canonical CSR matrix: into its stored diagonal entries
    when it has them all (the pattern stays, no sparse sum), else by a sparse sum."""
    positions = _diagonal_positions(matrix)
    if len(positions) != matrix.shape[0]:
        total = (matrix + sp.diags(diagonal, format="csr")).tocsr()
        total.sort_indices()
        return total
    data = matrix.data.copy()
    data[positions] += diagonal
    return sp.csr_matrix((data, matrix.indices, matrix.indptr), shape=matrix.shape)


def add_diagonal(matrix: SolverMatrix, diagonal: ArrayLike) -> SolverMatrix:
    """A new matrix ``matrix + diag(diagonal)`` of the same kind; the input is not changed.

    Args:
        matrix: (n, n) sparse matrix or :class:`BorderedMatrix`.
        diagonal: (n,) values added to the diagonal.
    """
    d = np.asarray(diagonal, dtype=np.float64)
    if isinstance(matrix, BorderedMatrix):
        m = matrix.block.shape[0]
        upper = None if matrix.upper is None else _plus_diagonal(matrix.upper, d[:m])
        return BorderedMatrix(_plus_diagonal(matrix.block, d[:m]), matrix.border,
                              float(matrix.corner + d[m]), upper)
    a = sp.csr_matrix(matrix, dtype=np.float64)
    a.sum_duplicates()
    return _plus_diagonal(a, d)


def _check(matrix: SolverMatrix, rhs: ArrayLike) -> tuple[sp.csr_matrix, NDArray[np.float64]]:
    if isinstance(matrix, BorderedMatrix):
        matrix = matrix.tocsr()
    a = sp.csr_matrix(matrix, dtype=np.float64)
    if a.shape[0] != a.shape[1]:
        raise LinearSolveError(f"matrix must be square, got shape {a.shape}")
    b = np.ascontiguousarray(rhs, dtype=np.float64)
    if b.shape[0] != a.shape[0] or b.ndim not in (1, 2):
        raise LinearSolveError(
            f"rhs must have shape ({a.shape[0]},) or ({a.shape[0]}, k), got {b.shape}"
        )
    if not np.isfinite(a.data).all() or not np.isfinite(b).all():
        raise LinearSolveError("matrix or rhs contains NaN or inf")
    return a, b


def _row_ids(indptr: NDArray) -> NDArray[np.int32]:
    """The row of every stored entry of a CSR matrix."""
    return np.repeat(np.arange(len(indptr) - 1, dtype=np.int32), np.diff(indptr))


def _leading_entries(a: sp.csr_matrix, size: int, keep: NDArray[np.bool_]) -> sp.csr_matrix:
    """The (size, size) CSR matrix of the entries of ``a``'s first ``size`` rows that ``keep``
    (a mask over those entries) selects; int32 indices, as PARDISO takes them."""
    head = a.indptr[size]
    rows = _row_ids(a.indptr[: size + 1])
    indptr = np.zeros(size + 1, dtype=np.int32)
    np.cumsum(np.bincount(rows[keep], minlength=size), out=indptr[1:])
    indices = a.indices[:head][keep].astype(np.int32, copy=False)
    return sp.csr_matrix((a.data[:head][keep], indices, indptr), shape=(size, size))


class CholespySolver:
    """CHOLMOD Cholesky through ``cholespy`` (CPU, double precision)."""

    name = "cholespy"

    def __init__(self) -> None:
        import cholespy  # noqa: F401  (fail at construction, not at first solve)

    def solve(self, matrix: SolverMatrix, rhs: ArrayLike) -> NDArray[np.float64]:
        import cholespy

        a, b = _check(matrix, rhs)
        # cholespy reads only the lower triangle; passing it halves the copy into CHOLMOD.
        lower = sp.tril(a, format="csr")
        lower.sort_indices()
        try:
            factor = cholespy.CholeskySolverD(
                a.shape[0],
                lower.indptr.astype(np.int32),
                lower.indices.astype(np.int32),
                np.ascontiguousarray(lower.data),
                cholespy.MatrixType.CSR,
            )
        except (ValueError, RuntimeError) as error:
            raise LinearSolveError(
                f"CHOLMOD factorisation of the {a.shape[0]}x{a.shape[0]} matrix failed: {error}"
                " (is the Hessian positive definite? add a diagonal shift)"
            ) from None
        x = np.zeros_like(b)
        factor.solve(b, x)
        return x


class PardisoSolver:
    """MKL PARDISO through ``pypardiso``, real symmetric positive-definite mode (mtype 2).

    The solver keeps one PARDISO handle for its lifetime (creating a handle costs ~100 ms: MKL is
    located and initialised), and it reuses the symbolic analysis (METIS ordering) while the
    sparsity pattern of the upper triangle is unchanged, so a Newton loop whose Hessian keeps its
    pattern pays only the numeric factorisation. (Factorising on the union of the patterns seen,
    so that contact pairs coming and going never force a new analysis, was measured and is no
    faster: the extra fill-in costs what the analyses save. The simulator instead wraps it in
    :class:`BorderedSolver`, which keeps the closing DOF, whose row is what contacts change, out
    of the factorised block: 0 analyses instead of 200 in 417 shake solves at 1422 vertices.)

    Args:
        reuse_analysis: Reuse the symbolic analysis while the pattern is unchanged (default);
            ``False`` re-analyses on every call (for benchmarks).
    """

    def __init__(self, *, reuse_analysis: bool = True) -> None:
        self.name = "pardiso" if reuse_analysis else "pardiso-reanalyse"
        self._solver = _pardiso_handle()
        self._pattern: tuple[NDArray, NDArray] | None = None
        self.reuse_analysis = reuse_analysis
        self.analyses = 0

    def solve(self, matrix: SolverMatrix, rhs: ArrayLike) -> NDArray[np.float64]:
        a, b = _check(matrix, rhs)
        n = a.shape[0]
        a.sum_duplicates()  # canonical: sorted column indices, no duplicates
        # The upper triangle by a mask (scipy's triu costs as much as a small factorisation).
        return self._solve_upper(_leading_entries(a, n, a.indices >= _row_ids(a.indptr)), b)

    def solve_upper(self, upper: sp.csr_matrix, rhs: ArrayLike) -> NDArray[np.float64]:
        """Solve with the matrix given by its upper triangle (canonical CSR, int32 indices, the
        diagonal included), which is all PARDISO reads; an assembler with a fixed pattern has it
        without extracting it. Same result and errors as :meth:`solve` on the full matrix.

        Passing the same read-only ``indptr`` and ``indices`` arrays again skips the pattern
        comparison.
        """
        n = upper.shape[0]
        b = np.ascontiguousarray(rhs, dtype=np.float64)
        if upper.shape != (n, n) or b.shape[0] != n or b.ndim not in (1, 2):
            raise LinearSolveError(f"upper triangle {upper.shape} and rhs {b.shape} do not fit")
        if not np.isfinite(upper.data).all() or not np.isfinite(b).all():
            raise LinearSolveError("matrix or rhs contains NaN or inf")
        return self._solve_upper(upper, b)

    def _same_pattern(self, indptr: NDArray, indices: NDArray) -> bool:
        if not self.reuse_analysis or self._pattern is None:
            return False
        old_indptr, old_indices = self._pattern
        if (old_indptr is indptr and old_indices is indices and not indptr.flags.writeable
                and not indices.flags.writeable):
            return True  # the caller's fixed pattern: unchanged by construction
        return bool(np.array_equal(old_indptr, indptr) and np.array_equal(old_indices, indices))

    def _solve_upper(self, upper: sp.csr_matrix, b: NDArray[np.float64]) -> NDArray[np.float64]:
        from pypardiso.pardiso_wrapper import PyPardisoError

        n = upper.shape[0]
        indptr, indices = upper.indptr, upper.indices
        if np.diff(indptr).min(initial=1) == 0:
            raise LinearSolveError(
                f"matrix ({n}x{n}) has an empty row: not positive definite"
            )
        same_pattern = self._same_pattern(indptr, indices)
        solver = self._solver
        solver.set_iparm(12, 0)  # CSR input, no transpose
        solver.set_phase(23 if same_pattern else 13)  # 23: factorise + solve, 13: + analysis
        try:
            x = solver._call_pardiso(upper, np.asfortranarray(b))
        except PyPardisoError as error:
            self._pattern = None
            raise LinearSolveError(
                f"PARDISO failed on the {n}x{n} matrix: {error} (error -4 "
                "is a zero or negative pivot: the matrix is not positive definite; add a "
                "diagonal shift)"
            ) from None
        self.analyses += not same_pattern
        self._pattern = (indptr, indices)
        return np.asarray(x, dtype=np.float64).reshape(b.shape)

    def __del__(self) -> None:
        solver = getattr(self, "_solver", None)
        if solver is not None and self._pattern is not None:
            try:
                solver.free_memory(everything=True)
            except Exception:  # noqa: BLE001 - interpreter shutdown: nothing left to free
                pass


MKL_RUNTIME_VARIABLE = "PYPARDISO_MKL_RT"
"""pypardiso's documented variable for the path of MKL's runtime library."""


def _pardiso_handle() -> Any:
    """A new PARDISO handle (real SPD, mtype 2).

    pypardiso looks for MKL's runtime library in every constructor (``find_library`` runs
    compiler and linker subprocesses: 0.35 s per handle, measured), so the handle is made with
    the library pypardiso already loaded at import, named through its own variable for that.
    """
    import pypardiso

    loaded = getattr(getattr(pypardiso.ps, "libmkl", None), "_name", None)
    if not loaded or MKL_RUNTIME_VARIABLE in os.environ:
        return pypardiso.PyPardisoSolver(mtype=2)
    os.environ[MKL_RUNTIME_VARIABLE] = loaded
    try:
        return pypardiso.PyPardisoSolver(mtype=2)
    finally:
        del os.environ[MKL_RUNTIME_VARIABLE]


def set_mkl_threads(count: int | None = None) -> int:
    """Set the number of threads MKL (PARDISO) uses, process-wide, and return it.

    Args:
        count: Threads (>= 1); None keeps ``MKL_NUM_THREADS`` from the environment when it is
            set, else 1.

    Before MKL is loaded this sets ``MKL_NUM_THREADS`` (MKL reads it when it loads); once
    pypardiso has loaded MKL it calls ``MKL_Set_Num_Threads`` as well.

    Raises:
        InvalidConfigError: for a count below 1 or a non-integer ``MKL_NUM_THREADS``.
    """
    import sys

    if count is None:
        text = os.environ.get("MKL_NUM_THREADS", "1")
        try:
            count = int(text)
        except ValueError:
            raise InvalidConfigError(f"MKL_NUM_THREADS must be an integer >= 1, got {text!r}; "
                                    "unset it or set a count") from None
    if isinstance(count, bool) or not isinstance(count, int | np.integer) or count < 1:
        raise InvalidConfigError(f"MKL thread count must be an int >= 1, got {count!r}")
    count = int(count)
    os.environ["MKL_NUM_THREADS"] = str(count)
    pypardiso = sys.modules.get("pypardiso")
    library = getattr(getattr(pypardiso, "ps", None), "libmkl", None)
    if library is not None:  # already loaded: the environment is read only at load
        import ctypes

        library.MKL_Set_Num_Threads(ctypes.c_int(count))
    return count


class BorderedSolver:
    """Solves a matrix with a dense last row and column through its leading block.

    For A = [[K, c], [c^T, d]] (K of size m = n - 1), block elimination gives

        K [y, z] = [b_u, c],   S = d - c . z,   x_s = (b_s - c . y) / S,   x_u = y - z x_s,

    one factorisation of K with two right-hand sides. The simulator's closing DOF is such a
    border: it couples to every object vertex touching a finger, so the pattern of A changes
    whenever a contact pair comes or goes, while the pattern of K (elastic couplings plus
    per-vertex contact blocks) stays fixed, and a solver that reuses its symbolic analysis
    (PARDISO) re-analyses only when K's pattern changes. A is positive definite iff K is and
    S > 0; a non-positive S raises :class:`LinearSolveError`.

    Args:
        inner: Solver for the leading block K.
    """

    def __init__(self, inner: LinearSolver) -> None:
        self.inner = inner
        self.name = f"{inner.name}-bordered"

    def solve(self, matrix: SolverMatrix, rhs: ArrayLike) -> NDArray[np.float64]:
        if isinstance(matrix, BorderedMatrix):
            return self._solve_parts(matrix.block, matrix.border, matrix.corner, rhs,
                                     matrix.upper)
        a, b = _check(matrix, rhs)
        n = a.shape[0]
        if n < 2:
            return self.inner.solve(a, b)
        m = n - 1
        a.sum_duplicates()
        # Leading block: rows < m, columns < m (a mask; slicing with scipy costs more).
        head = a.indptr[m]
        block = _leading_entries(a, m, a.indices[:head] < m)
        # The border from the last row (A is symmetric).
        last_cols = a.indices[head:]
        last_vals = a.data[head:]
        border = np.zeros(m)
        off_diagonal = last_cols < m
        border[last_cols[off_diagonal]] = last_vals[off_diagonal]
        corner = float(last_vals[~off_diagonal].sum())
        return self._solve_parts(block, border, corner, b, None)

    def _solve_parts(self, block: sp.csr_matrix, border: NDArray[np.float64], corner: float,
                     rhs: ArrayLike, upper: sp.csr_matrix | None) -> NDArray[np.float64]:
        m = block.shape[0]
        n = m + 1
        b = np.ascontiguousarray(rhs, dtype=np.float64)
        if b.shape[0] != n or b.ndim not in (1, 2) or border.shape != (m,):
            raise LinearSolveError(f"rhs must have shape ({n},) or ({n}, k), got {b.shape}")
        if not (np.isfinite(block.data).all() and np.isfinite(border).all()
                and np.isfinite(corner) and np.isfinite(b).all()):
            raise LinearSolveError("matrix or rhs contains NaN or inf")
        b2 = b.reshape(n, -1)
        coupled = bool(border.any())
        columns = np.column_stack([b2[:m], border]) if coupled else b2[:m]
        if upper is not None and isinstance(self.inner, PardisoSolver):
            solution = self.inner.solve_upper(upper, columns)
        else:
            solution = self.inner.solve(block, columns)
        solution = solution.reshape(m, -1)
        y = solution[:, : b2.shape[1]]
        z = solution[:, -1] if coupled else np.zeros(m)
        schur = corner - float(border @ z)
        if not (np.isfinite(schur) and schur > 1e-14 * max(abs(corner), 1e-300)):
            raise LinearSolveError(
                f"the {n}x{n} matrix is not positive definite: its Schur complement on the "
                f"last DOF is {schur:.3e} (corner {corner:.3e}); add a diagonal shift"
            )
        x_last = (b2[m] - border @ y) / schur
        x = np.empty_like(b2)
        x[:m] = y - np.outer(z, x_last)
        x[m] = x_last
        return x.reshape(b.shape)


class ScipySolver:
    """SciPy SuperLU; the always-available fallback.

    Args:
        method: ``"splu"`` (symmetric mode, positive definiteness checked from the pivots) or
            ``"spsolve"`` (plain :func:`scipy.sparse.linalg.spsolve`, no check; for comparison).
    """

    def __init__(self, *, method: str = "splu") -> None:
        if method not in ("splu", "spsolve"):
            raise ValueError(f"method must be 'splu' or 'spsolve', got {method!r}")
        self.method = method
        self.name = "scipy" if method == "splu" else "scipy-spsolve"

    def solve(self, matrix: SolverMatrix, rhs: ArrayLike) -> NDArray[np.float64]:
        a, b = _check(matrix, rhs)
        if self.method == "spsolve":
            x = spla.spsolve(a.tocsc(), b)
            if not np.isfinite(x).all():
                raise LinearSolveError(f"spsolve failed on the {a.shape[0]}x{a.shape[0]} matrix")
            return np.asarray(x).reshape(b.shape)
        try:
            # Symmetric mode: diagonal pivots and a symmetric ordering, i.e. an LDL^T in
            # disguise, so the matrix is positive definite iff every pivot (diag U) is > 0.
            lu = spla.splu(
                a.tocsc(),
                permc_spec="MMD_AT_PLUS_A",
                diag_pivot_thresh=0.0,
                options={"SymmetricMode": True},
            )
        except RuntimeError as error:
            raise LinearSolveError(
                f"SuperLU factorisation of the {a.shape[0]}x{a.shape[0]} matrix failed: {error}"
            ) from None
        pivots = lu.U.diagonal()
        symmetric = np.array_equal(lu.perm_r, lu.perm_c)
        if not symmetric or not (pivots > 0.0).all():
            bad = int(np.count_nonzero(pivots <= 0.0))
            raise LinearSolveError(
                f"matrix ({a.shape[0]}x{a.shape[0]}) is not positive definite: {bad} non-positive "
                f"pivots (min {pivots.min():.3e}); add a diagonal shift"
                if symmetric
                else "SuperLU pivoted off the diagonal: matrix is not symmetric positive definite"
            )
        return lu.solve(b)


_FACTORIES: dict[str, Callable[[], LinearSolver]] = {
    "cholespy": CholespySolver,
    "pardiso": PardisoSolver,
    "scipy": ScipySolver,
    "pardiso-reanalyse": lambda: PardisoSolver(reuse_analysis=False),
    "scipy-spsolve": lambda: ScipySolver(method="spsolve"),
}

# Fastest first, from benchmarks/linear_solvers.py (see the module docstring).
_AUTO_ORDER = ("pardiso", "scipy", "cholespy")


def available_linear_solvers() -> list[str]:
    """Names accepted by :func:`make_linear_solver` whose packages import here."""
    names = []
    for name, factory in _FACTORIES.items():
        try:
            factory()
        except ImportError:
            continue
        names.append(name)
    return names


def make_linear_solver(name: str = "auto") -> LinearSolver:
    """Build a linear solver by name.

    Args:
        name: ``"auto"`` (the fastest installed, see the module docstring), ``"cholespy"``,
            ``"pardiso"``, ``"scipy"`` or ``"scipy-spsolve"``.

    Raises:
        ValueError: for an unknown name.
        ImportError: if the named solver's package is not installed.
    """
    if name == "auto":
        for candidate in _AUTO_ORDER:
            try:
                return _FACTORIES[candidate]()
            except ImportError:
                continue
        return ScipySolver()
    if name not in _FACTORIES:
        raise ValueError(
            f"unknown linear solver {name!r}; choose 'auto' or one of {sorted(_FACTORIES)}"
        )
    return _FACTORIES[name]()

"""Thread counts of the simulator's libraries, set explicitly (``docs/engine.md#threads``).

Nothing in :mod:`softgrasp.sim` changes a process-wide setting when it is imported or when a
model is built; :func:`configure_threads` is the one place that does, and the CLI, the
experiments and the benchmarks call it before they simulate. Library users who want the numbers
the CLI gives should call it too.
"""

from __future__ import annotations

from softgrasp.errors import InvalidConfigError
from softgrasp.fem.linear_solver import set_mkl_threads
from softgrasp.sim import _ipc

__all__ = ["DEFAULT_IPC_THREADS", "configure_threads"]

DEFAULT_IPC_THREADS = 1
"""ipctk threads by default. One thread makes runs reproducible: with more TBB threads ipctk
1.6.1 occasionally adds or drops a near-zero-weight IMPROVED_MAX_APPROX pair between two builds
at the same positions, and on 2 cores the CPU time is the same."""


def configure_threads(*, ipc_threads: int | None = DEFAULT_IPC_THREADS,
                      mkl_threads: int | None = None) -> None:
    """Set the thread counts of ipctk and MKL (PARDISO) for this process.

    Call it before the first solve: without it the first solves use the libraries' defaults
    (several threads), whose results differ in the last bits from run to run and, in a quasi-
    static solve near the onset of slip, by more (pickup residuals after 100 iterations
    differed by 1e3 between runs while debugging); and changing MKL's count after PARDISO has
    run crashed the process once here (a segmentation fault).

    Args:
        ipc_threads: ipctk (TBB) threads, >= 1; None leaves ipctk's setting as it is.
        mkl_threads: MKL threads, >= 1; None keeps ``MKL_NUM_THREADS`` from the environment
            when it is set, else 1 (PARDISO's threads spin against ipctk's pool at these
            sizes).

    Raises:
        InvalidConfigError: for a count below 1.
    """
    if ipc_threads is not None:
        if isinstance(ipc_threads, bool) or not isinstance(ipc_threads, int) or ipc_threads < 1:
            raise InvalidConfigError(f"ipc_threads must be None or an int >= 1, got "
                                     f"{ipc_threads!r}")
        _ipc.set_threads(ipc_threads)
    set_mkl_threads(mkl_threads)

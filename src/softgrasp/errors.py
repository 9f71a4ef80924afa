"""Exception and warning hierarchy of softgrasp.

Every error softgrasp raises on purpose derives from :class:`SoftGraspError`, so a batch runner can
catch exactly these (and record a status) while genuine bugs still crash.
"""

from __future__ import annotations


class SoftGraspError(Exception):
    """Base class for every error softgrasp raises on purpose."""


class InvalidInputError(SoftGraspError, ValueError):
    """An argument breaks a documented precondition (shape, range, finiteness)."""


class InvalidContactsError(InvalidInputError):
    """Contact data (a :class:`~softgrasp.contacts.ContactFrame`) is malformed."""


class InvalidMeshError(InvalidInputError):
    """A mesh breaks a documented precondition (shape, dtype, orientation, manifoldness)."""


class InvalidMaterialError(InvalidInputError):
    """Material parameters are out of their physical range."""


class InvalidConfigError(InvalidInputError):
    """A configuration value or file is malformed or has unknown keys."""


class RunConfigMismatchError(InvalidConfigError):
    """A run directory holds finished grasps of a different configuration (resuming it would
    mix two experiments)."""


class InvalidGraspError(InvalidInputError):
    """A grasp pose or gripper is impossible (inside the object, never touching it, bad pose)."""


class OutputPathError(InvalidInputError):
    """An output path cannot be written (a folder where a file is wanted, a file where a folder
    is wanted, no permission, a read-only file system); checked before any work starts."""


class TrajectoryFormatError(SoftGraspError, ValueError):
    """A saved trajectory or result file cannot be read (missing field, wrong version, corrupt)."""


class RunDirectoryError(SoftGraspError, ValueError):
    """A run directory is not one, or one of its files is damaged (names the file and the fix)."""


class RunLockedError(RunDirectoryError):
    """Another process holds the run directory's lock.

    Attributes:
        pid: Process id of the holder (None when the lock file does not say).
        host: Host name of the holder ("" when unknown).
    """

    def __init__(self, message: str, *, pid: int | None = None, host: str = ""):
        super().__init__(message)
        self.pid = pid
        self.host = host


class RunFailedError(SoftGraspError, RuntimeError):
    """Every task of a run failed: there is nothing to analyse (the results table is written)."""


class SolverDivergedError(SoftGraspError, RuntimeError):
    """An implicit solve did not converge. Carries the numbers needed to debug it.

    Attributes:
        step: Load-step index at which the solve failed.
        residual: Last Newton residual: the total unbalanced force [N] (see the message).
        iterations: Newton iterations spent in that step.
        stage: What was being solved, in words (e.g. "settle on the platform",
            "squeeze step 3"); None names it by the step index.
    """

    def __init__(self, message: str, *, step: int, residual: float, iterations: int,
                 stage: str | None = None):
        where = f"step {step}" if stage is None else stage
        super().__init__(
            f"{message} ({where}, residual {residual:.3e} after {iterations} Newton iterations)"
        )
        self.step = step
        self.residual = residual
        self.iterations = iterations
        self.stage = stage

    # Keep the keyword-only fields when pickled across processes.
    def __reduce__(self) -> tuple[object, tuple[str, int, float, int, str | None]]:
        return (_rebuild_diverged, (self.args[0], self.step, self.residual, self.iterations,
                                    self.stage))


def _rebuild_diverged(message: str, step: int, residual: float, iterations: int,
                      stage: str | None = None) -> SolverDivergedError:
    error = SolverDivergedError.__new__(SolverDivergedError)
    RuntimeError.__init__(error, message)
    error.step, error.residual, error.iterations = step, residual, iterations
    error.stage = stage
    return error


class SoftGraspWarning(UserWarning):
    """Base class for data-quality notices users may filter (dropped contacts, clipping)."""


class ContactDataWarning(SoftGraspWarning):
    """Contacts were dropped or re-oriented during metric preprocessing."""


class MeshQualityWarning(SoftGraspWarning):
    """A mesh is usable but suspicious (slivers, or millimetres read as metres)."""

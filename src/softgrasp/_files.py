"""Atomic file writes, temporary-file hygiene and output-path checks.

Every file softgrasp writes goes to a temporary name in the target folder first and is then
renamed (:func:`atomic_path`), so a crash or a kill never leaves a half-written file under the
final name, and a resumed run can trust every file it finds. Temporary names match
:func:`is_temporary`; loaders skip them and :func:`remove_temporaries` sweeps them away.

Output paths are checked with :func:`check_output_file` / :func:`check_output_dir` before any
work starts, so a typo in ``--out`` is an error in the first second, not after the simulation.
"""

from __future__ import annotations

import errno
import os
import re
import threading
import uuid
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

from softgrasp.errors import OutputPathError

_TEMPORARY = re.compile(r"^\..*\.[0-9a-f]{12}\.tmp(\.[^.]+)?$")
"""``.<stem>.<12 hex>.tmp<suffix>``: the names :func:`atomic_path` and the probes use."""


def _temporary_name(target: Path, suffix: str) -> Path:
    return target.parent / f".{target.stem}.{uuid.uuid4().hex[:12]}.tmp{suffix}"


def is_temporary(path: str | os.PathLike) -> bool:
    """Whether ``path`` is a temporary file of :func:`atomic_path` (a loader must skip it)."""
    return bool(_TEMPORARY.match(Path(path).name))


def remove_temporaries(folder: str | os.PathLike) -> int:
    """Delete the temporary files left by killed writers under ``folder`` (recursively).

    Only call this while holding the folder's lock (a live writer's file would go too).
    Returns how many were removed.
    """
    folder = Path(folder)
    if not folder.is_dir():
        return 0
    removed = 0
    for path in folder.rglob(".*.tmp*"):
        if is_temporary(path) and path.is_file():
            with suppress(FileNotFoundError):
                path.unlink()
                removed += 1
    return removed


@contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it is renamed to ``path``.

    The temporary name keeps the suffix of ``path`` (libraries such as numpy, meshio and
    matplotlib pick the format from it) and starts with a dot. The file is not created here, so
    the writer creates it with the usual umask permissions. On any exception it is removed and
    ``path`` is untouched.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    temporary = _temporary_name(target, target.suffix)
    try:
        yield temporary
        os.replace(temporary, target)
    finally:
        with suppress(FileNotFoundError):
            temporary.unlink()


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (UTF-8) and return the path."""
    with atomic_path(path) as temporary:
        with open(temporary, "w", encoding="utf-8") as stream:
            stream.write(text)
            stream.flush()
            os.fsync(stream.fileno())
    return Path(path)


def _nearest_existing(path: Path) -> Path:
    """``path`` or its closest ancestor that exists."""
    for candidate in (path, *path.parents):
        if os.path.lexists(candidate):
            return candidate
    return Path(".")


def _probe(folder: Path, option: str, shown: Path) -> None:
    """Create and delete a file in ``folder``: the only test that also holds for root and for
    read-only file systems (``os.access`` says yes to root on a read-only mount)."""
    probe = _temporary_name(folder / "probe", ".probe")
    try:
        descriptor = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except OSError as error:
        raise OutputPathError(
            f"{option} {shown}: cannot write in {folder} ({error.strerror or error}); pick a "
            f"folder you can write to") from error
    os.close(descriptor)
    with suppress(OSError):
        os.unlink(probe)


def _check_ancestors(path: Path, option: str) -> Path:
    """The closest existing ancestor of ``path``, which must be a folder we can write in."""
    existing = _nearest_existing(path.parent if path.parent != path else path)
    if not existing.is_dir():
        raise OutputPathError(
            f"{option} {path}: {existing} is a file, not a folder; pick another path")
    return existing


def check_output_file(path: str | os.PathLike, *, option: str = "output") -> Path:
    """Check that a file can be written at ``path`` (nothing is created); returns it.

    Args:
        path: The output file (an existing file is replaced when written).
        option: How the user gave it (``--out``), for the message.

    Raises:
        OutputPathError: ``path`` is a folder, a parent is a file, or the folder is not
            writable (permission, read-only file system).
    """
    path = Path(path)
    if path.name in ("", ".", ".."):
        raise OutputPathError(f"{option} {path!s}: is not a file name; give e.g. "
                              f"{Path(path, 'out')}")
    if path.is_dir():
        raise OutputPathError(f"{option} {path}: is a folder; give a file name inside it, e.g. "
                              f"{path / ('out' + (path.suffix or ''))}")
    if len(path.name.encode()) > 255 - 32:  # room for the temporary name's prefix and suffix
        raise OutputPathError(f"{option} {path.name[:40]}...: the file name is too long "
                              f"({len(path.name.encode())} bytes); shorten it")
    existing = _check_ancestors(path, option)
    _probe(existing, option, path)
    return path


def check_output_dir(path: str | os.PathLike, *, option: str = "output folder") -> Path:
    """Check that ``path`` is (or can be created as) a folder we can write in; creates nothing.

    Raises:
        OutputPathError: ``path`` exists as a file, a parent is a file, or it is not writable.
    """
    path = Path(path)
    if os.path.lexists(path) and not path.is_dir():
        raise OutputPathError(f"{option} {path}: exists and is a file, not a folder; pick "
                              f"another folder or delete the file")
    if path.is_dir():
        _probe(path, option, path)
        return path
    if len(path.name.encode()) > 255:
        raise OutputPathError(f"{option} {path.name[:40]}...: the folder name is too long; "
                              f"shorten it")
    existing = _check_ancestors(path, option)
    _probe(existing, option, path)
    return path


def describe_os_error(error: OSError) -> str:
    """One line for an :class:`OSError`: the file, the reason and the usual fix."""
    name = error.filename if error.filename is not None else ""
    reason = error.strerror or str(error)
    hints = {errno.EACCES: "check the permissions", errno.EPERM: "check the permissions",
             errno.EROFS: "the file system is read-only; pick another folder",
             errno.ENOSPC: "the disk is full; free some space",
             errno.EISDIR: "it is a folder; give a file name",
             errno.ENOTDIR: "a part of the path is a file, not a folder",
             errno.EEXIST: "it exists already; pick another name",
             errno.ENOENT: "check the path"}
    text = f"{name}: {reason}" if name else reason
    hint = hints.get(error.errno or -1, "")
    return f"{text} ({hint})" if hint else text


LOCK_NAME = ".softgrasp-lock"
"""The lock file of a run directory (holds the holder's pid and host while locked)."""

_held_locks: dict[str, list[int]] = {}  # real path -> [descriptor, depth]: re-entrant per process
_held_guard = threading.Lock()


def _lock_holder(path: Path) -> tuple[int | None, str]:
    try:
        fields = path.read_text(encoding="utf-8", errors="replace").split()
    except OSError:
        return None, ""
    pid = int(fields[0]) if fields and fields[0].isdigit() else None
    return pid, fields[1] if len(fields) > 1 else ""


@contextmanager
def locked_folder(folder: str | os.PathLike, *, what: str = "run directory",
                  create: bool = True) -> Iterator[Path]:
    """Hold an exclusive lock on ``folder`` (created if missing and ``create``) for the
    ``with`` block.

    The lock is ``fcntl.flock`` on :data:`LOCK_NAME` inside the folder, so the kernel drops it
    when the holder dies (no stale locks after a kill); child processes forked while it is held
    share it until they exit. Re-entrant within one process.

    Raises:
        RunLockedError: another process holds it (the message names its pid and host).
        RunDirectoryError: ``create`` is False and the folder does not exist.
        OutputPathError: the folder cannot be created.
    """
    import socket

    from softgrasp.errors import RunDirectoryError, RunLockedError

    folder = Path(folder)
    if not create and not folder.is_dir():
        raise RunDirectoryError(f"{what} {folder}: no such folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise OutputPathError(f"{what} {folder}: cannot be created ({describe_os_error(error)})"
                              ) from error
    try:
        import fcntl
    except ImportError:  # not POSIX: no flock; say so instead of pretending to lock
        import warnings

        warnings.warn(f"{what} {folder}: this system has no fcntl.flock, so the directory is "
                      f"not locked; do not start two runs on it at once", stacklevel=3)
        yield folder
        return
    lock_path = folder / LOCK_NAME
    key = os.path.realpath(folder)
    with _held_guard:
        held = _held_locks.get(key)
        if held is not None:
            held[1] += 1
    if held is None:
        try:
            descriptor = os.open(lock_path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        except OSError as error:
            raise OutputPathError(f"{what} {folder}: cannot create its lock file "
                                  f"({describe_os_error(error)})") from error
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(descriptor)
            pid, host = _lock_holder(lock_path)
            holder = f"process {pid}" if pid is not None else "another process"
            raise RunLockedError(
                f"{what} {folder} is in use by {holder}{' on ' + host if host else ''} (a "
                f"softgrasp run or report); wait for it to finish or stop it, or pick another "
                f"folder", pid=pid, host=host) from None
        os.ftruncate(descriptor, 0)
        os.write(descriptor, f"{os.getpid()} {socket.gethostname()}\n".encode())
        with _held_guard:
            _held_locks[key] = [descriptor, 1]
    try:
        yield folder
    finally:
        with _held_guard:
            entry = _held_locks[key]
            entry[1] -= 1
            release = entry[1] == 0
            if release:
                del _held_locks[key]
        if release:
            # the file stays: deleting it would let a waiter lock a different inode
            fcntl.flock(entry[0], fcntl.LOCK_UN)
            os.close(entry[0])

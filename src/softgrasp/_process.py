"""Child processes that do not outlive their parent.

A SIGKILL of ``softgrasp run`` used to leave its pool workers running at full CPU for minutes,
writing into the run directory. :func:`die_with_parent`, called first thing in a worker, makes
the kernel kill it with its parent (Linux ``prctl(PR_SET_PDEATHSIG)``) and, as a backstop for
other systems and for the window before the call, starts a thread that exits the process once
its parent id changes.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time

PR_SET_PDEATHSIG = 1
"""``prctl`` option number (linux/prctl.h)."""

WATCHDOG_PERIOD_S = 0.5
"""How often the backstop thread looks at the parent id [s]."""


def _set_death_signal() -> bool:
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _watch(parent_pid: int) -> None:
    while True:
        time.sleep(WATCHDOG_PERIOD_S)
        if os.getppid() != parent_pid:
            os._exit(1)  # no clean-up: atomic writes leave nothing half-written


def die_with_parent(parent_pid: int | None = None) -> None:
    """Make this process exit when the process ``parent_pid`` (default: the current parent)
    dies. Call it in the child, first thing (a pool initializer, a forked target)."""
    parent = os.getppid() if parent_pid is None else int(parent_pid)
    _set_death_signal()
    if os.getppid() != parent:  # the parent died before the signal was armed
        os._exit(1)
    threading.Thread(target=_watch, args=(parent,), name="softgrasp-parent-watch",
                     daemon=True).start()

"""Run independent pieces of work in forked child processes (``docs/engine.md#forking``).

A forked child starts with a copy of the parent's memory: the model, its caches and the values
the work closes over, so the work does the same arithmetic wherever it runs, and nothing has to
be pickled except the results. Fork is only relied on on Linux.
"""

from __future__ import annotations

import logging
import multiprocessing
import time
from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["ForkedCalls", "WorkQueue", "can_fork"]

logger = logging.getLogger(__name__)


def can_fork(workers: int, tasks: int) -> bool:
    """Whether to run ``tasks`` pieces of work in forked processes with ``workers`` allowed."""
    if min(workers, tasks) <= 1:
        return False
    if "fork" not in multiprocessing.get_all_start_methods():
        logger.info("parallel work needs the fork start method; running it serially")
        return False
    return True


class ForkedCalls:
    """``function(argument)`` for each argument, each in its own forked child, started now.

    Args:
        function: Called in the child; its result must be picklable.
        arguments: One child per argument.
        name: Prefix of the child process names (``<name>-1``, ``<name>-2`` ...).
    """

    def __init__(self, function: Callable[[Any], Any], arguments: Sequence[Any], *,
                 name: str = "softgrasp-worker"):
        context = multiprocessing.get_context("fork")
        self.children = []
        for index, argument in enumerate(arguments, start=1):
            receiver, sender = context.Pipe(duplex=False)
            process = context.Process(target=_child, args=(function, argument, sender),
                                      name=f"{name}-{index}", daemon=True)
            process.start()
            sender.close()
            self.children.append((process, receiver))

    def collect(self) -> tuple[list[Any], float]:
        """Wait for every child: their results (in argument order) and their CPU time [s].

        Raises:
            RuntimeError: if a child raised or died (naming the child and the error).
        """
        results, cpu = [], 0.0
        children, self.children = self.children, []
        try:
            for process, receiver in children:
                try:
                    outcome, payload = receiver.recv()
                except EOFError:
                    outcome, payload = "error", "the process died"
                finally:
                    receiver.close()
                    process.join()
                if outcome == "error":
                    raise RuntimeError(f"{process.name} failed: {payload}")
                results.append(payload[0])
                cpu += payload[1]
        finally:
            self.children = [(p, r) for p, r in children if p.is_alive()]
            self.cancel()
        return results, cpu

    def cancel(self) -> None:
        """Stop the children that are still running (the parent no longer needs them)."""
        for process, receiver in self.children:
            process.terminate()
            process.join()
            receiver.close()
        self.children = []


class WorkQueue:
    """The indices 0 .. count - 1, each handed out once, to whichever process asks first.

    Made before the fork, it is shared by the parent and its forked children (one counter in
    shared memory under a lock), so work whose pieces cost unlike amounts is balanced as it
    runs: a process that finishes early takes the next piece instead of waiting on a fixed
    share (``docs/engine.md#forking``).

    Args:
        count: Number of pieces (>= 0).
        shared: Keep the counter in shared memory (for forked children); False keeps a plain
            one, which needs no shared memory or semaphore from the system (serial runs).
    """

    def __init__(self, count: int, *, shared: bool = True):
        if count < 0:
            raise ValueError(f"count must be >= 0, got {count}")
        self.count = count
        self._next: Any = multiprocessing.Value("q", 0) if shared else None
        self._local = 0

    def take(self) -> int | None:
        """The next index nobody has taken yet, or None when all are taken."""
        if self._next is None:
            index, self._local = self._local, self._local + 1
            return index if index < self.count else None
        with self._next.get_lock():
            index = int(self._next.value)
            if index >= self.count:
                return None
            self._next.value = index + 1
        return index

    def drain(self, function: Callable[[int], Any]) -> list[Any]:
        """``function(index)`` for every index this process takes, until none is left; the
        results in the order taken."""
        results = []
        while (index := self.take()) is not None:
            results.append(function(index))
        return results


def _child(function: Callable[[Any], Any], argument: Any, sender) -> None:
    """Body of a forked child: run the work, send (outcome, payload) back."""
    from softgrasp._process import die_with_parent

    die_with_parent()  # a killed parent (or pool worker) takes its children with it
    try:
        cpu = time.process_time()
        result = function(argument)
        sender.send(("ok", (result, time.process_time() - cpu)))
    except BaseException as error:  # noqa: BLE001 - reported to the parent, which raises
        sender.send(("error", f"{type(error).__name__}: {error}"))
    finally:
        sender.close()

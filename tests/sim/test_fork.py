"""Forked work: results in order, the children's CPU time, errors named, nothing left running."""

from __future__ import annotations

import multiprocessing
import os
import time

import pytest

from softgrasp.sim._fork import ForkedCalls, WorkQueue, can_fork

pytestmark = pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods(),
                                reason="needs the fork start method (Linux)")


def busy_square(x: int) -> int:
    end = time.process_time() + 0.05
    while time.process_time() < end:
        pass
    return x * x


def test_results_come_back_in_argument_order_with_their_cpu_time():
    offset = 10  # a closure over parent memory: the child sees it without pickling
    calls = ForkedCalls(lambda x: busy_square(x) + offset, [3, 1, 2], name="test-child")
    results, cpu = calls.collect()
    assert results == [19, 11, 14]
    assert cpu >= 0.1  # three children of 0.05 s CPU each (measured 0.15)
    assert not multiprocessing.active_children()


def test_a_failing_child_raises_with_its_name_and_stops_the_others():
    def work(x):
        if x == 1:
            raise ValueError("bad input 1")
        time.sleep(30)
        return x

    calls = ForkedCalls(work, [1, 2], name="test-child")
    with pytest.raises(RuntimeError, match=r"test-child-1 failed: ValueError: bad input 1"):
        calls.collect()
    assert not multiprocessing.active_children()


def test_cancel_stops_running_children():
    calls = ForkedCalls(lambda x: time.sleep(30), [0, 1])
    calls.cancel()
    assert not multiprocessing.active_children()


def test_forking_needs_two_workers_and_two_tasks():
    assert not can_fork(1, 4)
    assert not can_fork(4, 1)
    assert can_fork(2, 2)


def test_a_work_queue_hands_each_index_out_once_to_whoever_is_free():
    queue = WorkQueue(12)

    def work(index: int) -> tuple[int, int]:
        if index == 0:
            time.sleep(0.5)  # a costly first piece: the others should not wait on it
        return index, os.getpid()

    calls = ForkedCalls(lambda _: queue.drain(work), [None, None], name="test-queue")
    own = queue.drain(work)
    late, _ = calls.collect()
    taken = [index for part in (own, *late) for index, _ in part]
    assert sorted(taken) == list(range(12))  # every index once
    by_process = [len(part) for part in (own, *late)]
    # Whoever took index 0 is busy for 0.5 s; the others share the rest meanwhile.
    slow = next(i for i, part in enumerate((own, *late)) if any(j == 0 for j, _ in part))
    assert by_process[slow] < 12 - by_process[slow]
    assert queue.take() is None and not multiprocessing.active_children()


@pytest.mark.parametrize("shared", [True, False])
def test_a_work_queue_without_children_runs_everything_in_order(shared):
    queue = WorkQueue(3, shared=shared)
    assert queue.drain(lambda index: index * 10) == [0, 10, 20]
    assert queue.take() is None
    assert WorkQueue(0, shared=shared).drain(lambda index: index) == []
    with pytest.raises(ValueError, match="count must be >= 0"):
        WorkQueue(-1)

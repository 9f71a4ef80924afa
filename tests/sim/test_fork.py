"""Forked work: results in order, the children's CPU time, errors named, nothing left running."""

from __future__ import annotations

import multiprocessing
import time

import pytest

from softgrasp.sim._fork import ForkedCalls, can_fork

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

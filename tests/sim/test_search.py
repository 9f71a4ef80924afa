"""The bracket-and-bisect failure search, against fake ``holds`` functions (no simulator)."""

from __future__ import annotations

import pytest

from softgrasp.errors import InvalidConfigError
from softgrasp.sim.search import failure_level


def threshold(value: float):
    """A monotone fake: holds up to and including ``value``."""
    return lambda level: level <= value


def test_cold_start_tries_the_cap_then_bisects():
    search = failure_level(threshold(17.3), cap=50.0, resolution=0.5)
    assert search.tried[0] == (50.0, False)
    assert not search.reached_cap
    assert search.level <= 17.3 < search.level + 0.5
    # Bisection of (0, 50) halves the bracket until it is at most 0.5 wide: 7 more questions.
    assert len(search.tried) == 1 + 7


def test_a_level_that_holds_at_the_cap_needs_one_question():
    search = failure_level(threshold(80.0), cap=50.0, resolution=0.5)
    assert search.level == 50.0 and search.reached_cap
    assert search.tried == ((50.0, True),)


def test_nothing_holds_records_zero():
    search = failure_level(lambda level: False, cap=10.0, resolution=2.0)
    assert search.level == 0.0 and not search.reached_cap
    assert all(not held for _, held in search.tried)
    assert 0.0 not in [level for level, _ in search.tried]  # 0 itself is never asked


def test_guess_below_the_answer_steps_up_in_doubling_steps():
    search = failure_level(threshold(17.3), cap=50.0, resolution=0.5, guess=12.0)
    # First step 4 x 0.5 = 2, then 4; the bracket (14, 18) is bisected to 0.5.
    assert search.tried == ((12.0, True), (14.0, True), (18.0, False), (16.0, True),
                            (17.0, True), (17.5, False))
    assert search.level == 17.0


def test_guess_above_the_answer_steps_down():
    search = failure_level(threshold(5.2), cap=50.0, resolution=0.5, guess=12.0)
    # Steps of 2 and 4 down to 6; the next (8) would reach 0, so (0, 6) is bisected.
    assert search.tried == ((12.0, False), (10.0, False), (6.0, False), (3.0, True),
                            (4.5, True), (5.25, False), (4.875, True))
    assert search.level == 4.875


def test_guess_at_or_above_the_cap_holds_there():
    search = failure_level(threshold(60.0), cap=50.0, resolution=0.5, guess=70.0)
    assert search.tried == ((50.0, True),) and search.reached_cap


def test_guess_below_the_resolution_starts_at_the_resolution():
    search = failure_level(threshold(0.7), cap=50.0, resolution=0.5, guess=0.0)
    assert search.tried[0] == (0.5, True)
    assert search.level <= 0.7 < search.level + 0.5


def test_any_threshold_and_guess_bracket_the_answer(rng):
    for _ in range(200):
        cap = float(rng.uniform(1.0, 100.0))
        resolution = float(rng.uniform(0.01, 0.3)) * cap
        answer = float(rng.uniform(-0.2, 1.2)) * cap
        guess = None if rng.random() < 0.3 else float(rng.uniform(0.0, 1.5)) * cap
        search = failure_level(threshold(answer), cap=cap, resolution=resolution, guess=guess)
        levels = [level for level, _ in search.tried]
        assert all(0.0 < level <= cap for level in levels)
        if answer >= cap:
            assert search.reached_cap and search.level == cap
        elif answer < 0:
            assert search.level == 0.0 and not search.reached_cap
        else:
            assert search.level <= answer < search.level + resolution + 1e-12
        # The answer is the largest level that held among those asked.
        held = [level for level, ok in search.tried if ok]
        assert search.level == (max(held) if held else 0.0)


def test_the_search_is_deterministic_given_the_answers():
    calls = []

    def noisy(level):  # not monotone: the search still returns the largest held level it saw
        calls.append(level)
        return int(level * 10) % 3 != 0

    first = failure_level(noisy, cap=20.0, resolution=0.5, guess=7.0)
    second = failure_level(noisy, cap=20.0, resolution=0.5, guess=7.0)
    assert first == second
    assert len(calls) == 2 * len(first.tried)


@pytest.mark.parametrize("cap, resolution", [(0.0, 0.5), (10.0, 0.0), (1.0, 2.0),
                                             (float("nan"), 0.5)])
def test_bad_cap_or_resolution(cap, resolution):
    with pytest.raises(InvalidConfigError, match="resolution"):
        failure_level(threshold(1.0), cap=cap, resolution=resolution)

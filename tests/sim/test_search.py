"""The monotone-ramp failure search, against fake ``holds`` functions (no simulator)."""

from __future__ import annotations

import math

import pytest

from softgrasp.errors import InvalidConfigError
from softgrasp.sim.search import ladder_search, ramp_search


def threshold(value: float):
    """A monotone fake: holds up to and including ``value``."""
    return lambda level: level <= value


def test_a_ramp_grows_until_it_fails_then_bisects_upwards():
    search = ramp_search(threshold(17.3), cap=50.0, resolution=0.5, first=4.0)
    # Doubling from 4 to 16, 32 fails; each failure halves the step from the level that held
    # last; 18 failed from 16 and is asked again from 17 before (17, 17.5) ends the search.
    assert search.tried == ((4.0, True), (8.0, True), (16.0, True), (32.0, False),
                            (24.0, False), (20.0, False), (18.0, False), (17.0, True),
                            (18.0, False), (17.5, False))
    assert search.level == 17.0 and not search.reached_cap
    assert search.bracket == (17.0, 17.5)


def test_every_level_asked_is_above_every_level_that_held_before_it():
    search = ramp_search(threshold(33.3), cap=50.0, resolution=0.1, relative_resolution=0.01,
                         first=3.0)
    held_so_far = 0.0
    for level, held in search.tried:
        assert level > held_so_far
        if held:
            held_so_far = level
    assert search.level <= 33.3 < search.level + max(0.1, 0.01 * search.level)


def test_a_failure_seen_from_a_lower_level_is_asked_again_from_a_higher_one():
    # Not monotone: 10 fails when asked from below 7, holds from 7 on (a level that failed
    # from a lower state may hold from a higher one).
    state = {"at": 0.0}

    def holds(level):
        ok = level <= 8.0 or (level <= 12.0 and state["at"] >= 7.0)
        if ok:
            state["at"] = level
        return ok

    search = ramp_search(holds, cap=50.0, resolution=1.0, first=5.0)
    # 10 fails from 5; the step is halved (7.5 holds) and 10 is asked again from there.
    assert search.tried[:4] == ((5.0, True), (10.0, False), (7.5, True), (10.0, True))
    assert 11.0 <= search.level <= 12.0 and search.bracket[1] <= search.level + 1.0


def jump_limited(threshold_level: float, jump: float):
    """A fake whose levels below ``threshold_level`` hold only when reached from within
    ``jump`` of the last hold (a friction lag that converges over short load steps only)."""
    state = {"at": 0.0}

    def holds(level):
        ok = level <= threshold_level and level - state["at"] <= jump
        if ok:
            state["at"] = level
        return ok
    return holds


def test_a_failure_width_narrows_the_bracket_below_the_failures_it_names():
    # Every jump above 0.3 fails: with a 0.5 bracket the ramp stops at its first hold (0.25;
    # the next level is at least a bracket above it, a jump that fails), far below the
    # threshold; bracketing those failures to 0.1 lets it creep up to within 0.1 of the
    # threshold.
    coarse = ramp_search(jump_limited(17.3, 0.3), cap=50.0, resolution=0.5, first=0.25,
                         propose=lambda lo: lo + 0.25)
    fine = ramp_search(jump_limited(17.3, 0.3), cap=50.0, resolution=0.5, first=0.25,
                       propose=lambda lo: lo + 0.25, failure_width=lambda level, lo: 0.1)
    assert coarse.level < 1.0
    assert 17.2 <= fine.level <= 17.3
    lo, hi = fine.bracket
    assert hi - lo <= 0.1 + 1e-12
    # A bound wider than the bracket changes nothing.
    wide = ramp_search(jump_limited(17.3, 0.3), cap=50.0, resolution=0.5, first=0.25,
                       propose=lambda lo: lo + 0.25, failure_width=lambda level, lo: 5.0)
    assert wide.tried == coarse.tried


def test_a_failure_not_worth_retrying_is_asked_again_only_within_a_width(rng):
    # With retry false (a failure that a higher hold does not change), a known failure far
    # above the ramp is not asked again from every hold on the way up, only once the ramp is
    # within a width of it; the answers of a monotone holds are the same as without.
    skipped = 0
    for _ in range(200):
        cap = float(rng.uniform(5, 100))
        resolution = float(rng.uniform(0.01, 0.1)) * cap
        relative = float(rng.choice([0.0, 0.01, 0.05]))
        value = float(rng.uniform(0.0, 1.2)) * cap
        first = float(rng.uniform(0.05, 1.5)) * cap
        kwargs = {"cap": cap, "resolution": resolution, "relative_resolution": relative,
                  "first": first}
        search = ramp_search(threshold(value), retry=lambda level: False, **kwargs)
        plain = ramp_search(threshold(value), **kwargs)
        # Monotone: every skipped ask would have failed again, so the rest is the same: the
        # asks are the plain search's without some repeated failures.
        assert search.level == plain.level
        rest = iter(search.tried)
        expected = next(rest)
        for position, item in enumerate(plain.tried):
            if item == expected:
                expected = next(rest, None)
            else:
                assert not item[1] and item in plain.tried[:position]
        assert expected is None
        skipped += len(plain.tried) - len(search.tried)
        failed, lo = set(), 0.0
        for level, held in search.tried:
            if level in failed:
                assert level <= lo + max(resolution, relative * lo)
            if held:
                lo = level
            else:
                failed.add(level)
    assert skipped > 0


def test_retry_false_skips_exactly_the_asks_that_fail_again():
    # 18 failed from 16; asked again from 17 it fails again, so skipping it leaves the rest.
    plain = ramp_search(threshold(17.3), cap=50.0, resolution=0.5, first=4.0)
    search = ramp_search(threshold(17.3), cap=50.0, resolution=0.5, first=4.0,
                         retry=lambda level: False)
    assert search.tried == plain.tried[:8] + plain.tried[9:]
    assert search.level == plain.level == 17.0


def test_a_level_that_holds_at_the_cap_is_censored():
    search = ramp_search(threshold(80.0), cap=50.0, resolution=0.5, first=30.0)
    assert search.tried == ((30.0, True), (50.0, True))
    assert search.level == 50.0 and search.reached_cap and search.bracket == (50.0, math.inf)


def test_nothing_holds_records_zero():
    search = ramp_search(lambda level: False, cap=10.0, resolution=2.0, first=7.0)
    assert search.level == 0.0 and not search.reached_cap
    assert [level for level, _ in search.tried] == [7.0, 3.5, 2.0]  # 0 is never asked


def test_a_proposal_sets_the_next_level_but_never_below_the_width():
    proposals = []

    def propose(lo):
        proposals.append(lo)
        return lo + 0.01  # below the width: the search steps by the width instead

    search = ramp_search(threshold(3.2), cap=10.0, resolution=0.5, first=2.0, propose=propose)
    assert search.tried[:3] == ((2.0, True), (2.5, True), (3.0, True))
    assert proposals[:2] == [2.0, 2.5] and search.level == 3.0


def test_first_level_is_clamped_to_the_resolution_and_the_cap():
    assert ramp_search(threshold(0.7), cap=50.0, resolution=0.5, first=0.0).tried[0] == \
        (0.5, True)
    assert ramp_search(threshold(60.0), cap=50.0, resolution=0.5, first=70.0).tried == \
        ((50.0, True),)


def test_any_threshold_and_first_level_bracket_the_answer(rng):
    for _ in range(200):
        cap = float(rng.uniform(1.0, 100.0))
        resolution = float(rng.uniform(0.01, 0.3)) * cap
        relative = float(rng.uniform(0.0, 0.1))
        answer = float(rng.uniform(-0.2, 1.2)) * cap
        first = float(rng.uniform(0.0, 1.5)) * cap
        search = ramp_search(threshold(answer), cap=cap, resolution=resolution,
                             relative_resolution=relative, first=first)
        levels = [level for level, _ in search.tried]
        assert all(0.0 < level <= cap for level in levels)
        width = max(resolution, relative * search.level)
        if answer >= cap:
            assert search.reached_cap and search.level == cap
        elif answer < 0:
            assert search.level == 0.0 and not search.reached_cap
        else:
            assert search.level <= answer < search.level + width + 1e-12
        held = [level for level, ok in search.tried if ok]
        assert search.level == (max(held) if held else 0.0)


def test_the_search_is_deterministic_given_the_answers():
    calls = []

    def noisy(level):  # not monotone: the search still ends, on a level that held
        calls.append(level)
        return int(level * 10) % 3 != 0

    first = ramp_search(noisy, cap=20.0, resolution=0.5, first=7.0)
    second = ramp_search(noisy, cap=20.0, resolution=0.5, first=7.0)
    assert first == second
    assert len(calls) == 2 * len(first.tried)


@pytest.mark.parametrize("cap, resolution, relative, first", [
    (0.0, 0.5, 0.0, 1.0), (10.0, 0.0, 0.0, 1.0), (1.0, 2.0, 0.0, 1.0),
    (float("nan"), 0.5, 0.0, 1.0), (10.0, 0.5, -0.1, 1.0), (10.0, 0.5, 0.0, float("nan"))])
def test_bad_arguments(cap, resolution, relative, first):
    with pytest.raises(InvalidConfigError, match="resolution|first"):
        ramp_search(threshold(1.0), cap=cap, resolution=resolution,
                    relative_resolution=relative, first=first)


def test_a_ladder_asks_its_levels_upwards_and_searches_below_the_first_that_fails():
    asked = []

    def holds(level):
        asked.append(level)
        return level <= 6.0

    search = ladder_search(holds, [10.0, 2.5, 5.0, 5.0], resolution=0.5)
    assert asked[:3] == [2.5, 5.0, 10.0]  # sorted, once each, each asked directly
    # below 10 it is the ramp's search between 5 and 10: within the resolution of 6
    assert 5.5 <= search.level <= 6.0 and not search.reached_cap
    assert all(5.0 < level < 10.0 for level in asked[3:])
    assert all(held == (level <= 6.0) for level, held in search.tried)
    top = ladder_search(threshold(99.0), [2.5, 5.0], resolution=0.5)
    assert top.tried == ((2.5, True), (5.0, True)) and top.reached_cap and top.level == 5.0
    low = ladder_search(threshold(1.0), [2.5, 5.0], resolution=0.5)
    assert 0.5 <= low.level <= 1.0 and all(level < 2.5 for level, _ in low.tried[1:])


def test_a_ladder_ends_at_a_failure_that_would_not_hold_from_higher_up():
    search = ladder_search(threshold(6.0), [2.5, 5.0, 10.0], resolution=0.5,
                           retry=lambda level: False)
    assert search.tried == ((2.5, True), (5.0, True), (10.0, False)) and search.level == 5.0


def test_a_ladder_reaches_a_level_that_fails_on_a_long_jump_but_holds_from_closer():
    """Like a friction lag that converges on short load steps only: the rung is reached."""
    held = [0.0]

    def holds(level):
        ok = level <= 20.0 and level - held[0] <= 4.0
        if ok:
            held[0] = level
        return ok

    search = ladder_search(holds, [2.5, 5.0, 10.0], resolution=0.5)
    assert search.reached_cap and search.level == 10.0
    assert (10.0, False) in search.tried and search.tried[-1] == (10.0, True)


@pytest.mark.parametrize("levels", [[], [0.0, 5.0], [math.nan], [-2.5]])
def test_a_ladder_needs_positive_levels(levels):
    with pytest.raises(InvalidConfigError, match="ladder"):
        ladder_search(threshold(1.0), levels, resolution=0.5)


def test_a_ramp_from_a_level_that_held_asks_only_above_it():
    search = ramp_search(threshold(7.3), cap=10.0, resolution=0.5, first=10.0, start=5.0)
    assert all(level > 5.0 for level, _ in search.tried) and 6.8 <= search.level <= 7.3
    assert ramp_search(threshold(1.0), cap=10.0, resolution=0.5, first=10.0,
                       start=5.0).level == 5.0
    with pytest.raises(InvalidConfigError, match="start"):
        ramp_search(threshold(1.0), cap=10.0, resolution=0.5, first=10.0, start=10.0)

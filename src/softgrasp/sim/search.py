"""The failure search along a monotone load ramp (``docs/engine.md#failure-search``).

The search knows nothing about simulation: it asks a ``holds(level) -> bool`` callable, which
the shake implements with a quasi-static solve from the highest level that has held so far
(the base state at first). Every level it asks is above every level that held before it, so
the callable only ever loads the object further along one monotone ramp: the load path is a
function of the answers alone, not of a previous direction or of a search order. The search is
therefore a pure function of the answers it gets and is tested with fake ``holds`` functions.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from softgrasp.errors import InvalidConfigError

__all__ = ["GROWTH", "LevelSearch", "RECOVERY", "ladder", "ladder_search", "ramp_search"]

GROWTH = 2.0
"""Without a proposal, the next level after a hold is this many times the level that held."""
RECOVERY = 1.25
"""After a failure the step is limited to half the step that failed; each hold after it lets
the limit grow by this factor again."""


@dataclass(frozen=True)
class LevelSearch:
    """Outcome of :func:`ramp_search`.

    Attributes:
        level: The largest level that held: the cap if it held there, 0 if nothing above 0
            held (0 itself is never asked).
        reached_cap: Whether ``level`` is the cap (it held there).
        tried: Every (level, held) pair asked, in order.
    """

    level: float
    reached_cap: bool
    tried: tuple[tuple[float, bool], ...]

    @property
    def bracket(self) -> tuple[float, float]:
        """(the answer, the lowest level above it that failed); (cap, inf) when censored."""
        above = [level for level, held in self.tried if not held and level > self.level]
        return self.level, (min(above) if above else math.inf)


def ramp_search(holds: Callable[[float], bool], *, cap: float, resolution: float,
                relative_resolution: float = 0.0, first: float,
                propose: Callable[[float], float] | None = None,
                retry: Callable[[float], bool] | None = None,
                start: float = 0.0,
                failure_width: Callable[[float, float], float] | None = None) -> LevelSearch:
    """The largest level in (start, cap] that holds on a monotone ramp from ``start`` (0: the
    base state; otherwise a level that has held, where ``holds`` is loaded now).

    ``holds`` is asked ``first`` (clamped to [start + resolution, cap]), then:

    - the next level is ``propose(lo)`` (the caller's estimate of how far the ramp can go
      from the highest level ``lo`` that held; default ``GROWTH * lo``, the cap before
      anything held), clamped to at most the lowest failure ``hi`` seen above ``lo`` and
      lo + the step limit, then to at least lo + width and at most the cap;
    - after a failure the step limit is half the step that failed (so the next level is at
      most the midpoint of (lo, hi)); each hold lets it grow by ``RECOVERY``;
    - a failure ``hi`` for which ``retry(hi)`` is false is not asked again while it is more
      than ``width`` above ``lo``: where the step would reach it, the step limit is halved to
      (hi - lo) / 2 at once, which is where asking it again leads if it fails again (the
      caller knows such a failure does not turn into a hold from a higher level);
    - once hi - lo <= width, ``hi`` itself is asked again, so that the failure that ends the
      search is seen from the highest level that held (a level that failed from a lower level
      may hold from a higher one);
    - the search ends when a level fails within ``width`` above the level that held last,
      or when the cap holds.

    width = max(resolution, relative_resolution * lo), or less where ``failure_width(hi, lo)``
    says so for the failure ``hi``. Every level asked is above every level that held before
    it. When ``holds`` is monotone (true below a threshold, false above it) the answer is
    within ``width`` below the threshold.

    Args:
        holds: Whether a level holds (loaded from the highest level that held so far).
        cap: Largest level asked (> 0).
        resolution: Smallest width of the final bracket (0 < resolution <= cap).
        relative_resolution: Width of the final bracket as a fraction of the level (>= 0).
        first: The first level asked (e.g. a deterministic estimate from the base state).
        propose: The next level to ask after a hold at ``lo`` when no failure is known.
        retry: Whether a level that failed is worth asking again from a higher hold more than
            ``width`` below it; default always.
        start: The level the ramp is at (0 <= start < cap); the answer is ``start`` when
            nothing above it holds.
        failure_width: An upper bound (> 0) of the final bracket's width below a failure at
            the first argument seen from the hold at the second: the caller knows that some
            failures may turn into holds from closer by, so that only a narrow bracket tells
            them apart from the end of the holds; default no bound.

    Raises:
        InvalidConfigError: on a non-positive cap or resolution, a resolution above the cap,
            a negative or non-finite relative resolution or a non-finite first level.
    """
    if not (math.isfinite(cap) and math.isfinite(resolution) and 0 < resolution <= cap):
        raise InvalidConfigError(f"need 0 < resolution <= cap, got {resolution}, {cap}")
    if not (math.isfinite(relative_resolution) and relative_resolution >= 0):
        raise InvalidConfigError(
            f"relative_resolution must be finite and >= 0, got {relative_resolution}")
    if not math.isfinite(first):
        raise InvalidConfigError(f"the first level must be finite, got {first}")
    if not (math.isfinite(start) and 0 <= start < cap):
        raise InvalidConfigError(f"need 0 <= start < cap, got {start}, {cap}")
    tried: list[tuple[float, bool]] = []
    lo, hi, limit = float(start), math.inf, math.inf
    level = min(max(first, lo + resolution), cap)
    while True:
        held = bool(holds(level))
        tried.append((level, held))
        if held:
            lo = level
            if lo >= cap:
                return LevelSearch(cap, True, tuple(tried))
            if hi <= lo:
                hi = math.inf
            limit *= RECOVERY
        else:
            hi = level
            limit = 0.5 * (hi - lo)
        width = max(resolution, relative_resolution * lo)
        if failure_width is not None and math.isfinite(hi):
            width = min(width, failure_width(hi, lo))
        # hi <= lo + width, not hi - lo <= width: the same rounding as the level lo + width.
        if not held and hi <= lo + width:
            return LevelSearch(lo, False, tuple(tried))
        if hi <= lo + width:
            level = hi
        else:
            guess = (GROWTH * lo if lo > 0 else cap) if propose is None else float(propose(lo))
            if not math.isfinite(guess):
                guess = cap
            level = min(cap, max(lo + width, min(guess, hi, lo + limit)))
            if held and level >= hi and retry is not None and not retry(hi):
                limit = 0.5 * (hi - lo)
                level = min(cap, max(lo + width, min(guess, hi, lo + limit)))


def ladder_search(holds: Callable[[float], bool], levels: Sequence[float], *,
                  resolution: float, relative_resolution: float = 0.0,
                  propose: Callable[[float], float] | None = None,
                  retry: Callable[[float], bool] | None = None,
                  failure_width: Callable[[float, float], float] | None = None
                  ) -> LevelSearch:
    """Whether the ramp reaches each of the given levels, asked from the lowest.

    For a test that asks "does the grasp survive a shake of a?" at a few fixed levels (the
    planning experiment's 2.5 / 5 / 10 m/s^2) rather than how far it goes. Each level is asked
    directly from the level below it that held. Where one fails:

    - a failure that ``retry`` says does not turn into a hold from higher up (the shake: no
      equilibrium) ends the ladder there: the answer is the level below it;
    - any other failure (a friction lag that does not converge over a long jump, say) may hold
      from closer by, so :func:`ramp_search` continues between the two levels, capped at the
      one that failed, from half way, and the ladder ends where that search ends unless it
      reaches the level.

    A level counts as reached only when it held. A grasp that holds at every level costs one
    solve per level; one that holds at the top is censored, as in :func:`ramp_search`. The
    answer is a lower bound of the failure level (the level below the failure, or the search's
    answer between the two).

    Args:
        holds: Whether a level holds (loaded from the highest level that held so far).
        levels: The ladder (> 0, finite, at least one; order and repeats do not matter).
        resolution, relative_resolution, propose, retry, failure_width: Those of
            :func:`ramp_search`, for the search between two levels; ``retry`` also decides
            whether it runs.

    Raises:
        InvalidConfigError: on an empty ladder or a level that is not a finite number > 0.
    """
    tried: list[tuple[float, bool]] = []
    lo = 0.0
    for rung in ladder(levels):
        held = bool(holds(rung))
        tried.append((rung, held))
        if held:
            lo = rung
            continue
        if retry is not None and not retry(rung):
            return LevelSearch(lo, False, tuple(tried))
        part = ramp_search(holds, cap=rung, resolution=min(resolution, rung - lo),
                           relative_resolution=relative_resolution, first=0.5 * (lo + rung),
                           propose=propose, retry=retry, start=lo,
                           failure_width=failure_width)
        tried.extend(part.tried)
        if not part.reached_cap:
            return LevelSearch(part.level, False, tuple(tried))
        lo = rung
    return LevelSearch(lo, True, tuple(tried))


def ladder(levels: Sequence[float]) -> tuple[float, ...]:
    """The levels of a ladder, ascending and without repeats.

    Raises:
        InvalidConfigError: on an empty ladder or a level that is not a finite number > 0.
    """
    found = tuple(sorted({float(level) for level in levels}))
    if not found or not all(math.isfinite(level) and level > 0 for level in found):
        raise InvalidConfigError(f"a shake ladder needs levels > 0 m/s^2, got {list(levels)}; "
                                 "give e.g. [2.5, 5.0, 10.0]")
    return found

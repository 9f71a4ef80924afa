"""Bracket-and-bisect search for the largest load level that holds
(``docs/engine.md#failure-search``).

The search knows nothing about simulation: it asks a ``holds(level) -> bool`` callable, which
the shake implements with a quasi-static solve. What a level starts from (the shake starts each
level from the last one that held) is the callable's business, so the search itself is a pure
function of the answers it gets and can be tested with a fake ``holds``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from softgrasp.errors import InvalidConfigError

__all__ = ["BRACKET_STEPS", "LevelSearch", "failure_level"]

BRACKET_STEPS = 4
"""First bracketing step around a guess, in units of the resolution."""


@dataclass(frozen=True)
class LevelSearch:
    """Outcome of :func:`failure_level`.

    Attributes:
        level: The largest level that held: the cap if it never failed, 0 if nothing above 0
            held (0 itself is never asked).
        reached_cap: Whether ``level`` is the cap (it held there).
        tried: Every (level, held) pair asked, in order.
    """

    level: float
    reached_cap: bool
    tried: tuple[tuple[float, bool], ...]


def failure_level(holds: Callable[[float], bool], *, cap: float, resolution: float,
                  guess: float | None = None, bracket_steps: int = BRACKET_STEPS
                  ) -> LevelSearch:
    """Bracket and bisect the largest level in (0, cap] for which ``holds`` is true.

    Without a guess the cap is tried first (most grasps of a direction either hold there or
    fail far below), then the interval (0, cap) is bisected. With a guess (a neighbouring
    direction's answer) the search steps outwards from it in doubling steps of
    ``bracket_steps * resolution`` until the answer changes, then bisects that bracket. The
    result is within ``resolution`` of the transition when ``holds`` is monotone (true below a
    threshold, false above it).

    Args:
        holds: Whether a level holds.
        cap: Largest level asked (> 0).
        resolution: Width of the final bracket (0 < resolution <= cap).
        guess: Where to start; None starts at the cap.
        bracket_steps: First bracketing step in units of the resolution (>= 1).

    Raises:
        InvalidConfigError: on a non-positive cap or resolution, or a resolution above the cap.
    """
    if not (math.isfinite(cap) and math.isfinite(resolution) and 0 < resolution <= cap):
        raise InvalidConfigError(f"need 0 < resolution <= cap, got {resolution}, {cap}")
    if not (isinstance(bracket_steps, int) and bracket_steps >= 1):
        raise InvalidConfigError(f"bracket_steps must be an int >= 1, got {bracket_steps!r}")
    tried: list[tuple[float, bool]] = []

    def ask(level: float) -> bool:
        held = bool(holds(level))
        tried.append((level, held))
        return held

    def done(level: float, reached_cap: bool) -> LevelSearch:
        return LevelSearch(level, reached_cap, tuple(tried))

    lo, hi = 0.0, cap
    if guess is None:
        if ask(cap):
            return done(cap, True)
    else:
        step = bracket_steps * resolution
        level = min(max(guess, resolution), cap)
        if ask(level):
            lo = level
            while lo < cap:
                level = min(cap, lo + step)
                if not ask(level):
                    hi = level
                    break
                lo, step = level, 2 * step
            else:
                return done(cap, True)
        else:
            hi = level
            while hi - step > 0:
                level = hi - step
                if ask(level):
                    lo = level
                    break
                hi, step = level, 2 * step
    while hi - lo > resolution:
        middle = 0.5 * (lo + hi)
        if ask(middle):
            lo = middle
        else:
            hi = middle
    return done(lo, False)

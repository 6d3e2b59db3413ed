"""Bracketing and bisection of one margin: the edge of the stable interval around a base value.

``find_margin(stable, base, lo, hi, direction)`` steps outward from ``base`` (known stable)
by a factor (``BRACKET_FACTOR``) until ``stable(value)`` fails or the range ends, then
bisects between the last stable and the first unstable value until they are within
``tolerance`` of the value (relative) or one ``quantum`` apart. The margin reported is the
last value flown stable, never a value between: it is inside the stable interval by
construction. Nothing here knows about the engine; the predicate is any function.

A predicate that is not monotone can hide an unstable pocket between two bracketing steps;
the margin is then that of the stable interval the steps saw (docs/margins.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

#: Factor between successive bracketing steps outward from the base value.
BRACKET_FACTOR = math.sqrt(2.0)

#: Outcomes of a search.
FOUND, ABOVE, BELOW, BASE_UNSTABLE = "found", "above", "below", "base-unstable"


@dataclass(frozen=True)
class Search:
    """What a search found: ``status`` FOUND (``value`` is the margin, ``unstable`` the
    first unstable value next to it), ABOVE or BELOW (the margin lies above or below
    ``value``, an end of the range: stable all the way to it, or, for a base above the
    range, unstable already at its top), or BASE_UNSTABLE. ``points``: values flown."""

    status: str
    value: float | None
    unstable: float | None
    points: int


def check_search(base: float, lo: float, hi: float, direction: str, tolerance: float) -> None:
    """ValueError naming the argument unless the search is well posed."""
    if direction not in ("up", "down"):
        raise ValueError(f"direction: {direction!r} is not allowed; allowed: up, down")
    if not (isinstance(tolerance, (int, float)) and 0 < tolerance < 1):
        raise ValueError(
            f"tolerance: {tolerance!r} is not allowed; allowed: a fraction 0 < tolerance < 1"
        )
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ValueError(f"range: {lo:g}..{hi:g} is not allowed; allowed: finite lo < hi")
    if direction == "down" and base == math.inf:
        return  # an unlimited base lies above any range (a rotor cap of "none")
    if not lo <= base <= hi:
        raise ValueError(
            f"range: {lo:g}..{hi:g} does not contain the base value {base:g}; "
            "allowed: a range with lo <= base <= hi"
        )


def _grid(v: float, quantum: float | None, up: bool) -> float:
    if not quantum:
        return v
    n = v / quantum
    return (math.ceil(n - 1e-9) if up else math.floor(n + 1e-9)) * quantum


def _next(s: float, lo: float, hi: float, up: bool, factor: float, first: float | None, q, low):
    """The next bracketing value beyond ``s``, or None when ``s`` is the range's end."""
    if up:
        if s >= hi:
            return None
        t = s * factor if s > 0 else (first or (hi - lo) / 100.0)
        t = _grid(max(t, s + (q or 0.0), low), q, True)
        return min(t, hi)
    if s <= lo:
        return None
    t = hi if s == math.inf else _grid(min(s / factor, s - (q or 0.0)), q, False)
    return max(t, lo)


def _close(s: float, u: float, tolerance: float, quantum: float | None, scale: float = 0.0):
    gap = abs(u - s)
    if quantum and gap <= quantum * 1.000001:
        return True
    return gap <= tolerance * max(abs(s), abs(u), scale)


def find_margin(
    stable: Callable[[float], bool],
    base: float,
    lo: float,
    hi: float,
    direction: str,
    *,
    tolerance: float = 0.005,
    factor: float = BRACKET_FACTOR,
    first_step: float | None = None,
    quantum: float | None = None,
    floor_unstable: bool = False,
    base_known: bool = False,
    lowest: float = 0.0,
) -> Search:
    """The margin of ``stable`` from ``base`` towards ``hi`` (``direction`` "up") or ``lo``
    ("down"), to ``tolerance`` (relative) or one ``quantum``.

    ``first_step`` is the first value tried up from a base of 0; ``floor_unstable`` says
    that ``lo`` is known unstable without trying it (a derived bound); ``base_known`` that
    the caller has checked the base is stable; ``lowest`` is the smallest value above 0
    the predicate can resolve (an up search flies nothing in (0, lowest) and reports
    BELOW ``lowest`` when ``lowest`` is unstable already). A margin near 0 is found to ``tolerance``
    times 1 % of the first step (or of the base value, or of 1 % of the range).
    """
    check_search(base, lo, hi, direction, tolerance)
    up = direction == "up"
    points = 0
    if not base_known:
        points += 1
        if not stable(base):
            return Search(BASE_UNSTABLE, None, None, points)
    s, u = base, None
    while u is None:
        v = _next(s, lo, hi, up, factor, first_step, quantum, lowest)
        if v is None:
            return Search(ABOVE if up else BELOW, s, None, points)
        if not up and floor_unstable and v <= lo:
            u = lo
            break
        points += 1
        if stable(v):
            s = v
        elif s == math.inf:
            return Search(ABOVE, hi, v, points)  # unstable already at the range's top
        else:
            u = v
    if up and s < lowest and u <= lowest:
        return Search(BELOW, lowest, u, points)  # unstable already at the lowest value
    # A margin at or near 0 is found to ``tolerance`` of 1 % of the first step instead.
    scale = 0.01 * (first_step or (abs(base) if math.isfinite(base) else 0.0) or (hi - lo) / 100.0)
    while not _close(s, u, tolerance, quantum, scale):
        m = _grid(0.5 * (s + u), quantum, not up)
        if up and m < lowest:  # below what can be resolved: try the lowest value instead
            if u <= lowest:
                return Search(BELOW, lowest, u, points)
            m = lowest
        if _close(m, s, 1e-12, None) or _close(m, u, 1e-12, None):
            break
        points += 1
        if stable(m):
            s = m
        else:
            u = m
    return Search(FOUND, s, u, points)

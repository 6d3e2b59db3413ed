"""The cost of one generation: every trial flown in every scenario, with early abandon.

Several scenarios are summed, a diverged one counting k times its engine penalty (k
scenarios; docs/tuning.md, "Several scenarios at once"); a trial that has already lost to
its parent is not flown again, which changes no selection.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Callable

import numpy as np

from ..engine import EvalResult
from .effort import bounded_cost, excess


def remaining_thresholds(parent: np.ndarray, acc: np.ndarray, safe: np.ndarray) -> np.ndarray:
    """ITSE thresholds for the next scenario of trials that have cost ``acc`` so far.

    A threshold r is safe when every ITSE c > r makes ``acc + c`` (in floating point) exceed
    the parent's cost: such a trial is rejected whether or not it is abandoned. ``acc == 0``
    (the first scenario) gives the parent's cost itself, as single-scenario tuning uses. A
    trial whose ``acc`` equals its parent's cost could still tie, so it gets no threshold;
    trials with ``acc`` above it are not evaluated at all.
    """
    r = np.where(acc == 0, parent, np.nextafter(parent, np.inf) - acc)
    use = safe & ((acc == 0) | (acc < parent))
    for _ in range(8):
        short = use & (acc + np.nextafter(r, np.inf) <= parent)
        if not short.any():
            break
        r = np.where(short, np.nextafter(r, np.inf), r)
    else:
        use &= ~short  # never seen; no threshold is always exact
    return np.where(use, r, np.inf)


def evaluate_generation(
    evaluate_batch: Callable[..., EvalResult],
    x: np.ndarray,
    scenarios: Sequence[Any],
    parent: np.ndarray | None,
    bound: float,
    full_steps: int,
    counters: dict[str, int],
    limits: dict[str, float] | None = None,
    masses: Sequence[float] = (),
) -> np.ndarray:
    """The cost of every trial (rows of ``x``), summed over ``scenarios`` (each passed to
    ``evaluate_batch`` as its third argument: a name, or a (scenario, seed) flight); updates
    ``counters``.

    With ``parent`` (early abandon), trials that lose to their parent in one scenario, or
    whose accumulated cost already exceeds it, are not flown in the later ones: their cost,
    the partial sum, exceeds the parent's either way, so greedy selection is unchanged.
    A single scenario is exactly one ``evaluate`` call of the whole batch, as it always was.
    ``limits`` (effort bounds; ``masses``: each scenario's plant mass) apply the feasibility
    rule of ``pyquad.tuning.effort``.
    """
    k = len(scenarios)
    n = len(x)
    total = np.zeros(n)
    live = np.ones(n, dtype=bool)
    worst = np.zeros(n)  # largest effort excess over the scenarios flown
    diverged = np.zeros(n, dtype=bool)
    stopped = np.zeros(n, dtype=bool)  # abandoned, or not flown in a later scenario
    # Only a parent stable in every scenario gives a safe threshold: any abandoned trial then
    # costs more than it whether it would end ok or diverged (a divergence costs > k * bound).
    safe = None if parent is None else parent <= k * bound
    for j, name in enumerate(scenarios):
        idx = np.flatnonzero(live)
        skipped = n - len(idx)
        stopped |= ~live
        counters["abandoned"] += skipped
        counters["rk4_steps_full"] += skipped * full_steps
        if len(idx) == 0:
            continue
        thresholds = None
        if parent is not None:
            thresholds = remaining_thresholds(parent[idx], total[idx], safe[idx])
        res = evaluate_batch(x if skipped == 0 else x[idx], thresholds, name)
        if k == 1:
            cost = res.cost
        else:
            cost = np.where(res.status == "diverged", k * res.cost, res.cost)
        total[idx] = total[idx] + cost
        abandoned = res.status == "abandoned"
        if limits:
            worst[idx] = np.maximum(worst[idx], excess(res, limits, masses[j]))
            diverged[idx] |= res.status == "diverged"
            stopped[idx] |= abandoned
        counters["rk4_steps"] += int(np.sum(res.steps))
        counters["abandoned"] += int(np.sum(abandoned))
        counters["diverged"] += int(np.sum(res.status == "diverged"))
        counters["rk4_steps_full"] += int(np.sum(np.where(abandoned, full_steps, res.steps)))
        if parent is not None:
            # Costs are >= 0 and float addition is monotone: a sum above the parent's stays so.
            live[idx[abandoned]] = False
            live[idx] &= ~(total[idx] > parent[idx])
    if limits:
        base = total if k > 1 else np.asarray(res.cost, dtype=float)
        return bounded_cost(base, diverged, stopped, worst, k * bound)
    return total if k > 1 else res.cost


def combined_cost(costs: Sequence[float], diverged: Sequence[bool]) -> float:
    """Sum of per-scenario costs, a diverged one counted k times (k = number of scenarios).

    ``costs`` are ``evaluate``/``simulate`` costs in scenario order; one scenario gives its
    cost unchanged.
    """
    k = len(costs)
    if k == 1:
        return float(costs[0])
    total = 0.0
    for c, d in zip(costs, diverged):
        total = total + (k * float(c) if d else float(c))
    return total

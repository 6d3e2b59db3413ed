"""What the margins and the map share: the base scenario of a study, the checks of its
seeds, workers and axis ranges, and the stability predicate of one point (worst over seeds).

A point (one value of every axis) is **stable** when the run of every seed ends "ok" (not
diverged, and within its ITSE threshold if it has one); its ITSE is the worst over the
seeds. Nothing here runs the engine.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ..engine import resolve_scenario
from ..scenarios import Scenario, ScenarioError
from . import margin_axes as ax
from .margin_search import check_search
from .montecarlo import seed_list

#: Seeds 0..K-1 of every point flown.
DEFAULT_MARGIN_SEEDS = 10


def base_scenario(scenario: Any, duration: float | None, dt: float | None) -> Scenario:
    """The study's base: a built-in name, a file or a Scenario, with the run length given
    (None: the scenario's own); ValueError naming what is wrong."""
    try:
        return ax.with_run(resolve_scenario(scenario), duration, dt)
    except ScenarioError as exc:
        raise ValueError(str(exc)) from None


def check_seeds(seeds: Any) -> tuple[int, ...]:
    """The seeds 0..K-1 of ``seeds`` K (or the list given); ValueError for zero seeds, a
    bool, a negative seed or too many."""
    if isinstance(seeds, bool):
        raise ValueError(f"seeds: {seeds!r} is not allowed; allowed: an integer >= 1 or a list")
    return seed_list(seeds)


def check_workers(workers: Any) -> int:
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers: {workers!r} is not allowed; allowed: an integer >= 1")
    return workers


def check_axis_range(sc: Scenario, axis: str, lo: float, hi: float) -> None:
    """ValueError unless ``lo..hi`` is a range of ``axis`` that contains the base's value
    (a rotor cap of "none" lies above any range) and both ends make a valid scenario."""
    ax.check_axes([axis])
    base = ax.base_value(axis, dict(sc.data))
    for side in ax.AXES[axis].sides:
        check_search(base, lo, hi, "down" if side == "low" else "up", 0.5)
    for v in (lo, hi):
        try:
            ax.with_value(sc, axis, v)
        except ScenarioError as exc:
            raise ValueError(f"range: {axis} = {v:g}: {exc}") from None


def worst_over_seeds(
    seeds: Sequence[int], statuses: Sequence[str], itses: Sequence[float]
) -> tuple[bool, float, tuple[int, ...]]:
    """(stable, worst ITSE, failed seeds) of one point from its runs, seed by seed: stable
    when every run ended "ok"; the worst ITSE is the largest of the runs flown."""
    failed = tuple(int(s) for s, st in zip(seeds, statuses) if st != "ok")
    worst = max((float(v) for v in itses), default=0.0)
    return not failed, worst, failed

"""Robustness margins (beyond the paper): per controller and uncertainty axis, how far one
value of the base scenario can move, the others held, before a run diverges.

A value is stable when the run ends without divergence for every seed (worst case); with
``performance`` X it must also keep every seed's ITSE <= X times the base's worst ITSE.
Each margin is found by ``margin_search.find_margin`` (bracketing outward from the base,
then bisection). A value is flown seed by seed, one single-row ``pyquad.evaluate`` call
per seed (the seed is a per-call argument), stopping at the first seed that fails: an
unstable value costs one run, a stable one K. One whole search, (axis, controller), is one
task of the pool: a search is sequential, so that is the grain at which work spreads over
processes (``Evaluator`` splits gains rows under one seed and one scenario, and a margin's
point has one row, K seeds).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import Any

import numpy as np

from ..engine import evaluate
from ..gains_sets import GainsSet, provenance
from ..names import check_controller
from ..parallel import WorkerError
from ..pools import task_executor
from ..progress import progress_bar
from ..results.margins import BasePoint, Margin, MarginResult
from ..scenarios import Scenario
from . import margin_axes as ax
from .margin_common import (
    DEFAULT_MARGIN_SEEDS,
    base_scenario,
    check_axis_range,
    check_seeds,
    check_workers,
    worst_over_seeds,
)
from .margin_search import BASE_UNSTABLE, check_search, find_margin

#: Relative tolerance of a margin (of its value).
DEFAULT_TOLERANCE = 0.005
#: Margins, in the order of the table: (axis, side).
MARGINS = tuple((a.name, side) for a in ax.AXES.values() for side in a.sides)


def fly(
    controller: str,
    gains: np.ndarray,
    scenario: Scenario,
    seeds: Sequence[int],
    threshold: float | None = None,
    *,
    every_seed: bool = False,
) -> tuple[bool, float, tuple[int, ...]]:
    """(stable, worst ITSE, failed seeds) of one gains row over ``seeds``; a run is stable
    when it ends "ok" (not diverged, and within ``threshold`` if given). Stops at the first
    failure unless ``every_seed``."""
    th = None if threshold is None else [threshold]
    flown, statuses, itses = [], [], []
    for s in seeds:
        # One row per call: the scalar engine's case (the batched one would fly it alone).
        r = evaluate(controller, gains[None, :], scenario, seed=int(s), thresholds=th,
                     engine="scalar")  # fmt: skip
        flown.append(s)
        statuses.append(r.status[0])
        itses.append(float(r.itse[0]))
        if r.status[0] != "ok" and not every_seed:
            break
    return worst_over_seeds(flown, statuses, itses)


def base_task(controller: str, gains: np.ndarray, scenario: Scenario, seeds: Sequence[int]):
    """A controller at the base scenario over every seed (a pool task)."""
    ok, worst, failed = fly(controller, gains, scenario, seeds, every_seed=True)
    return BasePoint(controller, ok, worst, failed)


def margin_task(
    controller: str,
    gains: np.ndarray,
    scenario: Scenario,
    axis: str,
    side: str,
    search: Mapping[str, Any],
    seeds: Sequence[int],
    threshold: float | None,
) -> Margin:
    """One margin of one controller (a pool task): bracketing and bisection along ``axis``."""

    def stable(value: float) -> bool:
        return fly(controller, gains, ax.with_value(scenario, axis, value), seeds, threshold)[0]

    base, lo, hi = search["base"], search["lo"], search["hi"]
    found = find_margin(
        stable,
        base,
        lo,
        hi,
        "down" if side == "low" else "up",
        tolerance=search["tolerance"],
        first_step=ax.AXES[axis].first_step,
        quantum=search["quantum"],
        floor_unstable=search["floor_unstable"],
        base_known=True,
        lowest=search["lowest"],
    )
    unit = ax.AXES[axis].unit
    return Margin(
        controller, axis, side, unit, base, found.status, found.value, found.unstable, lo, hi,
        found.points,
    )  # fmt: skip


def run_tasks(
    tasks: Sequence[tuple],
    workers: int = 2,
    dask_address: str | None = None,
    *,
    progress: bool = False,
    desc: str = "margins",
    retries: int = 2,
) -> list[Any]:
    """``fn(*args)`` of every ``(fn, *args)`` task on a process pool (in this process with
    ``workers`` 1, or on Dask), in order; a pool whose worker died is replaced and its
    unfinished tasks run again, at most ``retries`` times, then ``WorkerError``."""
    results: dict[int, Any] = {}
    bar = progress_bar(len(tasks), desc, "margin", progress)
    faults = 0
    with bar:
        while len(results) < len(tasks):
            pending = [i for i in range(len(tasks)) if i not in results]
            if workers == 1 and dask_address is None:
                for i in pending:  # one by one, so that the bar moves
                    results[i] = tasks[i][0](*tasks[i][1:])
                    bar.update(1)
                break
            pool, client = task_executor(workers, dask_address)
            try:
                todo = {pool.submit(tasks[i][0], *tasks[i][1:]): i for i in pending}
                for f in as_completed(todo):
                    results[todo[f]] = f.result()
                    bar.update(1)
            except BrokenProcessPool:
                faults += 1
                if faults > retries:
                    raise WorkerError(
                        f"margins: a worker died {faults} time(s) (retries allowed: {retries})"
                    ) from None
            finally:
                _close(pool, client)
    return [results[i] for i in range(len(tasks))]


def _close(pool: Executor, client: Any) -> None:
    if isinstance(pool, ProcessPoolExecutor):
        pool.shutdown(wait=False, cancel_futures=True)
    else:
        pool.shutdown(wait=False)
    if client is not None:
        client.close()


def _check_options(seeds: Any, tolerance: Any, performance: Any, workers: Any) -> tuple[int, ...]:
    seed_list = check_seeds(seeds)
    if isinstance(tolerance, bool) or not isinstance(tolerance, (int, float)):
        raise ValueError(f"tolerance: {tolerance!r} is not allowed; allowed: 0 < tolerance < 1")
    if not 0 < tolerance < 1:
        raise ValueError(
            f"tolerance: {tolerance!r} is not allowed; allowed: a fraction of the value, "
            "0 < tolerance < 1 (0.005 = 0.5 %)"
        )
    if performance is not None and not (
        isinstance(performance, (int, float)) and math.isfinite(performance) and performance >= 1
    ):
        raise ValueError(
            f"performance: {performance!r} is not allowed; allowed: a number >= 1 (times the "
            "base ITSE), or None"
        )
    check_workers(workers)
    return seed_list


def plan(
    sc: Scenario, axes: Sequence[str], ranges: Mapping[str, tuple[float, float]], tol: float
) -> dict[tuple[str, str], dict[str, Any]]:
    """Every margin's search settings, checked before anything runs (ValueError)."""
    names = ax.check_axes(axes)
    for a in ranges:
        ax.check_axes([a])
    data = dict(sc.data)
    out = {}
    for a in names:
        lo, hi = ranges.get(a, ax.default_range(a, data))
        base, floor = ax.base_value(a, data), False
        if a == "cap":  # a cap at or below the hover speed cannot hold the plant's weight
            floor = lo <= ax.hover_speed(data)
            lo = max(lo, ax.hover_speed(data))
        for side in ax.AXES[a].sides:
            check_search(base, lo, hi, "down" if side == "low" else "up", tol)
        check_axis_range(sc, a, lo, hi)
        for side in ax.AXES[a].sides:
            out[(a, side)] = {
                "base": base, "lo": lo, "hi": hi, "tolerance": tol,
                "quantum": ax.quantum(a, data), "floor_unstable": floor,
                "lowest": ax.lowest(a, data),
            }  # fmt: skip
    return out


def _notes(sc: Scenario, searches: Mapping[tuple[str, str], Any], perf: float | None):
    data, notes = dict(sc.data), []
    axes = {a for a, _ in searches}
    if "disturbance" in axes and ax.base_value("disturbance", data) == 0:
        notes.append(
            f"{sc.name} has no paper disturbance: the disturbance axis adds one, amplitude "
            "2 m/s^2 times the multiplier (frequency 5 rad/s, drawn per axis and step)."
        )
    if "noise" in axes and ax.base_value("noise", data) == 0:
        notes.append(
            f"{sc.name} has no sensor noise: the noise axis uses the "
            f"{ax.REFERENCE_NOISE_SCENARIO} scenario's noise std times the multiplier."
        )
    if ("cap", "low") in searches:
        s = searches[("cap", "low")]
        notes.append(
            f"Rotor cap searched from {s['hi']:.0f} down to the plant's hover speed "
            f"{ax.hover_speed(data):.0f} rad/s = sqrt(m g / (4 kt)), not flown: no cap at "
            "or below it can hold the plant's weight."
        )
    if axes & {"delay", "tau"}:
        step = data["run"]["dt"] * 1000.0
        notes.append(
            f"Input delay and motor tau are flown from one step ({step:g} ms) up: a delay is "
            "whole steps, and the rotor lag, integrated by RK4 at dt, is not resolved below "
            f'one step; "< {step:g}" means unstable already at one step.'
        )
    if perf is not None:
        notes.append(f"Performance margin: every seed's ITSE <= {perf:g} x the base's worst.")
    return tuple(notes)


def margins(
    gains_set: GainsSet,
    scenario: Any = "robust",
    *,
    axes: Sequence[str] | None = None,
    seeds: int | Sequence[int] = DEFAULT_MARGIN_SEEDS,
    tolerance: float = DEFAULT_TOLERANCE,
    performance: float | None = None,
    ranges: Mapping[str, tuple[float, float]] | None = None,
    duration: float | None = None,
    dt: float | None = None,
    workers: int = 2,
    dask_address: str | None = None,
    progress: bool = False,
    command: str | None = None,
) -> MarginResult:
    """Every controller's margin along every axis (``axes``: names of
    ``margin_axes.AXES``, default all) from the base ``scenario``; ``ranges`` replaces an
    axis' search range (axis -> (lo, hi), in the axis' unit). Every option is checked
    before anything runs (ValueError naming it)."""
    seed_list = _check_options(seeds, tolerance, performance, workers)
    for c in gains_set:
        check_controller(c)
    sc = base_scenario(scenario, duration, dt)
    searches = plan(sc, axes or (), dict(ranges or {}), float(tolerance))
    entries = list(gains_set.items())
    base_tasks = [(base_task, c, e.gains, sc, seed_list) for c, e in entries]
    bases = run_tasks(base_tasks, workers, dask_address, progress=progress, desc="base")
    tasks, skipped = [], []
    for (c, e), b in zip(entries, bases):
        th = None if performance is None else float(performance) * b.worst_itse
        for (a, side), s in searches.items():
            if b.stable:
                tasks.append((margin_task, c, e.gains, sc, a, side, s, seed_list, th))
            else:
                unit = ax.AXES[a].unit
                skipped.append(
                    Margin(
                        c, a, side, unit, s["base"], BASE_UNSTABLE, None, None, s["lo"], s["hi"], 0
                    )
                )
    found = run_tasks(tasks, workers, dask_address, progress=progress)
    order = {(c, a, side): i for i, (c, a, side) in enumerate(
        (c, a, side) for c, _ in entries for a, side in searches
    )}  # fmt: skip
    ms = sorted(found + skipped, key=lambda m: order[(m.controller, m.axis, m.side)])
    run = sc.data["run"]
    prov = provenance(
        gains_set,
        command,
        scenario=sc.name,
        seeds=list(seed_list),
        duration=run["duration"],
        dt=run["dt"],
        tolerance=float(tolerance),
        performance=performance,
        ranges={f"{a}_{side}": [s["lo"], s["hi"]] for (a, side), s in searches.items()},
    )
    return MarginResult(
        sc.name, float(run["duration"]), float(run["dt"]), seed_list, float(tolerance),
        None if performance is None else float(performance), tuple(bases), tuple(ms),
        _notes(sc, searches, performance), prov,
    )  # fmt: skip

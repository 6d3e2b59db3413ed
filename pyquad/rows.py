"""Batches whose rows each fly their own scenario and seed, in one engine call.

``evaluate_rows`` gives, row for row, what one ``pyquad.evaluate`` call per row gives (the
same bits): the batched engine flies rows of different scenarios and seeds side by side in
its lanes, each lane with its own plant, model, disturbance, sensors and reference
(docs/performance.md, "Rows of their own scenario"); Python laws, and ``engine="scalar"``,
fly them one by one in the reference engine. Each distinct (scenario, seed, rotor limit)
is set up once per call.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from . import _core
from .controllers import ControllerLike, engine_controller
from .engine import (
    EFFORTS,
    STATUS_NAMES,
    EvalResult,
    ScenarioLike,
    _engine_scenario,
    _run_settings,
    chosen_engine,
    evaluate,
    param_spec,
    resolve_scenario,
)
from .values import real_array, thread_count


def _runs(scenarios: Sequence[ScenarioLike], seeds: Sequence, duration, dt, max_rotor_speed):
    """Each row's run settings, and the distinct runs: ``(groups, n)`` where groups maps
    (duration, dt) -> (runs [(scenario data, seed, limit)], {row: run index})."""
    resolved: dict[object, object] = {}  # a scenario argument -> (its Scenario, keep-alive)
    keys: dict[tuple, tuple[tuple, int]] = {}
    groups: dict[tuple[float, float], tuple[list, dict[int, int]]] = {}
    for i, (scenario, seed) in enumerate(zip(scenarios, seeds)):
        tag = scenario if isinstance(scenario, str) else id(scenario)
        if tag not in resolved:
            resolved[tag] = (resolve_scenario(scenario), scenario)
        sc = resolved[tag][0]
        d, h, s, limit = _run_settings(sc, duration, dt, seed, max_rotor_speed)
        runs, rows = groups.setdefault((d, h), ([], {}))
        key = (d, h, tag, s, limit)
        if key not in keys:
            keys[key] = ((d, h), len(runs))
            runs.append((_engine_scenario(sc), s, limit))
        rows[i] = keys[key][1]
    return groups


def evaluate_rows(
    controller: ControllerLike,
    gains_batch: np.ndarray | Sequence[Sequence[float]],
    scenarios: Sequence[ScenarioLike],
    seeds: Sequence[int | None],
    thresholds: Sequence[float | None] | np.ndarray | None = None,
    *,
    duration: float | None = None,
    dt: float | None = None,
    max_rotor_speed: float | None = None,
    engine: str = "auto",
    threads: int = 1,
) -> EvalResult:
    """Row i of the (k x p) ``gains_batch`` flown on ``scenarios[i]`` (a built-in name, a
    path or a ``Scenario``) with ``seeds[i]`` and ``thresholds[i]`` (None or inf: none),
    exactly as ``pyquad.evaluate(controller, row, scenarios[i], duration, dt, seeds[i],
    [threshold], max_rotor_speed=...)`` flies it; ``duration``, ``dt``, a seed of None and
    ``max_rotor_speed`` default to each scenario file's. ``engine`` and ``threads`` as for
    ``evaluate``."""
    ctrl = engine_controller(controller)
    threads = thread_count(threads)
    batch = real_array("gains", gains_batch, finite=False)
    if batch.ndim == 1 and batch.size == 0:
        batch = batch.reshape(0, len(param_spec(controller)))
    k = len(batch)
    th = [None] * k if thresholds is None else list(thresholds)
    if not len(scenarios) == len(seeds) == len(th) == k:
        raise ValueError(
            f"evaluate_rows: {k} gains rows need as many scenarios, seeds and thresholds; "
            f"got {len(scenarios)}, {len(seeds)}, {len(th)}"
        )
    limits = real_array("thresholds", [np.inf if t is None else t for t in th], finite=False)
    out = {key: np.zeros(k) for key in ("itse", "cost", "t_end", *EFFORTS)}
    out["status"] = np.zeros(k, dtype=np.int8)
    out["steps"] = np.zeros(k, dtype=np.int64)
    for (d, h), (runs, rows) in _runs(scenarios, seeds, duration, dt, max_rotor_speed).items():
        idx = np.fromiter(rows.keys(), dtype=np.int64, count=len(rows))
        run_of = np.fromiter(rows.values(), dtype=np.int64, count=len(rows))
        part = _core.evaluate_rows(ctrl, batch[idx], runs, run_of, limits[idx], d, h,
                                   chosen_engine(engine, len(idx)), threads)  # fmt: skip
        for key, values in out.items():
            values[idx] = part[key]
    return EvalResult(
        itse=out["itse"],
        cost=out["cost"],
        status=np.asarray(STATUS_NAMES, dtype=object)[out["status"]],
        t_end=out["t_end"],
        steps=out["steps"],
        effort={key: out[key] for key in EFFORTS},
    )


def _plain(r: EvalResult) -> dict[str, np.ndarray]:
    """A result as the workers send it back: plain arrays."""
    effort = {f"effort.{k}": v for k, v in r.effort.items()}
    return {"itse": r.itse, "cost": r.cost, "status": np.asarray(r.status, dtype=str),
            "t_end": r.t_end, "steps": r.steps, **effort}  # fmt: skip


def evaluate_chunk(
    controller: str,
    gains: np.ndarray,
    scenario: str,
    duration: float,
    dt: float,
    seed: int,
    thresholds: np.ndarray | None,
    max_rotor_speed: float | None = None,
    engine: str = "auto",
    threads: int = 1,
) -> dict[str, np.ndarray]:
    """Worker entry point: one engine call, the result as plain arrays.

    ``max_rotor_speed`` (rad/s, None for no limit) limits the rotors, ``engine`` picks
    the engine and ``threads`` its kernels, as in ``pyquad.evaluate``.
    """
    return _plain(evaluate(controller, gains, scenario, duration, dt, seed, thresholds,
                           max_rotor_speed=max_rotor_speed, engine=engine,
                           threads=threads))  # fmt: skip


def evaluate_rows_chunk(controller, gains, scenarios, seeds, thresholds, duration, dt, limit=None,
                        threads=1):  # fmt: skip
    """Worker entry point (``Evaluator.each``): rows each with their own scenario and seed in
    one engine call (on ``threads`` kernels); results as plain arrays."""
    return _plain(evaluate_rows(controller, gains, scenarios, seeds, thresholds,
                                duration=duration, dt=dt, max_rotor_speed=limit,
                                threads=threads))  # fmt: skip


def evaluate_calls(controller, calls: list[tuple], duration: float, dt: float, limit=None):
    """Worker entry point (``Evaluator.each`` with QUADBENCH_EACH=calls): one-row engine
    calls ``(gains row, scenario, seed, threshold)`` in the scalar engine, as ``each`` flew
    its rows before they could be batched; results as plain arrays, in order."""
    parts = [
        _plain(evaluate(controller, np.asarray(g, float)[None, :], sc, duration, dt, int(seed),
                        None if th is None else np.array([th], float), max_rotor_speed=limit,
                        engine="scalar"))
        for g, sc, seed, th in calls
    ]  # fmt: skip
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


#: How ``Evaluator.each`` flies its rows: "rows" (default) in chunks of rows of their own
#: scenario and seed, one batched engine call each; "calls" (environment variable
#: QUADBENCH_EACH=calls) one scalar engine call per row, as before rows could be batched.
#: Both give the same results; the switch is there to compare them.
EACH_PATHS = ("rows", "calls")


def each_path() -> str:
    """The path ``Evaluator.each`` takes (``EACH_PATHS``), from QUADBENCH_EACH."""
    path = os.environ.get("QUADBENCH_EACH", "rows")
    if path not in EACH_PATHS:
        raise ValueError(
            f"QUADBENCH_EACH: {path!r} is not allowed; allowed: {', '.join(EACH_PATHS)}"
        )
    return path

"""Monte Carlo robustness (beyond the paper): the robust scenario over many disturbance seeds."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..engine import evaluate, resolve_scenario
from ..gains_sets import GainsSet, provenance
from ..names import check_controller
from ..results import MonteCarloResult, MonteCarloRow

#: Disturbance seeds of the Monte Carlo study: 0..N-1.
DEFAULT_MC_SEEDS = 20
#: The most seeds a Monte Carlo study takes (some 10 minutes per controller of 20 s runs on
#: one core); a larger count is refused before anything runs, not left to exhaust memory.
MAX_MC_SEEDS = 100_000
_MAX_SEED = 2**63 - 1  # as the tuner's seed


def seed_list(seeds: int | Sequence[int]) -> tuple[int, ...]:
    """The seeds of a Monte Carlo study (``seeds``: N for 0..N-1, or a list), checked:
    ValueError naming ``seeds`` for a count outside 1..MAX_MC_SEEDS, an empty or too long
    list, or a seed outside 0..2^63-1."""
    allowed = f"an integer in [1, {MAX_MC_SEEDS}]"
    if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
        if not 1 <= seeds <= MAX_MC_SEEDS:
            raise ValueError(f"seeds: {seeds} is not allowed; allowed: {allowed}")
        return tuple(range(int(seeds)))
    try:
        n = len(seeds)
    except TypeError:
        raise ValueError(f"seeds: {seeds!r} is not allowed; allowed: {allowed} or a list") from None
    if n > MAX_MC_SEEDS:
        raise ValueError(f"seeds: {n} seeds are not allowed; allowed: at most {MAX_MC_SEEDS}")
    out = tuple(int(s) for s in seeds)
    if not out or min(out) < 0 or max(out) > _MAX_SEED:
        raise ValueError(f"seeds: need at least one seed, all in [0, {_MAX_SEED}]")
    return out


def monte_carlo(
    gains_set: GainsSet,
    seeds: int | Sequence[int] = DEFAULT_MC_SEEDS,
    *,
    scenario: str = "robust",
    duration: float | None = None,
    dt: float | None = None,
    max_rotor_speed: float | None = None,
    command: str | None = None,
) -> MonteCarloResult:
    """The robust scenario over many disturbance seeds (``seeds``: N for 0..N-1, or a list;
    at most ``MAX_MC_SEEDS``, ValueError otherwise, before anything runs).

    ``max_rotor_speed`` (rad/s) limits the rotors of every run, as in ``run_scenario``.
    """
    sc = resolve_scenario(scenario)
    duration = sc.data["run"]["duration"] if duration is None else duration
    dt = sc.data["run"]["dt"] if dt is None else dt
    if max_rotor_speed is None:
        max_rotor_speed = sc.data["plant"]["max_rotor_speed"]
    for c in gains_set:
        check_controller(c)
    seeds_run = seed_list(seeds)
    limit = None if max_rotor_speed is None else float(max_rotor_speed)
    rows = []
    for c, entry in gains_set.items():
        batch = entry.gains[None, :]
        itse, status, t_end = [], [], []
        for s in seeds_run:
            r = evaluate(c, batch, sc, duration, dt, s, max_rotor_speed=limit)
            itse.append(float(r.itse[0]))
            status.append(str(r.status[0]))
            t_end.append(float(r.t_end[0]))
        rows.append(MonteCarloRow(c, seeds_run, tuple(itse), tuple(status), tuple(t_end)))
    extra: dict[str, Any] = {} if limit is None else {"max_rotor_speed": limit}
    prov = provenance(
        gains_set,
        command,
        scenario=sc.name,
        seeds=list(seeds_run),
        duration=duration,
        dt=dt,
        **extra,
    )
    return MonteCarloResult(sc.name, float(duration), float(dt), tuple(rows), prov, limit)

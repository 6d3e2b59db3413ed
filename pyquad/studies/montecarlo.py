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


def _seed_list(seeds: int | Sequence[int]) -> tuple[int, ...]:
    if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
        if seeds < 1:
            raise ValueError(f"seeds: {seeds} is not allowed; allowed: an integer >= 1")
        return tuple(range(int(seeds)))
    out = tuple(int(s) for s in seeds)
    if not out or min(out) < 0:
        raise ValueError("seeds: need at least one seed, all >= 0")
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
    """The robust scenario over many disturbance seeds (``seeds``: N for 0..N-1, or a list).

    ``max_rotor_speed`` (rad/s) limits the rotors of every run, as in ``run_scenario``.
    """
    sc = resolve_scenario(scenario)
    duration = sc.data["run"]["duration"] if duration is None else duration
    dt = sc.data["run"]["dt"] if dt is None else dt
    if max_rotor_speed is None:
        max_rotor_speed = sc.data["plant"]["max_rotor_speed"]
    for c in gains_set:
        check_controller(c)
    seed_list = _seed_list(seeds)
    limit = None if max_rotor_speed is None else float(max_rotor_speed)
    rows = []
    for c, entry in gains_set.items():
        batch = entry.gains[None, :]
        itse, status, t_end = [], [], []
        for s in seed_list:
            r = evaluate(c, batch, sc, duration, dt, s, max_rotor_speed=limit)
            itse.append(float(r.itse[0]))
            status.append(str(r.status[0]))
            t_end.append(float(r.t_end[0]))
        rows.append(MonteCarloRow(c, seed_list, tuple(itse), tuple(status), tuple(t_end)))
    extra: dict[str, Any] = {} if limit is None else {"max_rotor_speed": limit}
    prov = provenance(
        gains_set,
        command,
        scenario=sc.name,
        seeds=list(seed_list),
        duration=duration,
        dt=dt,
        **extra,
    )
    return MonteCarloResult(sc.name, float(duration), float(dt), tuple(rows), prov, limit)

"""The paper's tables (Sec. 5): Table 3 (nominal) and Table 4 (robust), one run per controller."""

from __future__ import annotations

from typing import Any

from ..engine import SCENARIOS, SimResult, resolve_scenario, simulate
from ..gains_sets import GainsSet, provenance
from ..metrics import tracking_cost
from ..names import check_controller
from ..results import RunRow, ScenarioResult


def run_scenario(
    gains_set: GainsSet,
    scenario: str = "nominal",
    *,
    seed: int | None = None,
    duration: float | None = None,
    dt: float | None = None,
    max_rotor_speed: float | None = None,
    command: str | None = None,
) -> ScenarioResult:
    """Every controller of ``gains_set`` once in ``scenario``: the rows of Table 3 or 4.

    ``max_rotor_speed`` (rad/s) limits the rotors - an actuator limit the paper does not
    have, for checking what its gains do on a real vehicle. The recorded runs are kept in
    ``.runs`` for the figures.
    """
    sc = resolve_scenario(scenario)
    run = sc.data["run"]
    seed = run["seed"] if seed is None else seed
    duration = run["duration"] if duration is None else duration
    dt = run["dt"] if dt is None else dt
    if max_rotor_speed is None:
        max_rotor_speed = sc.data["plant"]["max_rotor_speed"]
    for c in gains_set:
        check_controller(c)
    rows, runs = [], {}
    for c, entry in gains_set.items():
        res = simulate(c, entry.gains, sc, duration, dt, seed, max_rotor_speed=max_rotor_speed)
        runs[c] = res
        rows.append(_row(res, seed, entry.source))
    limit = None if max_rotor_speed is None else float(max_rotor_speed)
    prov = provenance(
        gains_set,
        command,
        scenario=sc.name,
        **({} if sc.name in SCENARIOS else {"scenario_file": sc.source}),
        seed=seed,
        duration=duration,
        dt=dt,
        max_rotor_speed=limit,
    )
    return ScenarioResult(
        sc.name, int(seed), float(duration), float(dt), tuple(rows), prov, runs, limit
    )


def _row(res: SimResult, seed: int, source: str) -> RunRow:
    return RunRow(
        controller=res.controller,
        scenario=res.scenario,
        seed=int(seed),
        itse=float(res.itse),
        status=res.status,
        reason=res.reason,
        t_end=float(res.t_end),
        cost=tracking_cost(res),
        source=source,
    )


def nominal_table(gains_set: GainsSet, **kw: Any) -> ScenarioResult:
    """Table 3: the nominal scenario."""
    return run_scenario(gains_set, "nominal", **kw)


def robustness_table(gains_set: GainsSet, **kw: Any) -> ScenarioResult:
    """Table 4: +20 % mass and the seeded random disturbance (seed 0 by default)."""
    return run_scenario(gains_set, "robust", **kw)

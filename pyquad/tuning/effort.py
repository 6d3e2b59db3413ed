"""Effort-bounded tuning: minimise ITSE subject to bounds on actuator effort.

``quadbench tune --max-effort peak_tw=3`` asks for the best gains a vehicle can fly. The
feasibility rule (Deb's, as a cost): a stable trial within every bound costs its ITSE;
a stable trial over a bound costs ``k B (1 + v / (1 + v))`` with v its largest relative
excess (measure / bound - 1) and k B the largest stable ITSE of k scenarios, so every
infeasible trial ranks behind every feasible one, nearer misses first; a trial that
diverges in any scenario costs its usual penalty plus ``2 k B``, behind both. Early
abandon stays exact: only a feasible, stable parent gives thresholds, and a trial
abandoned against it costs more than it either way.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..engine import EvalResult
from .errors import TuningError

G = 9.81

#: bound name -> (what it bounds, unit)
EFFORT_BOUNDS: dict[str, tuple[str, str]] = {
    "peak_tw": ("peak thrust over the plant's weight", "-"),
    "peak_rotor_speed": ("peak rotor speed", "rad/s"),
    "thrust_rms": ("RMS of U1 minus the plant's hover thrust", "N"),
    "rotor_energy": ("the rotors' aerodynamic work over the run", "J"),
}


def _allowed() -> str:
    return ", ".join(f"{k} ({u})" for k, (_, u) in EFFORT_BOUNDS.items())


def parse_max_effort(value: Any) -> dict[str, float] | None:
    """``None``, a mapping or text like ``"peak_tw=3,rotor_energy=2e4"`` -> {name: bound}."""
    if value is None or value == {}:
        return None
    if isinstance(value, str):
        items = {}
        for part in value.split(","):
            name, sep, number = part.partition("=")
            if not sep:
                raise TuningError(
                    f"max_effort: {part!r} is not allowed; allowed: NAME=BOUND, NAME one of "
                    f"{_allowed()}"
                )
            items[name.strip()] = number.strip()
        value = items
    if not isinstance(value, Mapping):
        raise TuningError(f"max_effort: {value!r} is not allowed; allowed: NAME=BOUND pairs")
    out: dict[str, float] = {}
    for name, bound in value.items():
        if name not in EFFORT_BOUNDS:
            raise TuningError(f"max_effort: unknown name {name!r}; allowed: {_allowed()}")
        try:
            b = float(bound) if not isinstance(bound, bool) else math.nan
        except (TypeError, ValueError):
            b = math.nan
        if not (math.isfinite(b) and b > 0):
            raise TuningError(
                f"max_effort: {name} = {bound!r} is not allowed; allowed: a finite number > 0"
            )
        out[name] = b
    return dict(sorted(out.items()))


def measures(res: EvalResult, plant_mass: float) -> dict[str, np.ndarray]:
    """Each bounded measure of every row of ``res``."""
    e = res.effort
    return {
        "peak_tw": np.asarray(e["peak_thrust"]) / (plant_mass * G),
        "peak_rotor_speed": np.asarray(e["peak_rotor_speed"]),
        "thrust_rms": np.asarray(e["thrust_rms_deviation"]),
        "rotor_energy": np.asarray(e["rotor_energy"]),
    }


def excess(res: EvalResult, limits: Mapping[str, float], plant_mass: float) -> np.ndarray:
    """The largest relative excess over the bounds of every row (0 within all of them)."""
    m = measures(res, plant_mass)
    v = np.zeros(len(res))
    for name, bound in limits.items():
        v = np.maximum(v, m[name] / bound - 1.0)
    return v


def bounded_cost(
    itse_cost: np.ndarray, diverged: np.ndarray, abandoned: np.ndarray, v: np.ndarray, kb: float
) -> np.ndarray:
    """The feasibility rule above, from the usual cost of each trial (summed over its
    scenarios), whether it diverged or was abandoned anywhere, and its largest excess."""
    infeasible = np.where(v > 0, kb * (1.0 + v / (1.0 + v)), itse_cost)
    cost = np.where(diverged, itse_cost + 2.0 * kb, infeasible)
    return np.where(abandoned & ~diverged, itse_cost, cost)

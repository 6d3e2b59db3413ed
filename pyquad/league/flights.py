"""One test flight of the league and the figures the field reports of it (docs/league.md).

A flight is recorded on the scalar engine (``pyquad.simulate``) and measured from its
recording, over the steps it flew:

- ``itse``: the engine's ITSE (Eq. 68);
- ``rmse`` and ``max_error``: of the position error |p_d - p| (m);
- ``failed``: the run diverged (the engine's bounds), the law raised or returned a bad value,
  or ``max_error`` exceeded the protocol's ``failure_error``;
- ``saturation_time``: seconds with some rotor at 98 % of its cap or more (with rotor lag the
  speeds approach the cap without reaching it; 2 % is no headroom left); 0 with no cap;
- ``tilt_time``: seconds with |phi| or |theta| above the scenario's tilt limit;
- ``peak_tw``: peak U1 over the plant's weight; ``rotor_energy`` (J), the engine's.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import _core
from ..engine import PARAMS, engine_controller, gains_vector, resolve_scenario, simulate
from .store import FlightRow

#: A rotor at this share of its cap or above counts as saturated.
SATURATION_SHARE = 0.98


def fly(law: str, gains: Any, scenario: str, seed: int, failure_error: float) -> dict[str, Any]:
    """The figures of one flight as FlightRow's fields (without the keys law, seed, test)."""
    sc = resolve_scenario(scenario)
    try:
        res = simulate(law, gains, sc, seed=seed)
    except (ValueError, ArithmeticError, RuntimeError) as exc:
        # A Python law that raised or returned NaN/inf/the wrong size (ControllerError)
        return _failure(str(exc).splitlines()[0][:500])
    n = len(res.t)
    dt = float(sc.data["run"]["dt"])
    err = np.linalg.norm(res.errors[:, :3], axis=1) if n else np.zeros(0)
    rmse = float(np.sqrt(np.mean(err**2))) if n else math.nan
    max_error = float(np.max(err)) if n else math.nan
    cap = sc.data["plant"]["max_rotor_speed"]
    if cap is None or cap == math.inf or n == 0:
        sat = 0.0
    else:
        sat = dt * int(np.sum(np.max(res.rotor_speeds, axis=1) >= SATURATION_SHARE * float(cap)))
    limit = math.radians(float(sc.data["readings"]["tilt_limit"]))
    tilt = np.max(np.abs(res.state[:, 3:5]), axis=1) if n else np.zeros(0)
    weight = float(sc.data["plant"]["mass"]) * PARAMS["g"]
    failed = res.status != "ok" or not (max_error <= failure_error)
    return {
        "status": res.status,
        "reason": res.reason,
        "itse": float(res.itse),
        "rmse": rmse,
        "max_error": max_error,
        "failed": int(failed),
        "saturation_time": sat,
        "tilt_time": dt * int(np.sum(tilt > limit)),
        "peak_tw": float(np.max(res.U[:, 0])) / weight if n else math.nan,
        "rotor_energy": float(res.effort.get("rotor_energy", math.nan)),
        "message": "",
    }


def _failure(message: str) -> dict[str, Any]:
    nan = math.nan
    return {
        "status": "error", "reason": "the law failed", "itse": nan, "rmse": nan,
        "max_error": nan, "failed": 1, "saturation_time": nan, "tilt_time": nan,
        "peak_tw": nan, "rotor_energy": nan, "message": message,
    }  # fmt: skip


def flight_row(law: str, tuner_seed: int, test: str, seed: int, d: dict[str, Any]) -> FlightRow:
    return FlightRow(law=law, tuner_seed=tuner_seed, test=test, seed=seed, **d)


def step_time_us(law: str, gains: Any, scenario: str, seed: int, repeats: int = 3) -> float:
    """The law's compute time per control step (us) on the scalar engine, flying
    ``scenario`` (``_core.law_step_time``: the clock around each step, best of ``repeats``);
    NaN if the law fails in that flight."""
    sc = resolve_scenario(scenario)
    run = sc.data["run"]
    cap = sc.data["plant"]["max_rotor_speed"]
    try:
        d = _core.law_step_time(
            engine_controller(law),
            np.asarray(gains_vector(law, gains), dtype=float),
            sc.data,
            float(run["duration"]),
            float(run["dt"]),
            int(seed),
            None if cap is None or cap == math.inf else float(cap),
            int(repeats),
        )
    except (ValueError, ArithmeticError, RuntimeError):
        return math.nan
    return float(d["seconds_per_step"]) * 1e6

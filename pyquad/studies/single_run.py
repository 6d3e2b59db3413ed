"""One closed-loop run and what it cost, as ``quadbench simulate`` reports it."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..engine import CONTROLLERS, SimResult, simulate
from ..metrics import tracking_cost
from ..names import controller_label


def single_run(
    controller: str,
    gains: np.ndarray,
    scenario: str = "nominal",
    duration: float | None = None,
    dt: float | None = None,
    seed: int = 0,
    *,
    max_rotor_speed: float | None = None,
    gains_source: str = "",
) -> tuple[SimResult, dict[str, Any]]:
    """The run, and a flat summary of it: ITSE, how it ended and its tracking cost
    (peak and RMS of U1..U4, thrust-to-weight, peak rotor speed, peak tilt). ``duration``
    and ``dt`` default to the scenario's ``[run]`` values."""
    res = simulate(controller, gains, scenario, duration, dt, seed, max_rotor_speed=max_rotor_speed)
    summary = {
        "controller": controller_label(controller),
        "gains_source": gains_source,
        "scenario": scenario,
        "seed": seed,
        "max_rotor_speed": max_rotor_speed,
        "itse": res.itse,
        "status": res.status,
        "reason": res.reason,
        "t_end": res.t_end,
        **tracking_cost(res).as_dict(),
    }
    if controller not in CONTROLLERS:  # a Python law: say which code flew
        summary["controller_key"] = str(controller)
    return res, summary

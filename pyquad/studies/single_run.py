"""One closed-loop run and what it cost, as ``quadbench simulate`` reports it."""

from __future__ import annotations

import threading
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
    res = _interruptible(
        simulate, controller, gains, scenario, duration, dt, seed, max_rotor_speed=max_rotor_speed
    )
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


def _interruptible(fn, *args, **kw):
    """``fn(*args, **kw)``; for a built-in law in a daemon thread that the caller waits for
    a tenth of a second at a time, so that Ctrl-C (KeyboardInterrupt, seen by the main
    thread only) stops ``quadbench simulate`` at once although the engine flies the run -
    up to 3600 s of simulated time, seconds of computing - with the GIL released; the
    abandoned thread ends with the process. A Python law runs in the caller's thread: it
    takes the GIL every step, where KeyboardInterrupt is raised anyway."""
    if args[0] not in CONTROLLERS:
        return fn(*args, **kw)
    out: dict[str, Any] = {}

    def target() -> None:
        try:
            out["value"] = fn(*args, **kw)
        except BaseException as exc:  # handed to the caller's thread
            out["error"] = exc

    thread = threading.Thread(target=target, name="quadbench-simulate", daemon=True)
    thread.start()
    while thread.is_alive():
        thread.join(0.1)
    if "error" in out:
        raise out["error"]
    return out["value"]

"""Engine speed: whole 20 s simulations on one core, per controller."""

from __future__ import annotations

import time

import numpy as np

from ..engine import CONTROLLERS, evaluate
from ..gains import example_gains
from ..names import controller_label

#: The most runs ``run_bench`` times per controller (``repeat``) and compares in one batch
#: (``batch``): both are held as arrays of gains, so a larger count would exhaust memory.
MAX_REPEAT = 100_000
MAX_BATCH = 100_000


def _timed(fn, repeat: int = 3) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def run_bench(
    repeat: int = 20,
    batch: int = 80,
    duration: float = 20.0,
    dt: float = 0.001,
    controllers: tuple = CONTROLLERS,
    scenario: str = "nominal",
) -> list[dict]:
    """Per controller: sims/s and ns per RK4 step of ``repeat`` nominal runs of the
    example gains (best of 3 timings), and the time of one ``evaluate`` of ``batch``
    candidates over ``batch`` single-row ``evaluate`` calls (its batching overhead).
    ``controllers`` may name Python laws (keys or classes) beside the built-in ones;
    ``scenario`` (a name or file) times its features: compare ns per step, since a run
    that diverges stops early."""
    for name, value, most in (("repeat", repeat, MAX_REPEAT), ("batch", batch, MAX_BATCH)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise ValueError(
                f"{name}: {value!r} is not allowed; allowed: an integer in [1, {most}]"
            )
        if not 1 <= value <= most:
            raise ValueError(f"{name}: {value} is not allowed; allowed: an integer in [1, {most}]")
    rows = []
    for ctrl in controllers:
        one = example_gains(ctrl)[None, :]
        many = np.repeat(one, repeat, axis=0)
        batch_rows = np.repeat(one, batch, axis=0)

        def run(gains: np.ndarray, ctrl: str = ctrl):
            return evaluate(ctrl, gains, scenario, duration=duration, dt=dt)

        run(one)  # warm-up
        res = run(many)
        steps = int(res.steps.sum())
        t_many = _timed(lambda many=many: run(many))
        t_batch = _timed(lambda b=batch_rows: run(b), 2)
        t_single = _timed(lambda one=one: [run(one) for _ in range(batch)], 2)
        rows.append(
            {
                "controller": controller_label(ctrl),
                "scenario": scenario,
                "sims_per_s": repeat / t_many,
                "ms_per_sim": 1e3 * t_many / repeat,
                "ns_per_step": 1e9 * t_many / steps,
                "batch_over_single": t_batch / t_single,
                "status": str(res.status[0]),
            }
        )
    return rows

"""mpc's own compute time per control step, and its share of a run, against lqr's.

The scalar engine's clock around each law step (``_core.law_step_time``, best of
``--repeats``) on the nominal spiral, in two flights:

  * unconstrained: the example weights, no constraint active, so nearly every solve
    takes the unconstrained check (-H^-1 f);
  * constrained: log10_Q.pos_xy = 4, a tilt limit of 0.2 rad and a rotor cap of 1.3
    times the hover speed, so most solves run the ADMM's 50 iterations on the four QPs
    (docs/model.md, "mpc").

Each flight's whole 20 s run (``pyquad.evaluate``, best of the repeats) gives the law's
share of the run (the clock's own cost, some 40 ns a step, is in the law's figure). lqr
(the same error model, no QP) is the reference; the ratios hold under load better than
the absolute times.

    python benchmarks/mpc_cost.py                # a few seconds
    python benchmarks/mpc_cost.py --repeats 9 --json
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import time

import numpy as np

import pyquad
from pyquad import _core
from pyquad.engine import resolve_scenario
from pyquad.studies.margin_axes import hover_speed

STATUS = {0: "ok", 1: "diverged", 2: "abandoned"}


def flights() -> dict[str, tuple[dict, np.ndarray, float | None]]:
    base = resolve_scenario("nominal").data
    gains = np.asarray(pyquad.example_gains("mpc"), float)
    tight = copy.deepcopy(base)
    tight["readings"]["tilt_limit"] = 0.2
    pushed = gains.copy()
    pushed[0] = 4.0  # log10_Q.pos_xy
    cap = 1.3 * hover_speed(base)
    return {"unconstrained": (base, gains, None), "constrained": (tight, pushed, cap)}


def measure(law: str, scenario: dict, gains: np.ndarray, cap: float | None, repeats: int):
    step = _core.law_step_time(law, gains, scenario, 20.0, 0.001, 0, cap, repeats)
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = _core.evaluate(law, gains[None, :], scenario, 20.0, 0.001, 0, None, cap, "scalar")
        best = min(best, time.perf_counter() - t0)
    steps = int(r["steps"][0])
    law_s = step["seconds_per_step"] * steps
    return {
        "law_us_per_step": step["seconds_per_step"] * 1e6,
        "run_ms": best * 1e3,
        "law_share": law_s / best,
        "status": int(r["status"][0]),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="best of (default 5)")
    ap.add_argument("--json", action="store_true", help="print the figures as JSON")
    a = ap.parse_args()
    out = {}
    for name, (scenario, gains, cap) in flights().items():
        for law in ("mpc", "lqr"):
            out[f"{law} {name}"] = measure(law, scenario, gains, cap, a.repeats)
    if a.json:
        print(json.dumps(out, indent=2))
        return
    print(f"{'flight':26s} {'law us/step':>12s} {'run ms':>8s} {'law share':>10s}  run")
    for key, m in out.items():
        print(f"{key:26s} {m['law_us_per_step']:12.3f} {m['run_ms']:8.2f} "
              f"{100 * m['law_share']:9.0f} %  {STATUS.get(m['status'], m['status'])}")  # fmt: skip


if __name__ == "__main__":
    main()

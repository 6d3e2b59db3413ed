"""Agreement of the batched SIMD engine with the scalar reference engine, over every
built-in law, every shipped scenario and N uniformly random gains each (default 1000):

    python benchmarks/agreement.py [--gains 1000] [--duration 20] [--json FILE]

For each (law, scenario): how many runs fly the whole time (ok; the others diverge,
since nothing is abandoned without thresholds), how many end the same (status and step
count), how many have bit for bit the same ITSE, and how many every summary (ITSE, cost,
t_end, steps, status and the effort measures) bit for bit; and the largest relative ITSE
difference. The engines share their arithmetic (tests/python/test_batched.py), so every
count should equal the runs.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from pyquad import _core
from pyquad.engine import evaluate, param_spec
from pyquad.scenarios import builtin_scenarios

LAWS = ("pid", "bsc", "ibsc", "smc", "ismc", "geo")


def same_bits(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Element-wise: equal, or both NaN."""
    return (a == b) | (np.isnan(a) & np.isnan(b))


def one(ctrl: str, scenario: str, n: int, duration: float, seed: int) -> dict:
    spec = param_spec(ctrl)
    lo, hi = np.asarray(spec.lower), np.asarray(spec.upper)
    gains = lo + (hi - lo) * np.random.default_rng(seed).random((n, len(lo)))
    ref = evaluate(ctrl, gains, scenario, duration=duration, engine="scalar")
    fast = evaluate(ctrl, gains, scenario, duration=duration, engine="batched")
    same_end = (ref.status == fast.status) & (ref.steps == fast.steps)
    itse = same_bits(ref.itse, fast.itse)
    every = same_end & itse & same_bits(ref.cost, fast.cost) & same_bits(ref.t_end, fast.t_end)
    for k in ref.effort:
        every &= same_bits(ref.effort[k], fast.effort[k])
    gap = np.abs(ref.itse - fast.itse) / np.maximum(np.abs(ref.itse), 1e-300)
    return {
        "controller": ctrl,
        "scenario": scenario,
        "runs": n,
        "ok_runs": int((ref.status == "ok").sum()),
        "same_end": int(same_end.sum()),
        "itse_identical": int(itse.sum()),
        "all_identical": int(every.sum()),
        "worst_gap": float(np.nanmax(gap, initial=0.0)),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gains", type=int, default=1000, help="Random gains per law and scenario.")
    ap.add_argument("--duration", type=float, default=20.0, help="Run length, s.")
    ap.add_argument("--json", help="Also write the rows to this JSON file.")
    args = ap.parse_args()
    print(f"batched engine: {_core.simd_target()} ({_core.simd_lanes()} lanes)")
    print(f"{'law':<5} {'scenario':<10} {'ok':>5} {'same end':>9} "
          f"{'ITSE same bits':>15} {'all same bits':>14} {'worst gap':>10}")  # fmt: skip
    rows = []
    t0 = time.perf_counter()
    for scenario in sorted(builtin_scenarios()):
        for i, ctrl in enumerate(LAWS):
            r = one(ctrl, scenario, args.gains, args.duration, seed=i)
            rows.append(r)
            print(f"{ctrl:<5} {scenario:<10} {r['ok_runs']:>5} "
                  f"{r['same_end']:>9} {r['itse_identical']:>15} {r['all_identical']:>14} "
                  f"{r['worst_gap']:>10.2g}", flush=True)  # fmt: skip
    total = {k: sum(r[k] for r in rows) for k in rows[0] if isinstance(rows[0][k], int)}
    print(f"all: {total}  ({time.perf_counter() - t0:.0f} s)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rows": rows, "total": total}, f, indent=1)


if __name__ == "__main__":
    main()

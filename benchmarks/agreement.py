"""Agreement of the batched SIMD engine with the scalar reference engine, over every
built-in law, every shipped scenario and N random gains each (default 1000):

    python benchmarks/agreement.py [--gains 1000] [--duration 20] [--json FILE]

For each (law, scenario): how many runs end the same (status and step count), how
many agree to 1e-9 in ITSE, and of the runs that do not, how many the scalar engine
itself moves as much when every gain moves by one unit in the last place (the run
amplifies last-bit differences: see tests/python/test_batched.py).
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


def rel(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a - b) / np.maximum(np.abs(a), 1e-300)


def one(ctrl: str, scenario: str, n: int, duration: float, seed: int) -> dict:
    spec = param_spec(ctrl)
    lo, hi = np.asarray(spec.lower), np.asarray(spec.upper)
    gains = lo + (hi - lo) * np.random.default_rng(seed).random((n, len(lo)))
    ref = evaluate(ctrl, gains, scenario, duration=duration, engine="scalar")
    fast = evaluate(ctrl, gains, scenario, duration=duration, engine="batched")
    moved = np.nextafter(gains, (lo + hi) / 2)
    again = evaluate(ctrl, moved, scenario, duration=duration, engine="scalar")
    same_end = (ref.status == fast.status) & (ref.steps == fast.steps)
    gap, nudge = rel(ref.itse, fast.itse), rel(ref.itse, again.itse)
    close = gap <= 1e-9
    flew = ref.status != "diverged"
    # A run off by more than 1e-9 "explained" if a 1-ulp change of its gains moves the
    # scalar engine's ITSE (or end) by at least a thousandth of the engines' gap.
    ends_move = (ref.status != again.status) | (ref.steps != again.steps)
    explained = ~close & ((nudge >= 1e-3 * gap) | ends_move)
    return {
        "controller": ctrl,
        "scenario": scenario,
        "runs": n,
        "ok_runs": int((ref.status == "ok").sum()),
        "same_end": int(same_end.sum()),
        "within_1e-9": int(close.sum()),
        "ok_within_1e-9": int((close & (ref.status == "ok")).sum()),
        "flew_within_1e-9": int((close & flew).sum()),
        "flew": int(flew.sum()),
        "off_explained_by_sensitivity": int(explained.sum()),
        "off_unexplained": int((~close & ~explained).sum()),
        "worst_gap": float(gap.max()),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gains", type=int, default=1000, help="Random gains per law and scenario.")
    ap.add_argument("--duration", type=float, default=20.0, help="Run length, s.")
    ap.add_argument("--json", help="Also write the rows to this JSON file.")
    args = ap.parse_args()
    print(f"batched engine: {_core.simd_target()} ({_core.simd_lanes()} lanes)")
    print(f"{'law':<5} {'scenario':<10} {'ok':>5} {'same end':>9} {'<=1e-9':>7} "
          f"{'flew<=1e-9':>11} {'off: sensitive':>15} {'unexplained':>12}")  # fmt: skip
    rows = []
    t0 = time.perf_counter()
    for scenario in sorted(builtin_scenarios()):
        for i, ctrl in enumerate(LAWS):
            r = one(ctrl, scenario, args.gains, args.duration, seed=i)
            rows.append(r)
            print(f"{ctrl:<5} {scenario:<10} {r['ok_runs']:>5} {r['same_end']:>9} "
                  f"{r['within_1e-9']:>7} {r['flew_within_1e-9']:>5}/{r['flew']:<5} "
                  f"{r['off_explained_by_sensitivity']:>15} {r['off_unexplained']:>12}",
                  flush=True)  # fmt: skip
    total = {k: sum(r[k] for r in rows) for k in rows[0] if isinstance(rows[0][k], int)}
    print(f"all: {total}  ({time.perf_counter() - t0:.0f} s)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rows": rows, "total": total}, f, indent=1)


if __name__ == "__main__":
    main()

"""Tuning speed: evaluations per second with 1 and 2 workers, the full BSC budget, and the
share of RK4 steps early abandon saves.

    python benchmarks/bench_tune.py                 # everything (about 3 minutes)
    python benchmarks/bench_tune.py --skip-full     # only the worker scaling and abandon share
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

import pyquad
from pyquad.parallel import Evaluator
from pyquad.tuning import tune


def stable_batch(controller: str, k: int, seed: int = 0) -> np.ndarray:
    """k gains near the shipped example gains: every run flies the full 20 s."""
    spec = pyquad.param_spec(controller)
    g = pyquad.example_gains(controller)
    rng = np.random.default_rng(seed)
    x = g * (1.0 + 0.02 * rng.standard_normal((k, len(spec))))
    return np.clip(x, spec.lower, spec.upper)


def evals_per_second(controller: str, batch: np.ndarray, workers: int, repeat: int) -> float:
    with Evaluator(controller, workers=workers) as ev:
        ev(batch[: 2 * workers])  # start the pool's workers before timing
        best = np.inf
        for _ in range(repeat):
            t = time.perf_counter()
            ev(batch)
            best = min(best, time.perf_counter() - t)
    return len(batch) / best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default="bsc")
    ap.add_argument("--batch", type=int, default=160, help="rows per timed batch")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument(
        "--abandon-iterations",
        type=int,
        default=100,
        help="iterations of the early abandon on/off comparison",
    )
    ap.add_argument("--skip-full", action="store_true", help="skip the full 80 x 1000 run")
    args = ap.parse_args()

    batch = stable_batch(args.controller, args.batch)
    e1 = evals_per_second(args.controller, batch, 1, args.repeat)
    e2 = evals_per_second(args.controller, batch, 2, args.repeat)
    print(f"{args.controller}: {args.batch} full 20 s evaluations per batch, best of {args.repeat}")
    print(f"  1 worker : {e1:8.1f} evaluations/s")
    print(f"  2 workers: {e2:8.1f} evaluations/s  (x{e2 / e1:.2f})")

    with tempfile.TemporaryDirectory() as tmp:
        runs = {}
        for on in (True, False):
            res = tune(
                args.controller,
                iterations=args.abandon_iterations,
                out_dir=Path(tmp) / str(on),
                early_abandon=on,
                progress=False,
            )
            runs[on] = json.loads((res.out_dir / "metadata.json").read_text())
            runs[on]["history"] = res.history
        same = runs[True]["history"] == runs[False]["history"]
        saved = 1.0 - runs[True]["rk4_steps"] / runs[False]["rk4_steps"]
        print(
            f"early abandon, 80 x {args.abandon_iterations}: identical history {same}; "
            f"RK4 steps {runs[True]['rk4_steps']} vs {runs[False]['rk4_steps']} "
            f"(saves {100 * saved:.1f} %); wall {runs[True]['wall_time']:.1f} s vs "
            f"{runs[False]['wall_time']:.1f} s"
        )

        if not args.skip_full:
            t = time.perf_counter()
            res = tune(
                args.controller,
                population=80,
                iterations=1000,
                workers=2,
                out_dir=Path(tmp) / "full",
                progress=False,
            )
            wall = time.perf_counter() - t
            meta = json.loads((res.out_dir / "metadata.json").read_text())
            print(
                f"full budget {args.controller} 80 x 1000 ({meta['evaluations']} evaluations, "
                f"2 workers): {wall:.1f} s, best ITSE {res.best_itse:.6g}, "
                f"{meta['evaluations'] / wall:.0f} evaluations/s, RK4 steps saved by early "
                f"abandon at most {100 * meta['rk4_steps_saved_at_most']:.1f} %"
            )


if __name__ == "__main__":
    main()

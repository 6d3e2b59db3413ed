"""Compiled Python laws (pyquad.jit) against the same law interpreted and in C++.

examples/pd.py interpreted, examples/pd_jit.py compiled with Numba, the same PD in C++
(examples/plugin/pd.cpp, built into a scratch directory as a plugin by
``python -P -m pyquad.build_law``: the C++ reference) and the built-in ``pid`` (C++, a PD
with integral terms on the same cascade) are flown in the scalar engine, interleaved
round by round, so the ratios hold under load:

  * per run: a 20 s run (20,000 control steps) through ``pyquad.evaluate``, best per round;
  * the law alone: its own compute time per control step (``_core.law_step_time``);
  * evaluate of a batch of k rows (the compiled law: a scalar loop over rows, GIL released)
    against k ``simulate`` calls.
  * two threads calling evaluate at once against one thread flying their runs (the
    compiled law never takes the GIL);
  * compiling: the first flight of pd_jit in a fresh process, Numba's cache warm or not.

    python benchmarks/jit_laws.py                # about a minute
    python benchmarks/jit_laws.py --rounds 7 --json
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import pyquad
from pyquad import _core
from pyquad.controllers import engine_controller

ROOT = Path(__file__).resolve().parents[1]
REF = "pd_cpp (C++)"
LAWS = {
    "pd interpreted": f"{ROOT / 'examples' / 'pd.py'}:PD",
    "pd_jit compiled": f"{ROOT / 'examples' / 'pd_jit.py'}:PD",
    REF: "",  # the plugin, once built (main)
    "pid (C++)": "pid",
}


def build_plugin(where: str) -> str:
    """examples/plugin/pd.cpp built into ``where``; its law's key."""
    so = Path(where) / "pd.so"
    cmd = [sys.executable, "-P", "-m", "pyquad.build_law", str(ROOT / "examples/plugin/pd.cpp")]
    subprocess.run([*cmd, "-o", str(so)], check=True, stdout=subprocess.DEVNULL)
    return f"{so}:pd_cpp"


def per_run(key: str, duration: float) -> float:
    g = pyquad.example_gains(key)[None, :]
    t = time.perf_counter()
    res = pyquad.evaluate(key, g, duration=duration, engine="scalar")
    elapsed = time.perf_counter() - t
    assert res.status[0] == "ok", key
    return elapsed


def per_step(key: str, duration: float) -> float:
    d = _core.law_step_time(
        engine_controller(key), pyquad.example_gains(key), "nominal", duration, 0.001, 0, None, 1
    )
    return d["seconds_per_step"]


def batch_vs_loop(key: str, k: int, duration: float) -> tuple[float, float]:
    g = np.repeat(pyquad.example_gains(key)[None, :], k, axis=0)
    t = time.perf_counter()
    ev = pyquad.evaluate(key, g, duration=duration)
    t_batch = time.perf_counter() - t
    t = time.perf_counter()
    itse = [pyquad.simulate(key, row, duration=duration).itse for row in g]
    t_loop = time.perf_counter() - t
    assert np.array_equal(ev.itse, itse), key
    return t_batch, t_loop


def two_threads_speedup(key: str, k: int, duration: float) -> float:
    """2k runs in one evaluate call over k runs in each of two threads at once: about 2
    when the law never takes the GIL (and two cores are free), about 1 when it does."""
    from concurrent.futures import ThreadPoolExecutor

    g = np.repeat(pyquad.example_gains(key)[None, :], k, axis=0)
    t = time.perf_counter()
    pyquad.evaluate(key, np.vstack([g, g]), duration=duration)
    one = time.perf_counter() - t
    with ThreadPoolExecutor(2) as pool:
        t = time.perf_counter()
        list(pool.map(lambda rows: pyquad.evaluate(key, rows, duration=duration), [g, g]))
        two = time.perf_counter() - t
    return one / two


def first_flight_seconds() -> float:
    code = (
        "import time, pyquad; from pyquad.controllers import engine_controller; "
        f"t = time.perf_counter(); engine_controller({LAWS['pd_jit compiled']!r}); "
        "print(time.perf_counter() - t)"
    )
    cmd = [sys.executable, "-P", "-c", code]  # -P: a clone's pyquad/ must not shadow the install
    out = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return float(out.stdout.strip())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        LAWS[REF] = build_plugin(tmp)
        measure(args)


def measure(args: argparse.Namespace) -> None:
    for key in LAWS.values():  # compile, load, warm up
        per_run(key, 1.0)
    runs = {name: [] for name in LAWS}
    steps = {name: [] for name in LAWS}
    for _ in range(args.rounds):  # interleaved: each round flies every law once
        for name, key in LAWS.items():
            runs[name].append(per_run(key, args.duration))
            steps[name].append(per_step(key, args.duration))
    best = {n: min(v) for n, v in runs.items()}
    law = {n: min(v) for n, v in steps.items()}
    t_batch, t_loop = batch_vs_loop(LAWS["pd_jit compiled"], args.batch, args.duration)
    cold_or_warm = [first_flight_seconds() for _ in range(2)]
    threads = {
        n: two_threads_speedup(LAWS[n], args.batch, args.duration)
        for n in ("pd_jit compiled", "pd interpreted")
    }
    ref, jit = best[REF], best["pd_jit compiled"]
    # Per round (the laws flown back to back), then the median: robust to the load.
    ratio = {n: float(np.median(np.array(runs[n]) / np.array(runs[REF]))) for n in LAWS}
    step_ratio = {n: float(np.median(np.array(steps[n]) / np.array(steps[REF]))) for n in LAWS}
    result = {
        "ms_per_run": {n: 1e3 * v for n, v in best.items()},
        "ns_per_law_step": {n: 1e9 * v for n, v in law.items()},
        "per_run_ratio_to_cpp": ratio,
        "law_step_ratio_to_cpp": step_ratio,
        "best_per_run_ratio_to_cpp": {n: v / ref for n, v in best.items()},
        "interpreted_over_compiled": best["pd interpreted"] / jit,
        "law_step_interpreted_over_compiled": law["pd interpreted"] / law["pd_jit compiled"],
        "evaluate_batch_over_simulate_loop": t_batch / t_loop,
        "first_flight_s_fresh_process": cold_or_warm,
        "two_threads_speedup": threads,
        "rounds": args.rounds,
    }
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(f"per 20 s run, {args.rounds} interleaved rounds (scalar engine); ratios: the median")
    print(f"of the rounds' ratios to {REF}, the same PD; times: the best round")
    for n in LAWS:
        print(
            f"  {n:16s} {1e3 * best[n]:8.2f} ms   {ratio[n]:6.2f} x C++   "
            f"law alone {1e9 * law[n]:8.1f} ns/step {step_ratio[n]:6.2f} x C++"
        )
    print(f"interpreted / compiled per run: {result['interpreted_over_compiled']:.1f} x")
    print(
        f"evaluate of {args.batch} rows / {args.batch} simulate calls (recording): "
        f"{result['evaluate_batch_over_simulate_loop']:.2f}"
    )
    print(
        "two threads at once over one, same runs: "
        + ", ".join(f"{n} {v:.2f} x" for n, v in threads.items())
    )
    print(
        "first flight of pd_jit in a fresh process (s): "
        + ", ".join(f"{s:.2f}" for s in cold_or_warm)
    )


if __name__ == "__main__":
    main()

"""``quadbench map`` with its defaults, rows flown one scalar engine call per run (the path
before ``Evaluator.each`` batched them, QUADBENCH_EACH=calls) against rows of their own
scenario and seed in the batched engine's lanes (the default), in the same conditions:
the two alternate, each into a scratch --out, and the ratio of their wall times is
printed. Their files must be identical (checked).

    python benchmarks/map_speed.py                # one old/new pair (several minutes)
    python benchmarks/map_speed.py --repeats 2 -- --points 11   # extra map options after --
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def run_map(path: str, out: Path, extra: list[str]) -> float:
    env = {**os.environ, "QUADBENCH_EACH": path}
    # run in out's parent with a relative --out: the same command (provenance) in both
    out.parent.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, "-P", "-m", "quadbench_cli.main", "map", "--no-progress",
           "--out", out.name, *extra]  # fmt: skip
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL, cwd=out.parent)
    return time.perf_counter() - t0


def results(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in out.iterdir() if p.suffix in (".json", ".csv")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=1, help="old/new pairs (default 1)")
    ap.add_argument("extra", nargs="*", help="options passed on to quadbench map")
    a = ap.parse_args()
    times: dict[str, list[float]] = {"calls": [], "rows": []}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(a.repeats):
            order = ("calls", "rows") if i % 2 == 0 else ("rows", "calls")
            outs = {}
            for path in order:
                outs[path] = Path(tmp) / f"{path}{i}" / "out"
                times[path].append(run_map(path, outs[path], a.extra))
                print(f"{path:5s} run {i}: {times[path][-1]:7.1f} s", flush=True)
            same = results(outs["calls"]) == results(outs["rows"])
            print(f"pair {i}: result files identical: {same}", flush=True)
            if not same:
                sys.exit("the two paths wrote different results")
    old, new = min(times["calls"]), min(times["rows"])
    print(f"quadbench map {' '.join(a.extra) or '(defaults)'}: one call per row {old:.1f} s, "
          f"batched rows {new:.1f} s, ratio old/new {old / new:.2f}")  # fmt: skip


if __name__ == "__main__":
    main()

"""A compiled Python law's tuning against bsc's, the same budget (issue: within 3x).

``quadbench tune --population 80 --iterations 250 --workers 2`` (the paper's budget,
20,080 evaluations) of the built-in bsc (lane code) and of examples/bsc_jit.py (the same
law as a compiled Python law, flown by lane), and of examples/pd_jit.py for reference,
alternated round by round so that the ratios hold while the machine's speed drifts. Each
tuning's wall time and RK4 steps flown (its metadata.json) are reported, and each law's
median wall time over bsc's.

The tunings fly a copy of the nominal scenario without rotor inertia (Jr = 0 in [plant]
and [model]): bsc_jit has no gyroscopic term (a compiled step is not given the rotors'
speed), so only there is it the same law as bsc (ITSE equal to 1e-12, tested) and the
comparison one of the same work. ``--scenario nominal`` flies the paper's own (bsc_jit then
a law a few per cent off bsc's ITSE).

    python benchmarks/jit_tuning.py                  # 2 rounds, about 3 minutes
    python benchmarks/jit_tuning.py --rounds 3 --laws bsc,bsc_jit --json
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LAWS = {
    "bsc": "bsc",
    "bsc_jit": f"{ROOT / 'examples' / 'bsc_jit.py'}:BSC",
    "pd_jit": f"{ROOT / 'examples' / 'pd_jit.py'}:PD",
}
BUDGET = ["--population", "80", "--iterations", "250", "--workers", "2"]


def without_rotor_inertia(where: Path) -> Path:
    """The nominal scenario's file with Jr = 0 in [plant] and [model]."""
    text = (ROOT / "pyquad" / "data" / "scenarios" / "nominal.toml").read_text()
    text = text.replace('name = "nominal"', 'name = "nominal-jr0"', 1)
    for table in ("[plant]", "[model]"):
        assert table in text, table
        text = text.replace(table, f"{table}\nJr = 0.0", 1)
    path = where / "nominal-jr0.toml"
    path.write_text(text)
    return path


def tune_once(key: str, scenario: str, out: Path) -> tuple[float, int]:
    """Wall time (s) and RK4 steps of one tuning through the command line."""
    exe = Path(sys.executable).parent / "quadbench"
    cmd = [str(exe), "tune", "--ctrl", key, "--scenario", scenario, *BUDGET]
    t = time.perf_counter()
    subprocess.run([*cmd, "--no-progress", "--out", str(out)], check=True,
                   stdout=subprocess.DEVNULL)  # fmt: skip
    wall = time.perf_counter() - t
    (meta,) = out.glob("*/metadata.json")
    return wall, int(json.loads(meta.read_text())["rk4_steps"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--laws", default=",".join(LAWS), help="comma-separated, of " + ",".join(LAWS))
    ap.add_argument("--scenario", default="", help="default: nominal without rotor inertia")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    laws = a.laws.split(",")
    unknown = sorted(set(laws) - set(LAWS))
    if unknown or "bsc" not in laws:
        ap.error(f"--laws: unknown {unknown}" if unknown else "--laws must include bsc")
    walls: dict[str, list[float]] = {law: [] for law in laws}
    steps: dict[str, int] = {}
    with tempfile.TemporaryDirectory() as tmp:
        scenario = a.scenario or str(without_rotor_inertia(Path(tmp)))
        for r in range(a.rounds):
            for law in laws:
                wall, n = tune_once(LAWS[law], scenario, Path(tmp) / f"{law}-{r}")
                walls[law].append(wall)
                steps[law] = n
                print(f"round {r + 1}: {law} {wall:.2f} s, {n / 1e6:.1f} M RK4 steps",
                      file=sys.stderr)  # fmt: skip
    base = statistics.median(walls["bsc"])
    rows = {
        law: {
            "walls_s": walls[law],
            "median_s": statistics.median(walls[law]),
            "rk4_steps": steps[law],
            "over_bsc": statistics.median(walls[law]) / base,
            "steps_over_bsc": steps[law] / steps["bsc"],
        }
        for law in laws
    }
    if a.json:
        print(json.dumps({"scenario": a.scenario or "nominal-jr0", "laws": rows}, indent=2))
        return
    print(f"{'law':8} {'median':>8} {'RK4 steps':>10} {'time / bsc':>10} {'steps / bsc':>11}")
    for law, row in rows.items():
        print(f"{law:8} {row['median_s']:7.2f}s {row['rk4_steps'] / 1e6:9.1f}M "
              f"{row['over_bsc']:9.2f}x {row['steps_over_bsc']:10.2f}x")  # fmt: skip


if __name__ == "__main__":
    main()

"""What makes the shipped airframe hard to fly: the realistic-ramp flight with its rotor
lag and its sensors taken out, then each put back alone, each law tuned on it alone (population 40, 40
iterations: an exploration, not a league). Prints one line per (variant, law): the tuned
ITSE, the status of the tuned gains' flight, its RMSE and maximum position error (m).

    .venv/bin/python scripts/vehicle_ablation.py [--laws bsc,geo,pid]

docs/league.md ("On the vehicle as built") quotes its output.
"""

from __future__ import annotations

import argparse
import re
import tempfile
from pathlib import Path

import numpy as np

import pyquad
from pyquad.scenarios import scenario_path
from pyquad.tuning import tune


def _without(text: str, section: str) -> str:
    return re.sub(r"\n\[" + re.escape(section) + r"\][^\[]*", "\n", text)


def variants(folder: Path) -> dict[str, Path]:
    src = scenario_path("realistic-ramp").read_text()
    no_sensors = _without(_without(src, "sensors.position"), "sensors.imu")
    no_lag = "motor_time_constant = 0.0 "
    texts = {
        "rigid body only (no lag, no sensors)": no_sensors.replace("motor_time_constant = 0.05", no_lag),
        "+ rotor lag 50 ms": no_sensors,
        "+ sensors (no lag)": src.replace("motor_time_constant = 0.05", no_lag),
    }  # both together: the league's own realistic-ramp
    out = {}
    for i, (name, text) in enumerate(texts.items()):
        path = folder / f"variant{i}.toml"
        path.write_text(text)
        out[name] = path
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--laws", default="bsc,geo,pid")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for name, path in variants(Path(tmp)).items():
            for law in args.laws.split(","):
                r = tune(law, scenario=str(path), population=40, iterations=40, workers=2,
                         out_dir=Path(tmp) / "runs" / path.stem, progress=False)  # fmt: skip
                s = pyquad.simulate(law, r.best_gains, str(path))
                e = np.linalg.norm(s.errors[:, :3], axis=1)
                print(f"{name:<38} {law:<5} ITSE {r.best_itse:<12.4g} {s.status:<9} "
                      f"RMSE {np.sqrt(np.mean(e**2)):7.3f} m  max {e.max():7.3f} m", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()

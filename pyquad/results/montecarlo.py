"""Result of the Monte Carlo study: per controller, the ITSE over many disturbance seeds."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True, repr=False)
class MonteCarloRow:
    """One controller over many disturbance seeds. Statistics are over the stable runs."""

    controller: str
    seeds: tuple[int, ...]
    itse: tuple[float, ...]
    status: tuple[str, ...]
    t_end: tuple[float, ...]

    @property
    def stable_itse(self) -> np.ndarray:
        return np.array([v for v, s in zip(self.itse, self.status) if s == "ok"], dtype=float)

    @property
    def n_unstable(self) -> int:
        return sum(s != "ok" for s in self.status)

    @property
    def unstable_share(self) -> float:
        return self.n_unstable / len(self.status) if self.status else math.nan

    @property
    def mean(self) -> float:
        v = self.stable_itse
        return float(np.mean(v)) if v.size else math.nan

    @property
    def std(self) -> float:
        """Sample standard deviation (ddof = 1); NaN with fewer than two stable runs."""
        v = self.stable_itse
        return float(np.std(v, ddof=1)) if v.size > 1 else math.nan

    @property
    def worst(self) -> float:
        v = self.stable_itse
        return float(np.max(v)) if v.size else math.nan

    @property
    def worst_seed(self) -> int | None:
        ok = [(v, s) for v, s, st in zip(self.itse, self.seeds, self.status) if st == "ok"]
        return max(ok)[1] if ok else None

    @property
    def unstable_seeds(self) -> list[int]:
        return [s for s, st in zip(self.seeds, self.status) if st != "ok"]

    def summary(self) -> dict:
        return {
            "mean": self.mean,
            "std": self.std,
            "worst": self.worst,
            "worst_seed": self.worst_seed,
            "unstable_share": self.unstable_share,
            "n_runs": len(self.seeds),
            "n_unstable": self.n_unstable,
            "unstable_seeds": self.unstable_seeds,
        }

    def as_dict(self) -> dict:
        return {
            "controller": self.controller,
            "seeds": list(self.seeds),
            "itse": list(self.itse),
            "status": list(self.status),
            "t_end": list(self.t_end),
            "summary": self.summary(),
        }

    @classmethod
    def from_dict(cls, d: dict) -> MonteCarloRow:
        return cls(
            d["controller"],
            tuple(int(s) for s in d["seeds"]),
            tuple(float(v) for v in d["itse"]),
            tuple(d["status"]),
            tuple(float(v) for v in d["t_end"]),
        )

    def __repr__(self) -> str:
        return (
            f"MonteCarloRow({self.controller}, {len(self.seeds)} seeds: mean {self.mean:.4g}, "
            f"worst {self.worst:.4g}, unstable {self.n_unstable})"
        )


@dataclass(frozen=True, repr=False)
class MonteCarloResult:
    scenario: str
    duration: float
    dt: float
    rows: tuple[MonteCarloRow, ...]
    provenance: dict = field(default_factory=dict)
    max_rotor_speed: float | None = None  # rad/s; None: no actuator limit (the paper's)

    @property
    def seeds(self) -> tuple[int, ...]:
        return self.rows[0].seeds if self.rows else ()

    def row(self, controller: str) -> MonteCarloRow:
        for r in self.rows:
            if r.controller == controller:
                return r
        raise KeyError(controller)

    def as_dict(self) -> dict:
        d: dict[str, Any] = {
            "kind": "montecarlo",
            "scenario": self.scenario,
            "duration": self.duration,
            "dt": self.dt,
        }
        if self.max_rotor_speed is not None:
            # Only when set, so an unlimited study's file is the one it always was.
            d["max_rotor_speed"] = self.max_rotor_speed
        d.update(
            seeds=list(self.seeds),
            rows=[r.as_dict() for r in self.rows],
            provenance=self.provenance,
        )
        return d

    @classmethod
    def from_dict(cls, d: dict) -> MonteCarloResult:
        return cls(
            d["scenario"],
            float(d["duration"]),
            float(d["dt"]),
            tuple(MonteCarloRow.from_dict(r) for r in d["rows"]),
            d.get("provenance", {}),
            d.get("max_rotor_speed"),
        )

    def __repr__(self) -> str:
        return (
            f"MonteCarloResult({self.scenario}, {len(self.seeds)} seeds, "
            f"{len(self.rows)} controllers)"
        )

"""Result of one scenario table (Table 3 nominal, Table 4 robust): a row per controller."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..metrics import TrackingCost, verdict
from .paper import PAPER_ITSE, PAPER_TABLE, paper_verdict


@dataclass(frozen=True, repr=False)
class RunRow:
    """One controller's run in one scenario: ITSE, how it ended, what it cost."""

    controller: str
    scenario: str
    seed: int
    itse: float
    status: str
    reason: str
    t_end: float
    cost: TrackingCost
    source: str = ""

    @property
    def stable(self) -> bool:
        return self.status == "ok"

    @property
    def verdict(self) -> str:
        return verdict(self.status, self.itse, self.t_end, self.reason)

    @property
    def paper_itse(self) -> float | None:
        return PAPER_ITSE.get(self.scenario, {}).get(self.controller, math.nan)

    @property
    def paper_verdict(self) -> str:
        return paper_verdict(self.scenario, self.controller)

    def as_dict(self) -> dict:
        return {
            "controller": self.controller,
            "scenario": self.scenario,
            "seed": self.seed,
            "itse": self.itse,
            "status": self.status,
            "reason": self.reason,
            "t_end": self.t_end,
            "verdict": self.verdict,
            "paper": self.paper_verdict,
            "cost": self.cost.as_dict(),
            "source": self.source,
        }

    @classmethod
    def from_dict(cls, d: dict) -> RunRow:
        return cls(
            controller=d["controller"],
            scenario=d["scenario"],
            seed=int(d["seed"]),
            itse=float(d["itse"]),
            status=d["status"],
            reason=d["reason"],
            t_end=float(d["t_end"]),
            cost=TrackingCost.from_dict(d["cost"]),
            source=d.get("source", ""),
        )

    def __repr__(self) -> str:
        return f"RunRow({self.controller}, {self.scenario}, seed {self.seed}: {self.verdict})"


@dataclass(frozen=True, repr=False)
class ScenarioResult:
    """A table of the paper (3: nominal, 4: robust): one row per controller."""

    scenario: str
    seed: int
    duration: float
    dt: float
    rows: tuple[RunRow, ...]
    provenance: dict = field(default_factory=dict)
    runs: dict = field(default_factory=dict, compare=False)  # controller -> SimResult
    max_rotor_speed: float | None = None  # rad/s; None: no actuator limit (the paper's)

    @property
    def table_name(self) -> str:
        return PAPER_TABLE.get(self.scenario, self.scenario)

    def row(self, controller: str) -> RunRow:
        for r in self.rows:
            if r.controller == controller:
                return r
        raise KeyError(controller)

    def ranking(self) -> list[str]:
        """Controllers from best to worst: stable runs by ITSE, then unstable ones by survival."""
        stable = sorted((r for r in self.rows if r.stable), key=lambda r: r.itse)
        rest = sorted((r for r in self.rows if not r.stable), key=lambda r: -r.t_end)
        return [r.controller for r in stable + rest]

    def as_dict(self) -> dict:
        return {
            "kind": "scenario",
            "table": self.table_name,
            "scenario": self.scenario,
            "seed": self.seed,
            "duration": self.duration,
            "dt": self.dt,
            "max_rotor_speed": self.max_rotor_speed,
            "ranking": self.ranking(),
            "rows": [r.as_dict() for r in self.rows],
            "provenance": self.provenance,
        }

    @classmethod
    def from_dict(cls, d: dict) -> ScenarioResult:
        return cls(
            scenario=d["scenario"],
            seed=int(d["seed"]),
            duration=float(d["duration"]),
            dt=float(d["dt"]),
            rows=tuple(RunRow.from_dict(r) for r in d["rows"]),
            provenance=d.get("provenance", {}),
            max_rotor_speed=d.get("max_rotor_speed"),
        )

    def __repr__(self) -> str:
        body = "; ".join(f"{r.controller} {r.verdict}" for r in self.rows)
        return f"ScenarioResult({self.table_name}, {self.scenario}, seed {self.seed}: {body})"

"""What ``quadbench pareto`` returns: one controller's front of ITSE against an effort
measure, and the best ITSE every law reaches within effort budgets (docs/pareto.md)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: effort name -> (axis label, unit); the names and definitions of ``tune --max-effort``
#: (pyquad.tuning.effort.EFFORT_BOUNDS).
EFFORT_LABELS: dict[str, tuple[str, str]] = {
    "peak_tw": ("peak thrust-to-weight", "-"),
    "peak_rotor_speed": ("peak rotor speed", "rad/s"),
    "thrust_rms": ("RMS of U1 - hover thrust", "N"),
    "rotor_energy": ("rotor energy", "J"),
}

#: The budgets of the effort-budget table for peak thrust-to-weight (issue 10).
DEFAULT_TW_BUDGETS = (1.5, 2.0, 3.0, 4.0, math.inf)


@dataclass(frozen=True, repr=False)
class ParetoFront:
    """The non-dominated (ITSE, effort) points of one controller's NSGA-II run.

    ``gains`` (k x p), ``itse`` and ``effort`` (k,) are the front, sorted by effort
    (ITSE then falls along it); ``knee`` indexes the knee point (docs/pareto.md).
    ``evaluations`` counts every point flown, ``feasible`` those that stayed stable.
    """

    controller: str  # the label (a built-in name, or a Python law's name)
    scenario: str
    effort_name: str
    param_names: tuple[str, ...]
    gains: np.ndarray
    itse: np.ndarray
    effort: np.ndarray
    knee: int
    evaluations: int
    feasible: int
    generations: int
    population: int
    seed: int
    wall_time: float
    settings: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.itse)

    def __repr__(self) -> str:
        if not len(self):
            return f"ParetoFront({self.controller}, {self.scenario}, no stable point)"
        return (
            f"ParetoFront({self.controller}, {self.scenario}, {self.effort_name}, "
            f"{len(self)} points, knee itse={self.itse[self.knee]:.5g} "
            f"effort={self.effort[self.knee]:.4g}, {self.evaluations} evaluations)"
        )

    def best_itse_within(self, budget: float) -> float | None:
        """The lowest ITSE of the front with effort <= ``budget`` (None: no point fits).
        The front is that of every feasible point evaluated, so this is also the best
        evaluated point within the budget."""
        fits = self.effort <= budget
        return float(np.min(self.itse[fits])) if np.any(fits) else None

    def as_dict(self) -> dict[str, Any]:
        return {
            "kind": "pareto-front",
            "controller": self.controller,
            "scenario": self.scenario,
            "effort_name": self.effort_name,
            "param_names": list(self.param_names),
            "gains": self.gains.tolist(),
            "itse": self.itse.tolist(),
            "effort": self.effort.tolist(),
            "knee": self.knee,
            "evaluations": self.evaluations,
            "feasible": self.feasible,
            "generations": self.generations,
            "population": self.population,
            "seed": self.seed,
            "wall_time": self.wall_time,
            "settings": self.settings,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ParetoFront:
        if d.get("kind") != "pareto-front":
            raise ValueError(f"not a Pareto front (kind {d.get('kind')!r})")
        p = len(d["param_names"])
        return cls(
            controller=d["controller"],
            scenario=d["scenario"],
            effort_name=d["effort_name"],
            param_names=tuple(d["param_names"]),
            gains=np.asarray(d["gains"], dtype=float).reshape(-1, p),
            itse=np.asarray(d["itse"], dtype=float),
            effort=np.asarray(d["effort"], dtype=float),
            knee=int(d["knee"]),
            evaluations=int(d["evaluations"]),
            feasible=int(d["feasible"]),
            generations=int(d["generations"]),
            population=int(d["population"]),
            seed=int(d["seed"]),
            wall_time=float(d["wall_time"]),
            settings=dict(d.get("settings", {})),
        )


@dataclass(frozen=True, repr=False)
class FrontsResult:
    """Every controller's front on one scenario and effort, and the budgets of the table."""

    fronts: tuple[ParetoFront, ...]
    budgets: tuple[float, ...]
    notes: tuple[str, ...] = ()

    def __repr__(self) -> str:
        names = ", ".join(f.controller for f in self.fronts)
        return f"FrontsResult({self.scenario}, {self.effort_name}, [{names}])"

    @property
    def scenario(self) -> str:
        return self.fronts[0].scenario if self.fronts else "-"

    @property
    def effort_name(self) -> str:
        return self.fronts[0].effort_name if self.fronts else "peak_tw"

    def table(self) -> list[tuple[str, list[float | None]]]:
        """(controller, best ITSE within each budget) per controller."""
        return [(f.controller, [f.best_itse_within(b) for b in self.budgets]) for f in self.fronts]

    def ranking(self, budget: float) -> list[str]:
        """The controllers reaching ``budget``, best ITSE first."""
        got = [(f.best_itse_within(budget), f.controller) for f in self.fronts]
        return [c for v, c in sorted((v, c) for v, c in got if v is not None)]

    def as_dict(self) -> dict[str, Any]:
        return {
            "kind": "pareto-fronts",
            "scenario": self.scenario,
            "effort_name": self.effort_name,
            "budgets": [b if math.isfinite(b) else "inf" for b in self.budgets],
            "best_itse": {c: v for c, v in self.table()},
            "notes": list(self.notes),
            "fronts": [f.as_dict() for f in self.fronts],
        }


def parse_budgets(value: Any) -> tuple[float, ...]:
    """Effort budgets from text like "1.5,2,3,4,inf" or a sequence: numbers > 0 (inf:
    unlimited), sorted, distinct. ValueError naming what is wrong and what is allowed."""
    allowed = "comma-separated numbers > 0 (inf for unlimited), e.g. 1.5,2,3,4,inf"
    parts: Sequence[Any] = value.split(",") if isinstance(value, str) else value
    out = []
    for part in parts:
        try:
            b = math.nan if isinstance(part, bool) else float(str(part).strip())
        except ValueError:
            b = math.nan
        if not b > 0:  # NaN fails too
            raise ValueError(f"budgets: {part!r} is not allowed; allowed: {allowed}")
        out.append(b)
    if not out:
        raise ValueError(f"budgets: none given; allowed: {allowed}")
    return tuple(sorted(set(out)))

"""Tuning budgets and what ``reproduce`` returns: its tuning records and every table."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .montecarlo import MonteCarloResult
from .scenario import ScenarioResult


@dataclass(frozen=True)
class Budget:
    """Tuning budget per controller: FPA-GA population and iterations."""

    name: str
    population: int
    iterations: int

    @property
    def evaluations(self) -> int:
        return self.population * (self.iterations + 1)

    def __repr__(self) -> str:
        return f"Budget({self.name!r}, {self.population} x {self.iterations})"


#: "paper" is Table 2's; "quick" has a fifth of its evaluations: ``reproduce`` took 141 s
#: with it on two cores and came within 0.5-8 % of the paper-budget ITSE (docs/results.md).
BUDGETS: dict[str, Budget] = {
    "quick": Budget("quick", population=40, iterations=400),
    "paper": Budget("paper", population=80, iterations=1000),
}


def get_budget(
    budget: str | Budget, population: int | None = None, iterations: int | None = None
) -> Budget:
    """A named budget, optionally with its population or iterations overridden."""
    if isinstance(budget, str):
        if budget not in BUDGETS:
            raise ValueError(f"budget: unknown name {budget!r}; allowed: {', '.join(BUDGETS)}")
        budget = BUDGETS[budget]
    if population is None and iterations is None:
        return budget
    pop = budget.population if population is None else int(population)
    its = budget.iterations if iterations is None else int(iterations)
    if pop < 2 or its < 0:
        raise ValueError(f"budget: population must be >= 2 and iterations >= 0, got {pop} x {its}")
    return Budget(f"{budget.name} ({pop} x {its})", pop, its)


@dataclass(frozen=True, repr=False)
class TuneRecord:
    """What reproduce's tuning of one controller produced."""

    controller: str
    budget: Budget
    seed: int
    optimizer: str
    best_itse: float
    wall_time: float
    gains_file: str

    def as_dict(self) -> dict:
        return {
            "controller": self.controller,
            "budget": self.budget.name,
            "population": self.budget.population,
            "iterations": self.budget.iterations,
            "seed": self.seed,
            "optimizer": self.optimizer,
            "best_itse": self.best_itse,
            "wall_time": self.wall_time,
            "gains_file": self.gains_file,
        }

    def __repr__(self) -> str:
        return (
            f"TuneRecord({self.controller}, {self.budget!r}, ITSE {self.best_itse:.4g}, "
            f"{self.wall_time:.1f} s)"
        )


@dataclass(frozen=True, repr=False)
class ReproduceResult:
    out_dir: Path
    budget: Budget
    tuning: tuple[TuneRecord, ...]
    nominal: ScenarioResult
    robust: ScenarioResult
    montecarlo: MonteCarloResult
    limited: tuple[ScenarioResult, ...]  # the actuator check; empty if tuned with a limit
    shipped: tuple[ScenarioResult, ScenarioResult] | None
    report: Path
    wall_time: float
    max_rotor_speed: float | None = None  # rad/s of tuning and every table; None: no limit

    def __repr__(self) -> str:
        return (
            f"ReproduceResult({self.budget!r}, {len(self.tuning)} controllers, "
            f"{self.wall_time:.0f} s, report {self.report})"
        )

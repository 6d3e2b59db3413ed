"""The ask/tell interface every optimizer implements.

One generation: ``ask()`` returns all trial vectors at once, the caller evaluates them as one
batch (in any order, on any number of workers) and passes the costs to ``tell()``. All
randomness is drawn inside ``ask()`` from the optimizer's own ``numpy.random.Generator``, so
the result never depends on how the batch was evaluated.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


class NotResumableError(RuntimeError):
    """Raised by ``get_state`` of optimizers whose state cannot be saved without pickle."""


@dataclass(frozen=True, repr=False)
class Batch:
    """Trial vectors of one generation.

    ``x`` is (k x p). ``parent_cost`` (k,) is set when trial i only replaces a parent whose
    cost is ``parent_cost[i]`` if it is better: a threshold for early abandon. None when a
    trial has no such parent (initial population, CMA-ES, DE, random search).
    """

    x: np.ndarray
    parent_cost: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.x)

    def __repr__(self) -> str:
        return (
            f"Batch({self.x.shape[0]} x {self.x.shape[1]}, parents={self.parent_cost is not None})"
        )


class Optimizer:
    """Base class: bounds, population size and the shared bookkeeping of the best point."""

    name = "optimizer"
    resumable = True

    def __init__(self, lower: np.ndarray, upper: np.ndarray, population: int, seed: int) -> None:
        lo = np.asarray(lower, dtype=float)
        hi = np.asarray(upper, dtype=float)
        if lo.ndim != 1 or lo.shape != hi.shape or lo.size == 0:
            raise ValueError(
                f"bounds: lower and upper must be equal-length vectors, got "
                f"{lo.shape} and {hi.shape}"
            )
        if not np.all(hi > lo):
            raise ValueError("bounds: every upper bound must exceed its lower bound")
        if (
            isinstance(population, bool)
            or not isinstance(population, (int, np.integer))
            or population < 5
        ):
            raise ValueError(f"population: {population!r} is not allowed; allowed: an integer >= 5")
        self.lower, self.upper = lo, hi
        self.population = int(population)
        self.seed = int(seed)
        self.generation = 0  # batches told so far
        self.best_x = np.full(lo.size, np.nan)
        self.best_cost = np.inf

    @property
    def dim(self) -> int:
        return self.lower.size

    def settings(self) -> dict[str, Any]:
        """The optimizer's parameters (JSON-safe); a resumed run must match them."""
        return {}

    def ask(self) -> Batch | None:
        """The next generation's trials; None when the optimizer has stopped by itself."""
        raise NotImplementedError

    def tell(self, cost: np.ndarray) -> None:
        """Costs of the last ``ask()``'s trials, in order."""
        raise NotImplementedError

    def population_cost(self) -> np.ndarray:
        """Costs of the current population (after selection), for the history's median."""
        raise NotImplementedError

    def _track_best(self, x: np.ndarray, cost: np.ndarray) -> None:
        i = int(np.argmin(cost))
        if cost[i] < self.best_cost:
            self.best_cost = float(cost[i])
            self.best_x = np.array(x[i], dtype=float)

    def _check_cost(self, cost: np.ndarray, k: int) -> np.ndarray:
        c = np.asarray(cost, dtype=float)
        if c.shape != (k,):
            raise ValueError(f"tell: expected {k} costs, got shape {c.shape}")
        if np.any(np.isnan(c)):
            raise ValueError("tell: costs must not be NaN")
        return c

    # Checkpointing: JSON-safe scalars plus named arrays, never pickle.
    def get_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        raise NotResumableError(f"optimizer {self.name!r} cannot save its state")

    def set_state(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        raise NotResumableError(f"optimizer {self.name!r} cannot restore a state")


class PopulationOptimizer(Optimizer):
    """An optimizer whose whole state is one RNG and a population with its costs
    (FPA-GA, its halves, random search): the state round-trips through JSON and arrays."""

    def __init__(self, lower: np.ndarray, upper: np.ndarray, population: int, seed: int) -> None:
        super().__init__(lower, upper, population, seed)
        self.rng = np.random.default_rng(self.seed)
        self.pop: np.ndarray | None = None  # (population, dim)
        self.cost: np.ndarray | None = None  # (population,)
        self._pending: np.ndarray | None = None  # asked, not yet told

    def population_cost(self) -> np.ndarray:
        return np.empty(0) if self.cost is None else self.cost.copy()

    def get_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        if self._pending is not None:
            raise RuntimeError("get_state: a batch is being evaluated")
        meta = {"generation": self.generation, "rng": rng_state(self.rng)}
        arrays = {} if self.pop is None else {"population": self.pop, "cost": self.cost}
        return meta, arrays

    def set_state(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        self.rng = restore_rng(meta["rng"])
        self.generation = int(meta["generation"])
        if self.generation == 0:
            self.pop = self.cost = None
            return
        pop = np.asarray(arrays["population"], dtype=float)
        cost = np.asarray(arrays["cost"], dtype=float)
        if pop.shape != (self.population, self.dim) or cost.shape != (self.population,):
            raise ValueError(
                f"state: population of shape {pop.shape} and costs {cost.shape} do not match "
                f"{self.population} x {self.dim}"
            )
        self.pop, self.cost = pop.copy(), cost.copy()
        i = int(np.argmin(cost))
        self.best_x, self.best_cost = pop[i].copy(), float(cost[i])


def rng_state(rng: np.random.Generator) -> dict[str, Any]:
    """A Generator's bit-generator state as a JSON-safe dict (Python ints)."""
    return rng.bit_generator.state


def restore_rng(state: dict[str, Any]) -> np.random.Generator:
    if not isinstance(state, dict) or state.get("bit_generator") != "PCG64":
        raise ValueError("rng state: expected a PCG64 bit_generator state")
    bg = np.random.PCG64()
    bg.state = state
    return np.random.Generator(bg)

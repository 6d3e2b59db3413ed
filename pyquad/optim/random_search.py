"""Random search: uniform samples in the bounds, the same budget as the other optimizers."""

from __future__ import annotations

from typing import Any

import numpy as np

from .base import Batch, Optimizer, restore_rng, rng_state


class RandomSearch(Optimizer):
    """Each generation samples ``population`` points uniformly; the "population" whose median
    the history reports is the ``population`` best points seen so far."""

    name = "random"

    def __init__(
        self, lower: np.ndarray, upper: np.ndarray, population: int = 80, seed: int = 0
    ) -> None:
        super().__init__(lower, upper, population, seed)
        self.rng = np.random.default_rng(self.seed)
        self.pop: np.ndarray | None = None
        self.cost: np.ndarray | None = None
        self._pending: np.ndarray | None = None

    def ask(self) -> Batch:
        if self._pending is not None:
            raise RuntimeError("ask: the previous batch has not been told yet")
        u = self.rng.random((self.population, self.dim))
        self._pending = self.lower + (self.upper - self.lower) * u
        return Batch(self._pending)

    def tell(self, cost: np.ndarray) -> None:
        if self._pending is None:
            raise RuntimeError("tell: no batch was asked")
        x, c = self._pending, self._check_cost(cost, len(self._pending))
        if self.pop is not None:
            x, c = np.vstack([self.pop, x]), np.concatenate([self.cost, c])
        keep = np.argsort(c, kind="stable")[: self.population]
        self.pop, self.cost = x[keep].copy(), c[keep].copy()
        self._pending = None
        self.generation += 1
        self.best_x, self.best_cost = self.pop[0].copy(), float(self.cost[0])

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
        self.pop = np.asarray(arrays["population"], dtype=float).copy()
        self.cost = np.asarray(arrays["cost"], dtype=float).copy()
        if self.pop.shape != (self.population, self.dim) or self.cost.shape != (self.population,):
            raise ValueError("state: population shape does not match the settings")
        self.best_x, self.best_cost = self.pop[0].copy(), float(self.cost[0])

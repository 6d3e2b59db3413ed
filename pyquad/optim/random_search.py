"""Random search: uniform samples in the bounds, the same budget as the other optimizers."""

from __future__ import annotations

import numpy as np

from .base import Batch, PopulationOptimizer


class RandomSearch(PopulationOptimizer):
    """Each generation samples ``population`` points uniformly; the "population" whose median
    the history reports is the ``population`` best points seen so far."""

    name = "random"

    def __init__(
        self, lower: np.ndarray, upper: np.ndarray, population: int = 80, seed: int = 0
    ) -> None:
        super().__init__(lower, upper, population, seed)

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

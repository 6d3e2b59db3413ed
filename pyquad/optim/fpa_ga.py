"""The hybrid Flower Pollination - Genetic Algorithm (FPA-GA) of the paper's Sec. 4.

The paper gives only Table 2's numbers (population 80, 1000 iterations, switch probability
0.2, mutation 0.1, crossover 0.4); docs/tuning.md gives this reading and its sources.
One generation, for every flower i of the population (x_i, cost c_i), all drawn in ``ask``:

1. Pollination (Yang 2012, Algorithm 1): with probability ``switch_probability`` global
   pollination, x_i + gamma L (g* - x_i), L a vector of Mantegna Levy steps (lambda = 1.5),
   gamma = ``levy_scale`` = 0.01 (the scale of Yang's reference code) and
   g* the population's best; otherwise local pollination, x_i + eps (x_j - x_k), eps ~ U(0, 1),
   j != k drawn uniformly from the population.
2. Crossover: with probability ``crossover`` the trial takes each gene, with probability 1/2,
   from a mate chosen by binary tournament on the population's costs (uniform crossover).
3. Mutation: each gene with probability ``mutation`` gets Gaussian noise whose standard
   deviation is the population's spread (standard deviation) in that gene.
4. Bounds: the trial is clipped to the bounds.
5. ``tell``: greedy selection, trial i replaces x_i if its cost is <= c_i.

The GA steps use only population costs, never trial costs, so early abandon of losing trials
(threshold c_i) cannot change any decision. ``use_fpa=False`` (the "ga" baseline) starts each
trial from x_i itself and forces one mutated gene if none was drawn; ``use_ga=False`` (the
"fpa" baseline) skips steps 2 and 3.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .base import Batch, PopulationOptimizer
from .levy import levy_steps


def _probability(name: str, value: float) -> float:
    v = float(value)
    if not 0.0 <= v <= 1.0:
        raise ValueError(f"{name}: {value!r} is not allowed; allowed: 0 <= {name} <= 1")
    return v


class FpaGa(PopulationOptimizer):
    """FPA-GA in ask/tell form; the first ``ask`` is the uniform initial population."""

    name = "fpa-ga"

    def __init__(
        self,
        lower: np.ndarray,
        upper: np.ndarray,
        population: int = 80,
        seed: int = 0,
        *,
        switch_probability: float = 0.2,
        crossover: float = 0.4,
        mutation: float = 0.1,
        levy_lambda: float = 1.5,
        levy_scale: float = 0.01,
        use_fpa: bool = True,
        use_ga: bool = True,
    ) -> None:
        super().__init__(lower, upper, population, seed)
        self.switch_probability = _probability("switch_probability", switch_probability)
        self.crossover = _probability("crossover", crossover)
        self.mutation = _probability("mutation", mutation)
        if not 0.0 < float(levy_lambda) < 2.0:
            raise ValueError(
                f"levy_lambda: {levy_lambda!r} is not allowed; allowed: 0 < lambda < 2"
            )
        self.levy_lambda = float(levy_lambda)
        if not float(levy_scale) > 0.0:
            raise ValueError(f"levy_scale: {levy_scale!r} is not allowed; allowed: > 0")
        self.levy_scale = float(levy_scale)
        if not (use_fpa or use_ga):
            raise ValueError("use_fpa and use_ga: at least one half of the hybrid must be on")
        self.use_fpa, self.use_ga = bool(use_fpa), bool(use_ga)
        if not self.use_fpa:
            self.name = "ga"
        elif not self.use_ga:
            self.name = "fpa"

    def settings(self) -> dict[str, Any]:
        s: dict[str, Any] = {"use_fpa": self.use_fpa, "use_ga": self.use_ga}
        if self.use_fpa:
            s.update(
                switch_probability=self.switch_probability,
                levy_lambda=self.levy_lambda,
                levy_scale=self.levy_scale,
            )
        if self.use_ga:
            s.update(crossover=self.crossover, mutation=self.mutation)
        return s

    def ask(self) -> Batch:
        if self._pending is not None:
            raise RuntimeError("ask: the previous batch has not been told yet")
        if self.pop is None:
            x = self.lower + (self.upper - self.lower) * self.rng.random(
                (self.population, self.dim)
            )
            self._pending = x
            return Batch(x)
        x = self._trials()
        self._pending = x
        return Batch(x, parent_cost=self.cost.copy())

    def _trials(self) -> np.ndarray:
        rng, pop, cost = self.rng, self.pop, self.cost
        n, d = pop.shape
        if self.use_fpa:
            best = pop[int(np.argmin(cost))]
            is_global = rng.random(n) < self.switch_probability
            steps = self.levy_scale * levy_steps(rng, (n, d), self.levy_lambda)
            eps = rng.random(n)
            j = rng.integers(n, size=n)
            k = (j + rng.integers(1, n, size=n)) % n  # k != j
            x = np.where(
                is_global[:, None],
                pop + steps * (best - pop),
                pop + eps[:, None] * (pop[j] - pop[k]),
            )
        else:
            x = pop.copy()
        if self.use_ga:
            do_cross = rng.random(n) < self.crossover
            a, b = rng.integers(n, size=(2, n))
            mate = np.where(cost[a] <= cost[b], a, b)
            take = do_cross[:, None] & (rng.random((n, d)) < 0.5)
            x = np.where(take, pop[mate], x)
            mutate = rng.random((n, d)) < self.mutation
            if not self.use_fpa:
                # A trial equal to its parent would waste an evaluation.
                forced = rng.integers(d, size=n)
                none = ~mutate.any(axis=1)
                mutate[none, forced[none]] = True
            sigma = pop.std(axis=0)
            x = x + mutate * rng.standard_normal((n, d)) * sigma
        return np.clip(x, self.lower, self.upper)

    def tell(self, cost: np.ndarray) -> None:
        if self._pending is None:
            raise RuntimeError("tell: no batch was asked")
        x = self._pending
        c = self._check_cost(cost, len(x))
        if self.pop is None:
            self.pop, self.cost = x.copy(), c.copy()
        else:
            better = c <= self.cost
            self.pop[better] = x[better]
            self.cost[better] = c[better]
        self._pending = None
        self.generation += 1
        i = int(np.argmin(self.cost))
        self.best_x, self.best_cost = self.pop[i].copy(), float(self.cost[i])

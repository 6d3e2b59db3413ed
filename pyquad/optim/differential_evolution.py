"""Differential evolution baseline: scipy's ``differential_evolution`` turned into ask/tell.

scipy drives its own loop and has no ask/tell, so it runs in a helper thread whose ``workers``
map-like hands each whole generation (``updating="deferred"``) to ``ask`` and waits for
``tell``. ``polish=False`` and ``tol = atol = 0`` keep the budget exactly (iterations + 1)
batches of ``population``. scipy's state cannot be saved: runs cannot be resumed.
"""

from __future__ import annotations

import queue
import threading
from typing import Any

import numpy as np

from .base import Batch, Optimizer


class _Stop(Exception):
    """Ends the scipy thread when the caller closes the optimizer early."""


class DifferentialEvolution(Optimizer):
    """scipy DE (strategy best1bin, dithered mutation (0.5, 1), recombination 0.7: scipy's
    defaults) with an initial population of exactly ``population`` uniform points."""

    name = "de"
    resumable = False

    def __init__(
        self,
        lower: np.ndarray,
        upper: np.ndarray,
        population: int = 80,
        seed: int = 0,
        *,
        iterations: int = 1000,
        strategy: str = "best1bin",
        mutation: tuple[float, float] = (0.5, 1.0),
        recombination: float = 0.7,
    ) -> None:
        super().__init__(lower, upper, population, seed)
        self.iterations = int(iterations)
        self.strategy = strategy
        self.mutation = tuple(float(m) for m in mutation)
        self.recombination = float(recombination)
        self.rng = np.random.default_rng(self.seed)
        self._init = self.lower + (self.upper - self.lower) * self.rng.random(
            (self.population, self.dim)
        )
        self._scipy_seed = int(self.rng.integers(2**31 - 1))
        self._to_caller: queue.Queue = queue.Queue()
        self._to_scipy: queue.Queue = queue.Queue()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._pending: np.ndarray | None = None
        self._pop_cost: np.ndarray | None = None
        self._done = False

    def settings(self) -> dict[str, Any]:
        return {
            "strategy": self.strategy,
            "mutation": list(self.mutation),
            "recombination": self.recombination,
            "updating": "deferred",
            "polish": False,
            "tol": 0.0,
        }

    def _run(self) -> None:
        from scipy.optimize import differential_evolution

        try:
            differential_evolution(
                _unused,
                list(zip(self.lower, self.upper)),
                strategy=self.strategy,
                maxiter=self.iterations,
                init=self._init,
                tol=0.0,
                atol=0.0,
                mutation=self.mutation,
                recombination=self.recombination,
                rng=self._scipy_seed,
                polish=False,
                updating="deferred",
                workers=self._map,
            )
        except _Stop:
            return
        except BaseException as exc:  # handed to the caller's thread
            self._to_caller.put(("error", exc))
            return
        self._to_caller.put(("done", None))

    def _map(self, func, iterable) -> list:
        if self._stop.is_set():
            raise _Stop
        x = np.array(list(iterable), dtype=float)
        self._to_caller.put(("batch", x))
        while True:
            try:
                return list(self._to_scipy.get(timeout=0.05))
            except queue.Empty:
                if self._stop.is_set():
                    raise _Stop from None

    def ask(self) -> Batch | None:
        if self._pending is not None:
            raise RuntimeError("ask: the previous batch has not been told yet")
        if self._done:
            return None
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="scipy-de", daemon=True)
            self._thread.start()
        kind, payload = self._to_caller.get()
        if kind == "error":
            self._done = True
            raise RuntimeError(f"scipy differential_evolution failed: {payload}") from payload
        if kind == "done":
            self._done = True
            return None
        self._pending = payload
        return Batch(payload.copy())

    def tell(self, cost: np.ndarray) -> None:
        if self._pending is None:
            raise RuntimeError("tell: no batch was asked")
        c = self._check_cost(cost, len(self._pending))
        # Deferred updating: trial i replaces member i if better, so costs mirror scipy's.
        self._pop_cost = c.copy() if self._pop_cost is None else np.minimum(self._pop_cost, c)
        self._track_best(self._pending, c)
        self._pending = None
        self.generation += 1
        self._to_scipy.put(c)

    def population_cost(self) -> np.ndarray:
        return np.empty(0) if self._pop_cost is None else self._pop_cost.copy()

    def close(self) -> None:
        """Stop the scipy thread (safe to call more than once)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10.0)
        self._done = True


def _unused(x: np.ndarray) -> float:  # pragma: no cover - the map-like never calls it
    raise RuntimeError("evaluated outside the ask/tell loop")

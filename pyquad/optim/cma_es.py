"""CMA-ES baseline through pycma's ask/tell, with bounds, popsize = population."""

from __future__ import annotations

import io
import warnings
from contextlib import redirect_stdout
from typing import Any

import numpy as np

from .base import Batch, Optimizer


class CmaEs(Optimizer):
    """pycma on the bounds mapped to the unit cube (so one step size fits every gain).

    The first generation plays the role of other optimizers' initial population, so the
    budget is the same (iterations + 1 batches). Should pycma stop by itself (flat fitness,
    tiny steps), it restarts from a uniformly drawn point: with the same population size
    (``restart="same"``, the default of ``quadbench tune``), or, with ``restart="ipop"``,
    with the population multiplied by ``incpopsize`` at every restart (IPOP-CMA-ES, Auger
    and Hansen 2005; pycma's ``incpopsize`` option, 2 by default). ``max_evaluations``
    (None: no limit) ends the run once that many trials have been asked; the last
    generation is then cut to the trials left (they are evaluated, never told to pycma).
    pycma keeps its state in objects that only pickle can save: runs cannot be resumed.
    """

    name = "cma"
    resumable = False

    def __init__(
        self,
        lower: np.ndarray,
        upper: np.ndarray,
        population: int = 80,
        seed: int = 0,
        *,
        sigma0: float = 0.3,
        restart: str = "same",
        incpopsize: float = 2.0,
        max_evaluations: int | None = None,
    ) -> None:
        super().__init__(lower, upper, population, seed)
        if not 0.0 < float(sigma0) <= 1.0:
            raise ValueError(f"sigma0: {sigma0!r} is not allowed; allowed: 0 < sigma0 <= 1")
        if restart not in ("same", "ipop"):
            raise ValueError(f"restart: {restart!r} is not allowed; allowed: same, ipop")
        if not 1.0 <= float(incpopsize) <= 100.0:
            raise ValueError(f"incpopsize: {incpopsize!r} is not allowed; allowed: 1 to 100")
        if max_evaluations is not None and (
            isinstance(max_evaluations, bool)
            or not isinstance(max_evaluations, (int, np.integer))
            or max_evaluations < 1
        ):
            raise ValueError(
                f"max_evaluations: {max_evaluations!r} is not allowed; allowed: None or an "
                "integer >= 1"
            )
        self.sigma0 = float(sigma0)
        self.restart, self.incpopsize = restart, float(incpopsize)
        self.max_evaluations = None if max_evaluations is None else int(max_evaluations)
        self.rng = np.random.default_rng(self.seed)
        self.restarts = 0
        self.popsize = self.population  # of the current pycma run (grows under IPOP)
        self.asked = 0  # trials asked so far, over every restart
        self._es = self._start(np.full(self.dim, 0.5))
        self._pending: list | None = None
        self._tell_es = True  # False for a last generation cut to the budget
        self._last_cost: np.ndarray | None = None

    def settings(self) -> dict[str, Any]:
        if self.restart == "same" and self.max_evaluations is None:
            # What quadbench tune has always recorded: its checkpoints keep matching.
            return {"sigma0": self.sigma0, "space": "unit cube", "restart": "on pycma stop"}
        return {
            "sigma0": self.sigma0,
            "space": "unit cube",
            "restart": "on pycma stop, " + self.restart,
            "incpopsize": self.incpopsize if self.restart == "ipop" else 1.0,
            "max_evaluations": self.max_evaluations,
        }

    def _start(self, x0: np.ndarray):
        import cma

        opts = {
            "bounds": [0.0, 1.0],
            "popsize": self.popsize,
            # pycma seeds numpy's global generator from this; 0 would mean "from the clock".
            "seed": int(self.rng.integers(1, 2**31 - 1)),
            "verbose": -9,
            "verb_disp": 0,
            "verb_log": 0,
            "maxiter": np.inf,
            "maxfevals": np.inf,
        }
        with warnings.catch_warnings(), redirect_stdout(io.StringIO()):
            warnings.simplefilter("ignore")
            return cma.CMAEvolutionStrategy(list(x0), self.sigma0, opts)

    def ask(self) -> Batch | None:
        if self._pending is not None:
            raise RuntimeError("ask: the previous batch has not been told yet")
        left = None if self.max_evaluations is None else self.max_evaluations - self.asked
        if left is not None and left <= 0:
            return None
        if self._es.stop():
            self.restarts += 1
            if self.restart == "ipop":
                self.popsize = int(round(self.popsize * self.incpopsize))
            self._es = self._start(self.rng.random(self.dim))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self._pending = self._es.ask()
        self._tell_es = left is None or left >= len(self._pending)
        if not self._tell_es:
            self._pending = self._pending[:left]
        self.asked += len(self._pending)
        u = np.clip(np.array(self._pending, dtype=float), 0.0, 1.0)
        return Batch(self.lower + (self.upper - self.lower) * u)

    def tell(self, cost: np.ndarray) -> None:
        if self._pending is None:
            raise RuntimeError("tell: no batch was asked")
        c = self._check_cost(cost, len(self._pending))
        u = np.clip(np.array(self._pending, dtype=float), 0.0, 1.0)
        if self._tell_es:  # a generation cut to the budget ends the run: pycma is not told
            with warnings.catch_warnings(), redirect_stdout(io.StringIO()):
                warnings.simplefilter("ignore")
                self._es.tell(self._pending, list(c))
        self._track_best(self.lower + (self.upper - self.lower) * u, c)
        self._last_cost = c
        self._pending = None
        self.generation += 1

    def population_cost(self) -> np.ndarray:
        # CMA-ES has no surviving population; its last generation stands in for one.
        return np.empty(0) if self._last_cost is None else self._last_cost.copy()

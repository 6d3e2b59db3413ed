"""NSGA-II (pymoo) in ask/tell form, resumable exactly without pickle; non-dominated
filtering and the knee of a two-objective front.

pymoo's ``NSGA2`` runs unchanged (binary tournament on rank and crowding, SBX crossover,
polynomial mutation, duplicate elimination, rank-and-crowding survival with Deb's
constraint domination). Its randomness is owned here: before generation g is asked,
the algorithm's ``random_state`` is replaced by ``numpy.random.default_rng([seed, g])``
(PCG64 seeded from the pair), and the ask and the tell of that generation draw only from it.
What a generation depends on is therefore the population it starts from (X, F, CV and the
rank and crowding survival gave each member, in survival's order) and (seed, g) - the state
``get_state`` saves as plain arrays and ``set_state`` puts back, so a resumed run equals
the uninterrupted one bit for bit (a test).
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: The state arrays (their names in a checkpoint), in survival's order.
STATE_ARRAYS = ("X", "F", "CV", "rank", "crowding")
#: The most pairwise distances the duplicate check holds at once (64 MiB of float64).
DUPLICATE_BLOCK = 2**23


def _duplicate_elimination() -> Any:
    """pymoo's default duplicate elimination (a point within 1e-16, Euclidean, of an
    earlier point of its batch or of a given population is dropped), computed a block of
    rows at a time: the same decisions, bit for bit, with memory O(population) instead of
    pymoo's population-squared distance matrix (74.5 GiB at a population of 100,000)."""
    from pymoo.core.duplicate import DefaultDuplicateElimination
    from scipy.spatial.distance import cdist

    class BlockedDuplicateElimination(DefaultDuplicateElimination):
        def _do(self, pop: Any, other: Any, is_duplicate: np.ndarray) -> np.ndarray:
            X = np.asarray(self.func(pop), dtype=float)
            Y = X if other is None else np.asarray(self.func(other), dtype=float)
            rows = max(1, DUPLICATE_BLOCK // max(len(Y), 1))
            for a in range(0, len(X), rows):
                b = min(a + rows, len(X))
                if other is None:  # row i against the rows before it only
                    D = cdist(X[a:b], Y[:b])
                    D[np.arange(a, b)[:, None] <= np.arange(b)[None, :]] = np.inf
                else:
                    D = cdist(X[a:b], Y)
                D[np.isnan(D)] = np.inf
                is_duplicate[a:b][np.any(D <= self.epsilon, axis=1)] = True
            return is_duplicate

    return BlockedDuplicateElimination()


def _problem(lower: np.ndarray, upper: np.ndarray, n_obj: int) -> Any:
    from pymoo.core.problem import Problem

    # Bounds only: the batches are evaluated by the caller (ask/tell), never by pymoo.
    return Problem(n_var=lower.size, n_obj=n_obj, n_ieq_constr=1, xl=lower, xu=upper)


class Nsga2:
    """NSGA-II on box bounds with ``n_obj`` objectives and one constraint violation.

    ``ask()`` returns the next batch (generation 0: ``population`` uniform points, then
    ``population`` offspring per generation; duplicate elimination may return fewer).
    ``tell(F, cv)`` takes the batch's objectives (k x n_obj, minimised, finite) and
    constraint violations (k,, 0 = feasible, > 0 ranked behind every feasible point,
    smaller first).
    """

    def __init__(
        self,
        lower: np.ndarray,
        upper: np.ndarray,
        population: int,
        seed: int,
        n_obj: int = 2,
        *,
        initial: np.ndarray | None = None,
        crossover_eta: float = 15.0,
        crossover_prob: float = 0.9,
        mutation_eta: float = 20.0,
    ) -> None:
        from pymoo.algorithms.moo.nsga2 import NSGA2
        from pymoo.core.termination import NoTermination
        from pymoo.operators.crossover.sbx import SBX
        from pymoo.operators.mutation.pm import PM

        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        if self.lower.shape != self.upper.shape or not np.all(self.upper > self.lower):
            raise ValueError("bounds: lower and upper must be equal-length, upper > lower")
        if isinstance(population, bool) or not isinstance(population, (int, np.integer)):
            raise ValueError(f"population: {population!r} is not allowed; allowed: an integer")
        self.population, self.seed, self.n_obj = int(population), int(seed), int(n_obj)
        self._settings = {
            "crossover": f"SBX(eta={crossover_eta:g}, prob={crossover_prob:g})",
            "mutation": f"PM(eta={mutation_eta:g}, prob=1/n_var)",
            "selection": "binary tournament (rank, crowding; CV first)",
            "survival": "rank and crowding (cd), constraint domination",
            "eliminate_duplicates": True,
            "rng": "numpy default_rng([seed, generation]) per generation",
        }
        self.algorithm = NSGA2(
            pop_size=self.population,
            sampling=self._initial_population(initial),
            crossover=SBX(eta=crossover_eta, prob=crossover_prob),
            mutation=PM(eta=mutation_eta),
            eliminate_duplicates=_duplicate_elimination(),
        )
        self.algorithm.termination = NoTermination()  # the caller counts generations
        self.algorithm.setup(_problem(self.lower, self.upper, self.n_obj), seed=self.seed)
        self.generation = 0  # batches told so far
        self._asked: Any = None

    def _initial_population(self, initial: np.ndarray | None) -> np.ndarray:
        """Generation 0: the ``initial`` rows (clipped to the bounds; at most a population)
        and uniform points from ``default_rng([seed, 0, 1])`` for the rest."""
        p = self.lower.size
        given = np.empty((0, p)) if initial is None else np.asarray(initial, dtype=float)
        if given.ndim != 2 or given.shape[1] != p or not np.all(np.isfinite(given)):
            raise ValueError(f"initial: expected finite rows of {p} values, got {given.shape}")
        given = np.clip(given[: self.population], self.lower, self.upper)
        self._settings["initial_points"] = len(given)
        rng = np.random.default_rng([self.seed, 0, 1])
        u = rng.random((self.population - len(given), p))
        return np.vstack([given, self.lower + u * (self.upper - self.lower)])

    def settings(self) -> dict[str, Any]:
        """The operators and their parameters (JSON-safe)."""
        return dict(self._settings)

    def _rng(self, generation: int) -> np.random.Generator:
        return np.random.default_rng([self.seed, generation])

    def ask(self) -> np.ndarray:
        """The next batch of points (k x n_var), all drawn from this generation's RNG."""
        if self._asked is not None:
            raise RuntimeError("ask: the previous batch has not been told")
        self.algorithm.random_state = self._rng(self.generation)
        pop = self.algorithm.ask()
        if pop is None or len(pop) == 0:
            raise RuntimeError("NSGA-II produced no new point (the population has collapsed)")
        self._asked = pop
        return np.array(pop.get("X"), dtype=float)

    def tell(self, F: np.ndarray, cv: np.ndarray) -> None:
        """The asked batch's objectives and constraint violations."""
        pop = self._asked
        F = np.asarray(F, dtype=float)
        cv = np.asarray(cv, dtype=float)
        if pop is None:
            raise RuntimeError("tell: nothing was asked")
        if F.shape != (len(pop), self.n_obj) or cv.shape != (len(pop),):
            raise ValueError(
                f"tell: expected F of shape {(len(pop), self.n_obj)} and cv of {(len(pop),)}, "
                f"got {F.shape} and {cv.shape}"
            )
        if not (np.all(np.isfinite(F)) and np.all(np.isfinite(cv)) and np.all(cv >= 0)):
            raise ValueError("tell: objectives must be finite and violations finite and >= 0")
        pop.set("F", F, "G", cv[:, None])
        self.algorithm.tell(infills=pop)
        self._asked = None
        self.generation += 1

    def population_arrays(self) -> dict[str, np.ndarray]:
        """The current population: X, F, CV, rank and crowding, in survival's order."""
        pop = self.algorithm.pop
        X, F, G, rank, crowding = pop.get("X", "F", "G", "rank", "crowding")
        return {
            "X": np.array(X, dtype=float),
            "F": np.array(F, dtype=float),
            "CV": np.array(G, dtype=float).reshape(-1),
            "rank": np.array(rank, dtype=float).reshape(-1),
            "crowding": np.array(crowding, dtype=float).reshape(-1),
        }

    def get_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """(JSON-safe meta, arrays): all a resume needs, after a completed generation."""
        if self._asked is not None:
            raise RuntimeError("get_state: a batch is asked and not told")
        arrays = self.population_arrays() if self.generation > 0 else {}
        return {"generation": self.generation}, arrays

    def set_state(self, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        """Continue from ``get_state``'s output (checked: shapes, bounds, finite)."""
        from pymoo.core.population import Population

        g = meta.get("generation")
        if isinstance(g, bool) or not isinstance(g, int) or g < 0:
            raise ValueError(f"generation: {g!r} is not allowed; allowed: an integer >= 0")
        self.generation, self._asked = g, None
        if g == 0:
            return
        x, f = np.asarray(arrays["X"], float), np.asarray(arrays["F"], float)
        cv, rank = np.asarray(arrays["CV"], float), np.asarray(arrays["rank"], float)
        crowding = np.asarray(arrays["crowding"], float)
        n = len(x)
        if not (1 <= n <= self.population and x.shape == (n, self.lower.size)):
            raise ValueError(f"X: shape {x.shape} is not allowed for this run")
        if f.shape != (n, self.n_obj) or any(a.shape != (n,) for a in (cv, rank, crowding)):
            raise ValueError("F, CV, rank, crowding: shapes do not match X")
        if not (np.all(x >= self.lower) and np.all(x <= self.upper)):
            raise ValueError("X: a point lies outside the bounds")
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(cv)) and np.all(cv >= 0)):
            raise ValueError("F, CV: not finite, or a negative violation")
        pop = Population.new(X=x, F=f, G=cv[:, None])
        for ind, r, c in zip(pop, rank, crowding):
            if np.isfinite(r):  # survival ranks feasible members only, as it left them
                ind.set("rank", int(r))
                ind.set("crowding", float(c))
        a = self.algorithm
        a._initialize()
        a.pop, a.is_initialized, a.n_iter = pop, True, g + 1
        a._set_optimum()


def nondominated(F: np.ndarray) -> np.ndarray:
    """Indices of the rows of ``F`` (minimised) that no other row dominates, one per
    distinct objective vector (the first), in input order. Rows with a non-finite value
    are never kept."""
    F = np.asarray(F, dtype=float)
    ok = np.flatnonzero(np.all(np.isfinite(F), axis=1))
    if len(ok) == 0:
        return ok
    _, first = np.unique(F[ok], axis=0, return_index=True)
    cand = ok[np.sort(first)]
    G = F[cand]
    if G.shape[1] == 2:
        # Sorted by f1 then f2, a point is undominated iff its f2 is below every earlier
        # one's (the vectors are distinct, so an equal f2 after it has a larger f1).
        order = np.lexsort((G[:, 1], G[:, 0]))
        f2 = G[order, 1]
        prev = np.concatenate([[np.inf], np.minimum.accumulate(f2)[:-1]])
        return np.sort(cand[order[f2 < prev]])
    keep = [
        cand[i]
        for i, f in enumerate(G)
        if not np.any(np.all(G <= f, axis=1) & np.any(G < f, axis=1))
    ]
    return np.asarray(keep, dtype=int)


def knee_index(F: np.ndarray) -> int:
    """The knee of a two-objective front ``F`` (k x 2, mutually non-dominated): each
    objective scaled to [0, 1] over the front, the point farthest from the straight line
    through the two extremes, on the side of the ideal point. A front of one or two points,
    or one with no point on that side, gives the point of the lowest first objective."""
    F = np.asarray(F, dtype=float)
    best0 = int(np.argmin(F[:, 0]))
    if len(F) <= 2:
        return best0
    span = F.max(axis=0) - F.min(axis=0)
    Z = (F - F.min(axis=0)) / np.where(span > 0, span, 1.0)
    a, b = Z[best0], Z[int(np.argmin(F[:, 1]))]
    d = b - a
    norm = np.hypot(d[0], d[1])
    if norm == 0:
        return best0
    # Signed distance from the line a -> b, positive on the ideal point's (the origin's) side.
    cross = (Z[:, 1] - a[1]) * d[0] - (Z[:, 0] - a[0]) * d[1]
    origin = (0.0 - a[1]) * d[0] - (0.0 - a[0]) * d[1]
    dist = cross / norm * (1.0 if origin >= 0 else -1.0)
    i = int(np.argmax(dist))
    return i if dist[i] > 1e-9 else best0  # a straight front has no knee

"""The optimizer study's statistics and result type (docs/optimizers.md).

A study's runs come in as ``StudyRun`` (final cost and best-so-far trace); ``analyse``
turns them into an ``OptStudyResult``: per controller the targets, each optimizer's
summary, the convergence band, the runtime distribution and the pairwise tests. Nothing
here plots or writes.

- Targets (COCO style, relative to the best cost any run of the controller found, f*):
  ``f* (1 + delta)`` for ``delta`` in ``ECDF_DELTAS`` (21 values, 10 down to 1e-3, log-spaced).
- Runtime: the evaluations a run needed until its best cost was <= a target (None if never).
  The runtime distribution of an optimizer is the empirical CDF, over all its (run, target)
  pairs, of those evaluations (COCO's aggregation over targets; pairs never reached stay
  below 1).
- Pairwise: two-sided Mann-Whitney U of the final costs (``scipy.stats.mannwhitneyu``), the
  p-values of all pairs of a controller corrected by Holm's step-down method, and the
  Vargha-Delaney A12 = P(cost_A < cost_B) + P(cost_A = cost_B) / 2: above 0.5, A tends to find
  lower costs. A is better than B at level 5 % when its Holm-corrected p < 0.05 and A12 > 0.5.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: the relative target precisions of the runtime distributions: 10^1 ... 10^-3, 5 a decade
ECDF_DELTAS: tuple[float, ...] = tuple(float(10.0 ** (1 - k / 5)) for k in range(21))
#: those the summary table reports
TABLE_DELTAS: tuple[float, ...] = (1.0, 0.1, 0.01, 0.001)
ALPHA = 0.05


@dataclass(frozen=True)
class StudyRun:
    controller: str
    optimizer: str
    seed: int
    final: float  # the best cost the run found
    evaluations: int  # spent
    trace_evals: tuple[int, ...]  # cumulative evaluations after each generation
    trace_best: tuple[float, ...]  # best cost so far after each generation


def holm(pvalues: Sequence[float]) -> np.ndarray:
    """Holm's step-down adjusted p-values: sort ascending, p_(i) x (m - i + 1) (i from 1),
    made non-decreasing, capped at 1; returned in the input's order."""
    p = np.asarray(pvalues, dtype=float)
    if p.ndim != 1 or np.any(np.isnan(p)) or np.any((p < 0) | (p > 1)):
        raise ValueError(f"holm: p-values must be numbers in [0, 1], got {pvalues!r}")
    m = p.size
    order = np.argsort(p, kind="stable")
    adj = np.minimum(1.0, np.maximum.accumulate(p[order] * (m - np.arange(m))))
    out = np.empty(m)
    out[order] = adj
    return out


def a12(x: Sequence[float], y: Sequence[float]) -> float:
    """Vargha-Delaney A12 for minimisation: P(X < Y) + P(X = Y) / 2 over all pairs."""
    a, b = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if a.size == 0 or b.size == 0:
        raise ValueError("a12: both samples must be non-empty")
    less = (a[:, None] < b[None, :]).sum()
    ties = (a[:, None] == b[None, :]).sum()
    return float((less + 0.5 * ties) / (a.size * b.size))


def mann_whitney(x: Sequence[float], y: Sequence[float]) -> tuple[float, float]:
    """U of ``x`` (the number of pairs with x > y, ties counting 1/2) and the two-sided p."""
    from scipy.stats import mannwhitneyu

    if len(x) == 0 or len(y) == 0:
        raise ValueError("mann_whitney: both samples must be non-empty")
    r = mannwhitneyu(np.asarray(x, float), np.asarray(y, float), alternative="two-sided")
    return float(r.statistic), float(r.pvalue)


def evals_to_target(evals: Sequence[int], best: Sequence[float], target: float) -> int | None:
    """The evaluations after which the best-so-far first reached ``target`` (None: never)."""
    b = np.asarray(best, dtype=float)
    hit = np.nonzero(b <= target)[0]
    return None if hit.size == 0 else int(evals[int(hit[0])])


def best_at(evals: Sequence[int], best: Sequence[float], grid: np.ndarray) -> np.ndarray:
    """The best-so-far after ``grid`` evaluations (a step function; NaN before the first)."""
    e = np.asarray(evals, dtype=float)
    idx = np.searchsorted(e, grid, side="right") - 1
    out = np.asarray(best, dtype=float)[np.maximum(idx, 0)]
    return np.where(idx >= 0, out, np.nan)


def ecdf(runtimes: Sequence[int | None], grid: np.ndarray) -> np.ndarray:
    """The fraction of ``runtimes`` (None: never) that are <= each grid value."""
    r = np.array([np.inf if v is None else v for v in runtimes], dtype=float)
    if r.size == 0:
        return np.zeros(len(grid))
    return (r[None, :] <= np.asarray(grid, float)[:, None]).mean(axis=1)


@dataclass(frozen=True)
class OptimizerSummary:
    optimizer: str
    runs: int
    median: float
    q25: float
    q75: float
    best: float
    worst: float
    success: tuple[float, ...]  # share of runs reaching each TABLE_DELTAS target
    median_evals: tuple[float | None, ...]  # median runtime of the runs that reached it

    @property
    def iqr(self) -> float:
        return self.q75 - self.q25


@dataclass(frozen=True)
class Comparison:
    a: str
    b: str
    u: float
    p: float
    p_holm: float
    a12: float

    @property
    def verdict(self) -> str:
        if self.p_holm < ALPHA and self.a12 > 0.5:
            return f"{self.a} better"
        if self.p_holm < ALPHA and self.a12 < 0.5:
            return f"{self.b} better"
        return "no significant difference"


@dataclass(frozen=True)
class ControllerStudy:
    controller: str
    best_cost: float  # f*: the best cost any run found
    optimizers: tuple[str, ...]
    summaries: tuple[OptimizerSummary, ...]
    comparisons: tuple[Comparison, ...]
    grid: np.ndarray  # evaluations
    convergence: dict[str, np.ndarray]  # optimizer -> (3 x grid): q25, median, q75
    runtime: dict[str, np.ndarray]  # optimizer -> ECDF over grid, aggregated over targets
    finals: dict[str, np.ndarray]  # optimizer -> final costs, by seed


@dataclass(frozen=True)
class OptStudyResult:
    definition: dict[str, Any]
    controllers: tuple[ControllerStudy, ...]
    provenance: dict[str, Any] = field(default_factory=dict)


def _summary(opt: str, runs: list[StudyRun], fstar: float) -> OptimizerSummary:
    f = np.array([r.final for r in runs])
    success, med = [], []
    for d in TABLE_DELTAS:
        t = [evals_to_target(r.trace_evals, r.trace_best, fstar * (1 + d)) for r in runs]
        hit = [v for v in t if v is not None]
        success.append(len(hit) / len(runs))
        med.append(float(np.median(hit)) if hit else None)
    q25, q50, q75 = np.percentile(f, [25, 50, 75])
    return OptimizerSummary(
        opt, len(runs), float(q50), float(q25), float(q75), float(f.min()), float(f.max()),
        tuple(success), tuple(med),
    )  # fmt: skip


def _comparisons(opts: tuple[str, ...], finals: dict[str, np.ndarray]) -> tuple[Comparison, ...]:
    pairs = [(a, b) for i, a in enumerate(opts) for b in opts[i + 1 :]]
    if not pairs:
        return ()
    tests = [mann_whitney(finals[a], finals[b]) for a, b in pairs]
    adjusted = holm([p for _, p in tests])
    return tuple(
        Comparison(a, b, u, p, float(ph), a12(finals[a], finals[b]))
        for (a, b), (u, p), ph in zip(pairs, tests, adjusted)
    )


def analyse_controller(controller: str, runs: Sequence[StudyRun]) -> ControllerStudy:
    mine = [r for r in runs if r.controller == controller]
    if not mine:
        raise ValueError(f"analyse: no run of controller {controller!r}")
    opts = tuple(dict.fromkeys(r.optimizer for r in mine))
    by_opt = {o: sorted((r for r in mine if r.optimizer == o), key=lambda r: r.seed) for o in opts}
    fstar = min(r.final for r in mine)
    top = max(r.evaluations for r in mine)
    first = min(r.trace_evals[0] for r in mine)
    grid = np.unique(np.concatenate([np.geomspace(first, top, 200).round(), [first, top]]))
    conv, rt = {}, {}
    for o, rs in by_opt.items():
        curves = np.array([best_at(r.trace_evals, r.trace_best, grid) for r in rs])
        conv[o] = np.nanpercentile(curves, [25, 50, 75], axis=0)
        times = [
            evals_to_target(r.trace_evals, r.trace_best, fstar * (1 + d))
            for r in rs
            for d in ECDF_DELTAS
        ]
        rt[o] = ecdf(times, grid)
    finals = {o: np.array([r.final for r in rs]) for o, rs in by_opt.items()}
    return ControllerStudy(
        controller, fstar, opts, tuple(_summary(o, by_opt[o], fstar) for o in opts),
        _comparisons(opts, finals), grid, conv, rt, finals,
    )  # fmt: skip


def analyse(
    runs: Sequence[StudyRun], definition: dict[str, Any], provenance: dict[str, Any]
) -> OptStudyResult:
    """Every controller's statistics, in the order the runs name them."""
    controllers = tuple(dict.fromkeys(r.controller for r in runs))
    return OptStudyResult(
        dict(definition), tuple(analyse_controller(c, runs) for c in controllers), provenance
    )

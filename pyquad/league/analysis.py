"""The leaderboard of a league database: scores, intervals and pairwise tests
(docs/league.md, "The score" and "The report"). Nothing here plots or writes.

Per flight: the ranking figure ``rank`` (RMSE by default, m), a failed flight counted as the
protocol's ``failure_error`` (a flight that did not fail has max error <= failure_error, so
its RMSE is below it too: a failure is never better than any flight that did not fail).

Per (law, tuner seed), over its test flights: the score (the mean of those figures), the
failure rate, the mean RMSE and max error of the flights that did not fail, the CVaR at
``cvar_alpha`` of the RMSE (the mean of the worst alpha share, failures as failure_error),
the mean peak T/W, saturation and tilt time, rotor energy, and the law's compute time.

Per law, over its tuner seeds: the score's median and its bootstrap 95 % interval (percentile,
``BOOTSTRAP`` resamples, a fixed seed), and every per-seed figure's median. Laws are ranked
by median score. Pairs: two-sided Mann-Whitney U of the per-seed scores with Holm's
correction over all pairs and Vargha-Delaney A12 (P(score_A < score_B)); two laws the tests
cannot separate at 5 % are tied. The ranking under the other score (failure rate first,
then the mean RMSE of the flights that did not fail) is given with Kendall's tau against it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..results.optstudy import ALPHA, a12, holm, mann_whitney
from .store import FlightRow, Tuning

BOOTSTRAP = 10_000
BOOTSTRAP_SEED = 20261217


@dataclass(frozen=True)
class SeedScore:
    """One tuning's figures over its test flights."""

    law: str
    tuner_seed: int
    score: float
    failure_rate: float
    rmse: float  # mean over the flights that did not fail (NaN if all failed)
    max_error: float
    cvar: float
    itse: float  # mean ITSE of the flights that did not fail
    peak_tw: float
    saturation_time: float
    tilt_time: float
    rotor_energy: float
    step_us: float
    train_cost: float
    lexicographic: tuple[float, float]  # (failure rate, rmse) - the other score
    flights: int


@dataclass(frozen=True)
class LawSummary:
    law: str
    seeds: int
    score: float  # median over tuner seeds
    score_low: float  # bootstrap 95 % interval of the median
    score_high: float
    failure_rate: float  # medians over tuner seeds from here on
    rmse: float
    max_error: float
    cvar: float
    peak_tw: float
    saturation_time: float
    tilt_time: float
    rotor_energy: float
    step_us: float
    train_cost: float
    train_test_gap: float  # median of (held-out ITSE on the training scenarios / train ITSE)
    rank: int = 0  # 1 = best median score
    tied_with: tuple[str, ...] = ()  # laws the pairwise tests cannot separate from this one
    median_seed: int = 0  # the tuner seed whose score is the median one (its gains ship)


@dataclass(frozen=True)
class Pair:
    a: str
    b: str
    u: float
    p: float
    p_holm: float
    a12: float  # P(score_a < score_b): above 0.5, a scores better

    @property
    def separated(self) -> bool:
        return self.p_holm < ALPHA


@dataclass(frozen=True)
class Cell:
    """One law on one test condition: medians over tuner seeds."""

    law: str
    test: str
    score: float
    failure_rate: float
    rmse: float


@dataclass(frozen=True)
class LeagueResult:
    definition: dict[str, Any]
    laws: tuple[LawSummary, ...]  # in rank order
    seeds: tuple[SeedScore, ...]
    pairs: tuple[Pair, ...]
    cells: tuple[Cell, ...]
    tests: tuple[str, ...]
    winners: dict[str, str]  # test -> the law of the best median score there (none: all failed)
    kendall_tau: float  # between the ranking by score and the lexicographic one
    lexicographic_order: tuple[str, ...]
    gains: dict[tuple[str, int], tuple[float, ...]] = field(default_factory=dict)
    hardest_test: str = ""  # the condition with the highest median failure rate / score


def _mean(x: Sequence[float]) -> float:
    a = np.asarray([v for v in x if not math.isnan(v)], dtype=float)
    return float(a.mean()) if a.size else math.nan


def _median(x: Sequence[float]) -> float:
    a = np.asarray([v for v in x if not math.isnan(v)], dtype=float)
    return float(np.median(a)) if a.size else math.nan


def failure_value(rank: str, failure_error: float) -> float:
    """What a failed flight counts as: ``failure_error`` (m) for rmse and max_error; for itse
    the engine's bound on the ITSE of any 20 s run that does not diverge."""
    if rank == "itse":
        from ..engine import stable_itse_bound

        return stable_itse_bound(20.0)
    return failure_error


def flight_value(f: FlightRow, rank: str, failure_error: float) -> float:
    """The ranking figure of one flight: its ``rank`` metric, ``failure_value`` if it failed."""
    return failure_value(rank, failure_error) if f.failed else float(getattr(f, rank))


def cvar(values: Sequence[float], alpha: float) -> float:
    """Mean of the worst (largest) ceil(alpha n) values."""
    a = np.sort(np.asarray(values, dtype=float))[::-1]
    if a.size == 0:
        return math.nan
    k = max(1, int(math.ceil(alpha * a.size)))
    return float(a[:k].mean())


def bootstrap_median(x: Sequence[float], n: int = BOOTSTRAP, seed: int = BOOTSTRAP_SEED):
    """Percentile bootstrap 95 % interval of the median of ``x``."""
    a = np.asarray(x, dtype=float)
    if a.size == 0:
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    meds = np.median(a[rng.integers(0, a.size, size=(n, a.size))], axis=1)
    return float(np.quantile(meds, 0.025)), float(np.quantile(meds, 0.975))


def seed_score(t: Tuning, rows: Sequence[FlightRow], d: dict[str, Any]) -> SeedScore:
    rank, cap, alpha = d["rank"], d["failure_error"], d["cvar_alpha"]
    values = [flight_value(f, rank, cap) for f in rows]
    ok = [f for f in rows if not f.failed]
    rmse_capped = [cap if f.failed else f.rmse for f in rows]
    fail = float(np.mean([f.failed for f in rows])) if rows else math.nan
    rmse = _mean([f.rmse for f in ok])
    return SeedScore(
        law=t.law, tuner_seed=t.tuner_seed, score=_mean(values), failure_rate=fail, rmse=rmse,
        max_error=_mean([f.max_error for f in ok]), cvar=cvar(rmse_capped, alpha),
        itse=_mean([f.itse for f in ok]), peak_tw=_mean([f.peak_tw for f in rows]),
        saturation_time=_mean([f.saturation_time for f in rows]),
        tilt_time=_mean([f.tilt_time for f in rows]),
        rotor_energy=_mean([f.rotor_energy for f in ok]), step_us=t.step_us,
        train_cost=t.train_cost,
        lexicographic=(fail, rmse if not math.isnan(rmse) else math.inf), flights=len(rows),
    )  # fmt: skip


def _gap(t: Tuning, rows: Sequence[FlightRow], train_tests: set[str]) -> float:
    held = [f.itse for f in rows if f.test in train_tests and not f.failed]
    if not held or not t.train_cost > 0 or not math.isfinite(t.train_cost):
        return math.nan
    return float(np.mean(held)) / t.train_cost


def analyse(
    definition: dict[str, Any],
    tunings: Sequence[Tuning],
    flights: Sequence[FlightRow],
    tests: dict[str, tuple[str, bool]],
    tests_wanted: Sequence[str] | None = None,
) -> LeagueResult:
    """The leaderboard of the recorded tunings, each judged on its flights of the tests
    ``tests_wanted`` (default: every test recorded). A tuning without all of those flights
    is left out (a league still running)."""
    names = tuple(tests_wanted) if tests_wanted is not None else tuple(tests)
    by_key: dict[tuple[str, int], list[FlightRow]] = {}
    for f in flights:
        if f.test in names:
            by_key.setdefault((f.law, f.tuner_seed), []).append(f)
    want = {n for n in names}
    training = {s["scenario"] for s in definition["training"]}
    train_tests = {n for n, (scenario, _) in tests.items() if scenario in training}
    seeds, per_law = [], {}
    gaps: dict[str, list[float]] = {}
    for t in tunings:
        rows = by_key.get((t.law, t.tuner_seed), [])
        if {f.test for f in rows} != want:
            continue
        s = seed_score(t, rows, definition)
        seeds.append(s)
        per_law.setdefault(t.law, []).append(s)
        gaps.setdefault(t.law, []).append(_gap(t, rows, train_tests))
    summaries = []
    for law, ss in per_law.items():
        scores = [s.score for s in ss]
        lo, hi = bootstrap_median(scores)
        med = _median(scores)
        median_seed = min(ss, key=lambda s: (abs(s.score - med), s.tuner_seed)).tuner_seed
        summaries.append(
            LawSummary(
                law=law,
                seeds=len(ss),
                score=med,
                score_low=lo,
                score_high=hi,
                failure_rate=_median([s.failure_rate for s in ss]),
                rmse=_median([s.rmse for s in ss]),
                max_error=_median([s.max_error for s in ss]),
                cvar=_median([s.cvar for s in ss]),
                peak_tw=_median([s.peak_tw for s in ss]),
                saturation_time=_median([s.saturation_time for s in ss]),
                tilt_time=_median([s.tilt_time for s in ss]),
                rotor_energy=_median([s.rotor_energy for s in ss]),
                step_us=_median([s.step_us for s in ss]),
                train_cost=_median([s.train_cost for s in ss]),
                train_test_gap=_median(gaps[law]),
                median_seed=median_seed,
            )  # fmt: skip
        )
    summaries.sort(key=lambda s: (math.inf if math.isnan(s.score) else s.score, s.law))
    pairs = _pairs(summaries, per_law)
    laws = _ranked(summaries, pairs)
    lex = sorted(
        per_law, key=lambda law: tuple(np.median([s.lexicographic for s in per_law[law]], axis=0))
    )
    tau = _kendall([s.law for s in laws], lex)
    cells = _cells(per_law, by_key, names, definition)
    winners = {}
    for test in names:  # no winner where every law failed every flight
        here = [
            c for c in cells if c.test == test and c.failure_rate < 1 and not math.isnan(c.score)
        ]
        if here:
            winners[test] = min(here, key=lambda c: (c.score, c.law)).law
    hardest = max(
        names,
        key=lambda n: _median([c.score for c in cells if c.test == n]) if cells else 0.0,
        default="",
    )
    return LeagueResult(
        definition=definition, laws=tuple(laws), seeds=tuple(seeds), pairs=tuple(pairs),
        cells=tuple(cells), tests=names, winners=winners, kendall_tau=tau,
        lexicographic_order=tuple(lex),
        gains={(t.law, t.tuner_seed): t.gains for t in tunings}, hardest_test=hardest,
    )  # fmt: skip


def _pairs(summaries: Sequence[LawSummary], per_law: dict) -> list[Pair]:
    laws = [s.law for s in summaries]
    raw = []
    for i, a in enumerate(laws):
        for b in laws[i + 1 :]:
            x = [s.score for s in per_law[a]]
            y = [s.score for s in per_law[b]]
            if len(x) < 2 or len(y) < 2 or np.allclose(x + y, x[0]):
                u, p = math.nan, 1.0
            else:
                u, p = mann_whitney(x, y)
            raw.append((a, b, u, p, a12(x, y)))
    adj = holm([r[3] for r in raw]) if raw else []
    return [Pair(a, b, u, p, float(h), e) for (a, b, u, p, e), h in zip(raw, adj)]


def _ranked(summaries: Sequence[LawSummary], pairs: Sequence[Pair]) -> list[LawSummary]:
    from dataclasses import replace

    out = []
    for i, s in enumerate(summaries):
        tied = tuple(
            (p.b if p.a == s.law else p.a) for p in pairs if s.law in (p.a, p.b) and not p.separated
        )
        out.append(replace(s, rank=i + 1, tied_with=tied))
    return out


def _kendall(a: Sequence[str], b: Sequence[str]) -> float:
    """Kendall's tau between two orders of the same laws (1: identical)."""
    n = len(a)
    if n < 2:
        return math.nan
    pos = {law: i for i, law in enumerate(b)}
    conc = disc = 0
    for i in range(n):
        for j in range(i + 1, n):
            if pos[a[i]] < pos[a[j]]:
                conc += 1
            else:
                disc += 1
    return (conc - disc) / (n * (n - 1) / 2)


def _cells(per_law, by_key, names, d) -> list[Cell]:
    cells = []
    for law, ss in per_law.items():
        for test in names:
            scores, fails, rmses = [], [], []
            for s in ss:
                rows = [f for f in by_key[(law, s.tuner_seed)] if f.test == test]
                scores.append(_mean([flight_value(f, d["rank"], d["failure_error"]) for f in rows]))
                fails.append(_mean([float(f.failed) for f in rows]))
                rmses.append(_mean([f.rmse for f in rows if not f.failed]))
            cells.append(Cell(law, test, _median(scores), _median(fails), _median(rmses)))
    return cells

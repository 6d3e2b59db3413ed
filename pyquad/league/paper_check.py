"""How often the paper's Table 3 ranking and Table 4 verdicts come out over tuner seeds
(docs/league.md, "The paper's protocol").

For the league of the ``paper`` protocol (its tests "Table 3: nominal" and "Table 4:
robust"), per tuner seed: the nominal ITSE of each of the paper's five laws (a diverged
flight ranks behind any ITSE) and each law's robust verdict (unstable when at least half of
the disturbance seeds diverge, as ``quadbench readings`` judges), compared with the paper's
(``readings_agreement.agreement``).

Over the seeds:
- per law, the share of seeds whose verdict is the paper's;
- per pair of Table 3, the share of seeds ordering it as the paper does. The pair counts as
  reproduced only when the two laws' nominal-ITSE distributions over the seeds separate:
  two-sided Mann-Whitney U, Holm-corrected over the 10 pairs, p < 0.05, in the paper's
  direction;
- the chance distribution of the number of pairs agreeing: the exact share of orders of
  the five laws that agree on at least that many pairs, over all 120 orders, and over the
  24 that put PID last (the paper's PID is last, and so is ours nearly always).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..results.optstudy import ALPHA, holm, mann_whitney
from ..studies.readings_agreement import (
    DIVERGED_RANK,
    UNSTABLE,
    agreement,
    majority_verdict,
    paper_nominal,
    paper_verdicts,
)
from .store import FlightRow

NOMINAL_TEST = "Table 3: nominal"
ROBUST_TEST = "Table 4: robust"


@dataclass(frozen=True)
class SeedAgreement:
    tuner_seed: int
    pairs: int  # of 10
    verdicts: int  # of 5
    nominal: dict[str, float]
    verdict: dict[str, str]


@dataclass(frozen=True)
class PairCheck:
    a: str  # the paper ranks a ahead of b (lower ITSE)
    b: str
    share: float  # of tuner seeds ordering the pair as the paper does
    p_holm: float
    reproduced: bool  # separated (Holm p < 0.05) in the paper's direction


@dataclass(frozen=True)
class PaperCheck:
    seeds: tuple[SeedAgreement, ...]
    verdict_share: dict[str, float]  # law -> share of seeds with the paper's verdict
    unstable_share: dict[str, float]  # law -> share of seeds judged unstable
    pairs: tuple[PairCheck, ...]
    pairs_reproduced: int
    median_pairs: float
    chance_all: float  # P(pairs >= median_pairs) over the 120 orders
    chance_pid_last: float  # the same over the 24 orders with PID last
    paper_verdict: dict[str, str]  # Table 4: law -> the paper's verdict


def chance_of_pairs(at_least: float, *, pid_last: bool) -> float:
    """The share of orders of the paper's five laws agreeing with Table 3 on at least
    ``at_least`` of its 10 pairs (all 120 orders, or the 24 with PID last)."""
    paper = paper_nominal()
    laws = sorted(paper, key=paper.get)
    orders = list(itertools.permutations(laws))
    if pid_last:
        orders = [o for o in orders if o[-1] == "pid"]
    hits = 0
    for order in orders:
        pos = {c: i for i, c in enumerate(order)}
        agree = sum(1 for a, b in itertools.combinations(laws, 2) if pos[a] < pos[b])
        hits += agree >= at_least
    return hits / len(orders)


def check_paper(flights: Sequence[FlightRow], tuner_seeds: Sequence[int]) -> PaperCheck:
    """The paper's Tables 3 and 4 against every tuner seed of a ``paper`` league whose five
    paper laws have all their flights; ValueError if none has."""
    paper = paper_nominal()
    laws = sorted(paper, key=paper.get)
    rows: dict[tuple[str, int], list[FlightRow]] = {}
    for f in flights:
        rows.setdefault((f.law, f.tuner_seed), []).append(f)
    seeds = []
    for k in tuner_seeds:
        if not all((c, k) in rows for c in laws):
            continue
        nominal, verdict = {}, {}
        for c in laws:
            nom = [f for f in rows[(c, k)] if f.test == NOMINAL_TEST]
            rob = [f for f in rows[(c, k)] if f.test == ROBUST_TEST]
            if not nom or not rob:
                break
            # as the paper and `quadbench readings` judge: a run that diverged (or whose law
            # failed), not the league's failure_error
            nominal[c] = DIVERGED_RANK if nom[0].status != "ok" else nom[0].itse
            verdict[c] = majority_verdict([f.status for f in rob])
        else:
            a = agreement(nominal, verdict)
            seeds.append(SeedAgreement(k, a.pairs, a.verdicts, nominal, verdict))
    if not seeds:
        raise ValueError("paper check: no tuner seed has every paper law's Table 3 and 4 flights")
    pv = paper_verdicts()
    verdict_share = {c: float(np.mean([s.verdict[c] == pv[c] for s in seeds])) for c in laws}
    unstable = {c: float(np.mean([s.verdict[c] == UNSTABLE for s in seeds])) for c in laws}
    raw = []
    for a, b in itertools.combinations(laws, 2):  # a ahead of b in the paper
        x = [s.nominal[a] for s in seeds]
        y = [s.nominal[b] for s in seeds]
        share = float(np.mean([xa < yb for xa, yb in zip(x, y)]))
        p = 1.0 if len(seeds) < 2 or np.allclose(x + y, x[0]) else mann_whitney(x, y)[1]
        raw.append((a, b, share, p, float(np.median(x)) < float(np.median(y))))
    adj = holm([r[3] for r in raw])
    pairs = tuple(
        PairCheck(a, b, share, float(h), bool(h < ALPHA and ahead))
        for (a, b, share, _, ahead), h in zip(raw, adj)
    )
    med = float(np.median([s.pairs for s in seeds]))
    return PaperCheck(
        seeds=tuple(seeds),
        verdict_share=verdict_share,
        unstable_share=unstable,
        pairs=pairs,
        pairs_reproduced=sum(p.reproduced for p in pairs),
        median_pairs=med,
        chance_all=chance_of_pairs(math.ceil(med), pid_last=False),
        chance_pid_last=chance_of_pairs(math.ceil(med), pid_last=True),
        paper_verdict=pv,
    )

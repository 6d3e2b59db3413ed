"""How far a reading's results agree with the paper, and what one reading produced.

Table 3 is compared by its ranking: of the pairs of the paper's five laws, how many are
ordered by our tuned nominal ITSE as the paper orders them (10 pairs), and Kendall's tau
of the two orders (scipy's tau-b: 1 the same order, -1 the reverse). Table 4 is compared
by its verdicts: for each of the five laws, whether ours (unstable when at least half of
the disturbance seeds diverge) is the paper's. Laws beyond the paper (geo) are shown
but never counted.
"""

from __future__ import annotations

import itertools
import math
import statistics
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..engine import PAPER_CONTROLLERS
from ..results import PAPER_ITSE
from .readings import Reading

STABLE, UNSTABLE = "stable", "unstable"
#: Where a law whose tuned gains diverge on the nominal plant ranks: behind any ITSE.
DIVERGED_RANK = 1e300


def paper_nominal() -> dict[str, float]:
    """Table 3: the paper's nominal ITSE per law."""
    return {c: float(v) for c, v in PAPER_ITSE["nominal"].items() if v is not None}


def paper_verdicts() -> dict[str, str]:
    """Table 4: the paper's verdict per law ("stable" or "unstable")."""
    return {c: (UNSTABLE if v is None else STABLE) for c, v in PAPER_ITSE["robust"].items()}


def majority_verdict(statuses: Sequence[str]) -> str:
    """ "unstable" when at least half of the runs diverged, else "stable"."""
    if not statuses:
        raise ValueError("statuses: need at least one run")
    bad = sum(1 for s in statuses if s != "ok")
    return UNSTABLE if 2 * bad >= len(statuses) else STABLE


@dataclass(frozen=True)
class Agreement:
    """Agreement of one reading with the paper's Tables 3 and 4 (paper laws only)."""

    pairs: int  # pairs of laws ordered by nominal ITSE as in Table 3
    pairs_total: int
    tau: float  # Kendall's tau-b of our order against Table 3's (nan under 2 laws)
    verdicts: int  # Table 4 verdicts reproduced
    verdicts_total: int

    @property
    def score(self) -> float:
        """The sort key: the share of pairs plus the share of verdicts (0..2)."""
        p = self.pairs / self.pairs_total if self.pairs_total else 0.0
        v = self.verdicts / self.verdicts_total if self.verdicts_total else 0.0
        return p + v

    def as_dict(self) -> dict[str, Any]:
        return {
            "table3_pairs": self.pairs,
            "table3_pairs_total": self.pairs_total,
            "table3_kendall_tau": None if math.isnan(self.tau) else self.tau,
            "table4_verdicts": self.verdicts,
            "table4_verdicts_total": self.verdicts_total,
            "score": self.score,
        }


def agreement(
    nominal: Mapping[str, float],
    verdicts: Mapping[str, str],
    paper_itse: Mapping[str, float] | None = None,
    paper_verdict: Mapping[str, str] | None = None,
) -> Agreement:
    """Our nominal ITSE and robust verdicts per law against the paper's (Tables 3 and 4 by
    default); only laws in both count. A tie of ours never reproduces an ordered pair."""
    paper_itse = paper_nominal() if paper_itse is None else paper_itse
    paper_verdict = paper_verdicts() if paper_verdict is None else paper_verdict
    for c, v in nominal.items():
        if not isinstance(v, (int, float)) or math.isnan(v):
            raise ValueError(f"nominal ITSE of {c}: {v!r} is not allowed; allowed: a number")
    laws = [c for c in paper_itse if c in nominal]
    pairs = sum(
        1
        for a, b in itertools.combinations(laws, 2)
        if (nominal[a] - nominal[b]) * (paper_itse[a] - paper_itse[b]) > 0
    )
    if len(laws) >= 2:
        from scipy.stats import kendalltau  # scipy.stats takes a second to import

        tau = float(kendalltau([nominal[c] for c in laws], [paper_itse[c] for c in laws])[0])
    else:
        tau = math.nan
    judged = [c for c in paper_verdict if c in verdicts]
    for c in judged:
        if verdicts[c] not in (STABLE, UNSTABLE):
            raise ValueError(
                f"verdict of {c}: {verdicts[c]!r} is not allowed; allowed: {STABLE}, {UNSTABLE}"
            )
    same = sum(1 for c in judged if verdicts[c] == paper_verdict[c])
    return Agreement(pairs, len(laws) * (len(laws) - 1) // 2, tau, same, len(judged))


def itse_ratio(
    nominal: Mapping[str, float], paper_itse: Mapping[str, float] | None = None
) -> float:
    """How far our nominal ITSE is from Table 3's in size: the median, over the paper's
    laws given, of ours over the paper's (nan if none); 1 the paper's magnitudes. The
    median, so that one failed tuning does not decide the row."""
    paper_itse = paper_nominal() if paper_itse is None else paper_itse
    ratios = [nominal[c] / paper_itse[c] for c in paper_itse if c in nominal]
    return float(statistics.median(ratios)) if ratios else math.nan


@dataclass(frozen=True)
class LawReading:
    """One law under one reading: its tuning and its robust runs over the seeds."""

    controller: str
    tuned_itse: float  # the tuner's best nominal cost (the ITSE, if stable)
    tuned_status: str  # "ok" or "diverged": the tuned gains in the nominal scenario
    seeds: tuple[int, ...]
    robust_itse: tuple[float, ...]  # per seed
    robust_status: tuple[str, ...]  # per seed: "ok" or "diverged"
    tune_wall_time: float  # s, the tuning run's own (earlier sessions included)
    gains_file: str  # relative to the study's folder

    @property
    def rank_itse(self) -> float:
        """The tuned ITSE as it ranks: DIVERGED_RANK if the tuned gains diverge."""
        return self.tuned_itse if self.tuned_status == "ok" else DIVERGED_RANK

    @property
    def unstable_seeds(self) -> int:
        return sum(1 for s in self.robust_status if s != "ok")

    @property
    def verdict(self) -> str:
        return majority_verdict(self.robust_status)

    @property
    def robust_mean(self) -> float:
        """Mean robust ITSE over the seeds that stayed stable (nan if none did)."""
        ok = [v for v, s in zip(self.robust_itse, self.robust_status) if s == "ok"]
        return sum(ok) / len(ok) if ok else math.nan

    def as_dict(self) -> dict[str, Any]:
        return {
            "controller": self.controller,
            "tuned_itse": self.tuned_itse,
            "tuned_status": self.tuned_status,
            "seeds": list(self.seeds),
            "robust_itse": list(self.robust_itse),
            "robust_status": list(self.robust_status),
            "tune_wall_time": self.tune_wall_time,
            "gains_file": self.gains_file,
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> LawReading:
        return cls(
            str(d["controller"]),
            float(d["tuned_itse"]),
            str(d["tuned_status"]),
            tuple(int(s) for s in d["seeds"]),
            tuple(float(v) for v in d["robust_itse"]),
            tuple(str(s) for s in d["robust_status"]),
            float(d["tune_wall_time"]),
            str(d["gains_file"]),
        )


@dataclass(frozen=True)
class ReadingResult:
    """Everything one reading produced."""

    reading: Reading
    laws: tuple[LawReading, ...]
    tuned_in: str  # the folder of its tuning runs, relative to the study's folder
    wall_time: float  # s of the session that made it (tuning it waited for included)

    def law(self, controller: str) -> LawReading:
        return next(x for x in self.laws if x.controller == controller)

    @property
    def agreement(self) -> Agreement:
        """Against the paper; a law whose tuned gains diverge nominally ranks behind every
        stable one and ties with the other diverged ones (their penalties are no ITSE)."""
        return agreement(
            {x.controller: x.rank_itse for x in self.laws},
            {x.controller: x.verdict for x in self.laws},
        )

    @property
    def itse_ratio(self) -> float:
        """Our tuned nominal ITSE over Table 3's, the median over the paper's laws whose
        tuned gains are stable (nan if none is)."""
        return itse_ratio({x.controller: x.tuned_itse for x in self.laws if x.tuned_status == "ok"})

    @property
    def tune_wall_time(self) -> float:
        return sum(x.tune_wall_time for x in self.laws)

    def ranking(self, paper_only: bool = True) -> str:
        laws = [x for x in self.laws if x.controller in PAPER_CONTROLLERS or not paper_only]
        return " < ".join(x.controller.upper() for x in sorted(laws, key=lambda x: x.rank_itse))

    def as_dict(self) -> dict[str, Any]:
        return {
            "reading": self.reading.as_dict(),
            "tuned_in": self.tuned_in,
            "wall_time": self.wall_time,
            "laws": [x.as_dict() for x in self.laws],
            "agreement": self.agreement.as_dict(),
        }

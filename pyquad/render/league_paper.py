"""Tables of how often the paper's Tables 3 and 4 come out over tuner seeds (the ``paper``
protocol's league; ``pyquad.league.paper_check``), each a ``render.tables.Table``."""

from __future__ import annotations

from typing import Any

from .tables import Table


def _share(v: float) -> str:
    return f"{100 * v:.0f} %"


def verdict_table(check: Any) -> Table:
    """Per paper law: its Table 4 verdict, and how often the seeds give it."""
    pv = check.paper_verdict
    laws = list(check.verdict_share)
    rows = tuple(
        (c.upper(), pv[c], _share(check.unstable_share[c]), _share(check.verdict_share[c]))
        for c in laws
    )
    raw = tuple((c, pv[c], check.unstable_share[c], check.verdict_share[c]) for c in laws)
    return Table(
        f"Table 4's verdicts over {len(check.seeds)} tuner seeds (unstable: at least half of "
        "the disturbance seeds diverge)",
        ("Law", "Paper's verdict", "Seeds judged unstable", "Seeds with the paper's verdict"),
        rows,
        ("law", "paper_verdict", "unstable_share", "paper_verdict_share"),
        raw,
    )


def pairs_check_table(check: Any) -> Table:
    """Per pair of Table 3 (the paper ranks A ahead of B): how often the seeds agree, and
    whether the two laws' seed distributions separate in the paper's direction."""
    rows = tuple(
        (
            p.a.upper(),
            p.b.upper(),
            _share(p.share),
            f"{p.p_holm:.3g}",
            "yes" if p.reproduced else "no",
        )
        for p in check.pairs
    )
    raw = tuple((p.a, p.b, p.share, p.p_holm, p.reproduced) for p in check.pairs)
    notes = (
        f"Pairs reproduced (separated, Holm p < 0.05, in the paper's direction): "
        f"{check.pairs_reproduced} of {len(check.pairs)}.",
        f"Median pairs ordered as the paper orders them, per seed: {check.median_pairs:g} of "
        f"{len(check.pairs)}; by chance alone P(at least that many) = {check.chance_all:.2f} "
        f"over all orders of the five laws, {check.chance_pid_last:.2f} over those with PID "
        "last.",
    )
    return Table(
        "Table 3's pairs over tuner seeds (A is ahead of B in the paper)",
        ("A", "B", "Seeds ordering A ahead", "Holm p", "Reproduced"),
        rows,
        ("a", "b", "share", "p_holm", "reproduced"),
        raw,
        notes,
    )


def seeds_table(check: Any) -> Table:
    rows = tuple((str(s.tuner_seed), f"{s.pairs} of 10", f"{s.verdicts} of 5") for s in check.seeds)
    raw = tuple((s.tuner_seed, s.pairs, s.verdicts) for s in check.seeds)
    return Table(
        "Agreement with the paper per tuner seed",
        ("Tuner seed", "Table 3 pairs as the paper", "Table 4 verdicts as the paper"),
        rows,
        ("tuner_seed", "table3_pairs", "table4_verdicts"),
        raw,
    )


def paper_tables(check: Any) -> list[Table]:
    return [pairs_check_table(check), verdict_table(check), seeds_table(check)]

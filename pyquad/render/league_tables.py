"""Tables and JSON of a league's report (``quadbench league report``): the leaderboard, the
pairwise tests and the law x condition table, each a ``render.tables.Table`` (Markdown,
CSV, LaTeX), and the whole result with its provenance as one JSON-ready dict.

They read a league result (``pyquad.league.analysis.LeagueResult``) by its fields only:
rendering imports no study. A law beyond the paper is daggered, as in the other tables.
"""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import Any

from ..engine import stable_itse_bound
from ..names import beyond_paper, controller_label
from .tables import BEYOND_MARK, Table, _num

#: The leaderboard's figures after rank, law and score: (column, CSV name, attribute, digits).
FIGURES = (
    ("Failure rate", "failure_rate", "failure_rate", None),
    ("RMSE (m)", "rmse", "rmse", 4),
    ("Max error (m)", "max_error", "max_error", 4),
    ("CVaR (m)", "cvar", "cvar", 4),
    ("Peak T/W", "peak_tw", "peak_tw", 3),
    ("Saturation (s)", "saturation_time", "saturation_time", 3),
    ("Tilt (s)", "tilt_time", "tilt_time", 3),
    ("Rotor energy (J)", "rotor_energy", "rotor_energy", 4),
    ("Step (us)", "step_us", "step_us", 3),
    ("Train cost", "train_cost", "train_cost", 4),
    ("Train-test gap", "train_test_gap", "train_test_gap", 3),
)
LEADERBOARD_COLUMNS = (
    "Rank", "Law", "Score [95 % CI]", "Tied with", *(f[0] for f in FIGURES), "Tuner seeds",
)  # fmt: skip
LEADERBOARD_CSV_COLUMNS = (
    "rank", "law", "label", "score", "score_low", "score_high", "tied_with",
    *(f[1] for f in FIGURES), "tuner_seeds", "median_seed",
)  # fmt: skip


def law_label(law: str) -> str:
    """A law's file name: a built-in name or a Python law's name (its key if the law can no
    longer be loaded: the report still reads)."""
    try:
        return controller_label(law)
    except (ValueError, ImportError, OSError):
        return law


def law_cell(law: str) -> str:
    """The law as a table shows it: upper case, daggered when the paper has no such law."""
    try:
        beyond = beyond_paper(law)
    except (ValueError, ImportError, OSError):
        beyond = True
    return law_label(law).upper() + (BEYOND_MARK if beyond else "")


def _pct(v: float) -> str:
    return "-" if math.isnan(v) else f"{100 * v:.0f} %"


def _fig(v: float, digits: int) -> str:
    """``digits`` significant digits, but no exponent for a large figure (energies in J)."""
    return f"{v:.0f}" if math.isfinite(v) and 1e4 <= abs(v) < 1e12 else _num(v, digits)


def _interval(s: Any) -> str:
    return f"{_num(s.score)} [{_num(s.score_low)}, {_num(s.score_high)}]"


#: What a flight is ranked by (the protocol's ``rank``): its name and unit.
RANK_WORDS = {"rmse": ("RMSE", "m"), "max_error": ("max error", "m"), "itse": ("ITSE", "")}


def score_label(definition: dict[str, Any]) -> str:
    """The score's axis label: "score (RMSE, m)", "score (ITSE)"."""
    name, unit = RANK_WORDS.get(definition["rank"], (definition["rank"], ""))
    return f"score ({name}{', ' + unit if unit else ''})"


def _score_words(definition: dict[str, Any]) -> str:
    name, unit = RANK_WORDS.get(definition["rank"], (definition["rank"], ""))
    if definition["rank"] == "itse":  # analysis.failure_value: the bound of a 20 s run
        fail = f"the engine's bound on the ITSE of a 20 s run ({stable_itse_bound(20.0):.4g})"
    else:
        fail = f"{definition['failure_error']:g} m"
    what = f"{name} ({unit})" if unit else name
    return f"score: the mean {what} of a tuning's test flights, a failed flight counted as {fail}"


def _beyond_notes(laws: list[str]) -> tuple[str, ...]:
    beyond = [law_cell(law) for law in laws if law_cell(law).endswith(BEYOND_MARK)]
    if not beyond:
        return ()
    names = ", ".join(c[: -len(BEYOND_MARK)] for c in beyond)
    return (f"\u2020 Beyond the paper, which has no such law ({names}).",)


def leaderboard_table(result: Any) -> Table:
    d = result.definition
    rows, raw = [], []
    for s in result.laws:
        figs = []
        for _, _, attr, digits in FIGURES:
            v = getattr(s, attr)
            figs.append(_pct(v) if digits is None else _fig(v, digits))
        tied = ", ".join(law_cell(t) for t in s.tied_with) or "-"
        rows.append((str(s.rank), law_cell(s.law), _interval(s), tied, *figs, str(s.seeds)))
        raw.append((
            s.rank, s.law, law_label(s.law), s.score, s.score_low, s.score_high,
            ";".join(s.tied_with), *(getattr(s, f[2]) for f in FIGURES), s.seeds, s.median_seed,
        ))  # fmt: skip
    notes = (
        f"Laws ranked by the median over tuner seeds of the {_score_words(d)}; the interval is "
        "the bootstrap 95 % interval of that median. Tied with: laws the pairwise tests "
        "(Mann-Whitney U, Holm-corrected, 5 %) cannot separate from this one. The other "
        "figures are medians over tuner seeds of each tuning's means over its test flights "
        "(RMSE, max error and rotor energy of the flights that did not fail; CVaR: the mean "
        f"of the worst {100 * d['cvar_alpha']:g} % of the RMSEs, failures as "
        f"{d['failure_error']:g} m). Step: the law's compute time per control step. "
        "Train-test gap: held-out ITSE on the training scenarios over the training ITSE.",
        *_beyond_notes([s.law for s in result.laws]),
    )
    return Table(
        f"League {d['protocol']}: leaderboard over {len(result.tests)} test conditions",
        LEADERBOARD_COLUMNS, tuple(rows), LEADERBOARD_CSV_COLUMNS, tuple(raw), notes,
        label="tab:league-leaderboard",
    )  # fmt: skip


def pairs_table(result: Any) -> Table:
    rows, raw = [], []
    for p in result.pairs:
        rows.append((
            law_cell(p.a), law_cell(p.b), _num(p.u), _num(p.p, 3), _num(p.p_holm, 3),
            f"{p.a12:.2f}", "yes" if p.separated else "no",
        ))  # fmt: skip
        raw.append((p.a, p.b, p.u, p.p, p.p_holm, p.a12, p.separated))
    return Table(
        f"League {result.definition['protocol']}: pairwise tests of the per-seed scores",
        ("A", "B", "U", "p", "p (Holm)", "A12", "Separated"),
        tuple(rows),
        ("a", "b", "u", "p", "p_holm", "a12", "separated"),
        tuple(raw),
        (
            "Two-sided Mann-Whitney U test of the two laws' scores over tuner seeds (U of A), "
            "p-values corrected by Holm's method over all pairs. A12 = P(score of A < score "
            "of B) (Vargha-Delaney): above 0.5 A scores better. Separated: Holm p < 0.05.",
        ),
        label="tab:league-pairs",
    )


def _cell_text(score: float, failure_rate: float, winner: bool) -> str:
    return f"{_num(score)} ({_pct(failure_rate)} failed)" + (" *" if winner else "")


def conditions_table(result: Any) -> Table:
    cells = {(c.law, c.test): c for c in result.cells}
    rows, raw = [], []
    for s in result.laws:
        line = [law_cell(s.law)]
        for test in result.tests:
            c = cells.get((s.law, test))
            won = result.winners.get(test) == s.law
            line.append("-" if c is None else _cell_text(c.score, c.failure_rate, won))
            if c is not None:
                raw.append((s.law, test, c.score, c.failure_rate, c.rmse, won))
        rows.append(tuple(line))
    won = "; ".join(f"{t}: {law_cell(w)}" for t, w in result.winners.items())
    return Table(
        f"League {result.definition['protocol']}: median score per law and test condition",
        ("Law", *result.tests),
        tuple(rows),
        ("law", "test", "score", "failure_rate", "rmse", "winner"),
        tuple(raw),
        (
            "Each cell: the median over tuner seeds of the score on that condition's flights "
            "and of their failure rate; * marks the condition's winner (best median score).",
            f"Winners: {won or '-'}. Hardest condition: {result.hardest_test or '-'}.",
        ),
        label="tab:league-conditions",
    )


def leaderboard_records(result: Any) -> list[dict[str, Any]]:
    """The leaderboard's CSV rows as dicts (the JSON's ``leaderboard``)."""
    t = leaderboard_table(result)
    return [dict(zip(t.csv_columns, r)) for r in t.csv_rows]


def league_dict(
    result: Any, provenance: dict[str, Any], gains: dict[str, dict[str, float]]
) -> dict[str, Any]:
    """Everything the report shows, JSON-ready (``fileio.dumps_json`` writes NaN as a
    string): ``gains`` maps each law to its median seed's gains by name."""
    pairs = [{**asdict(p), "separated": p.separated} for p in result.pairs]
    return {
        "kind": "league",
        "definition": result.definition,
        "provenance": provenance,
        "leaderboard": leaderboard_records(result),
        "seeds": [asdict(s) for s in result.seeds],
        "pairs": pairs,
        "cells": [asdict(c) for c in result.cells],
        "tests": list(result.tests),
        "winners": dict(result.winners),
        "hardest_test": result.hardest_test,
        "kendall_tau": result.kendall_tau,
        "lexicographic_order": list(result.lexicographic_order),
        "median_seed_gains": gains,
    }

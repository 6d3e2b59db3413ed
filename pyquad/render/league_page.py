"""``index.html`` of a league's report: the leaderboard (sortable by any column, one row per
law, each law's median-seed gains a download of its own), the pairwise tests, the law x
condition table, the figures and the provenance, as one self-contained page
(``render.html``: no server, every figure and download a ``data:`` URI)."""

from __future__ import annotations

import base64
import html
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Union

from ..fileio import atomic_write_bytes
from .html import Items, Page, Section, SortableTable, Text, images, render_page
from .league_tables import conditions_table, law_cell, law_label, leaderboard_table, pairs_table

PathLike = Union[str, Path]

#: The leaderboard's last column: each law's gains file, a download link.
GAINS_COLUMN = "Gains (median seed)"
_TOKEN = "@@league-gains-{}@@"


def gains_link(label: str, document: Mapping[str, Any]) -> str:
    """An ``<a download>`` whose ``data:`` URI holds ``document`` as a gains file's JSON."""
    text = json.dumps(document, indent=2, allow_nan=False) + "\n"
    uri = "data:application/json;base64," + base64.b64encode(text.encode()).decode("ascii")
    name = html.escape(f"{label}.json", quote=True)
    return f'<a class="gains" download="{name}" href="{uri}">{name}</a>'


def _leaderboard(result: Any, documents: Mapping[str, Mapping[str, Any]]) -> SortableTable:
    t = leaderboard_table(result)
    rows = tuple(
        (*row, _TOKEN.format(i) if s.law in documents else "-")
        for i, (row, s) in enumerate(zip(t.rows, result.laws))
    )
    return SortableTable(t.caption, (*t.columns, GAINS_COLUMN), rows, t.notes)


def _links(page: str, result: Any, documents: Mapping[str, Mapping[str, Any]]) -> str:
    """The page with each law's token cell replaced by its download link."""
    for i, s in enumerate(result.laws):
        if s.law not in documents:
            continue
        cell = f"<td>{_TOKEN.format(i)}</td>"
        if page.count(cell) != 1:
            raise ValueError(f"league page: the gains cell of {s.law!r} is not in the page once")
        link = gains_link(law_label(s.law), documents[s.law])
        page = page.replace(cell, f"<td>{link}</td>")
    return page


def _summary(result: Any) -> tuple[Text, ...]:
    d = result.definition
    best = result.laws[0] if result.laws else None
    words = [
        f"Protocol {d['protocol']}: every law tuned alike ({d['optimizer']}, "
        f"{d['budget']} evaluations, population {d['population']}) over "
        f"{len({s.tuner_seed for s in result.seeds})} tuner seeds, then flown on the held-out "
        f"test conditions {', '.join(result.tests)}."
    ]
    if best is not None:
        words.append(
            f"Best median score: {law_cell(best.law)} ({best.score:.4g})"
            + (
                f", tied with {', '.join(map(law_cell, best.tied_with))}."
                if best.tied_with
                else ", separated from every other law."
            )  # fmt: skip
        )
    if result.lexicographic_order:
        words.append(
            "Ranked instead by failure rate first, then RMSE: "
            + ", ".join(map(law_cell, result.lexicographic_order))
            + f" (Kendall's tau against the score's order: {result.kendall_tau:.2f})."
        )
    return tuple(Text(w) for w in words)


def write_league_page(
    result: Any,
    out_dir: PathLike,
    *,
    provenance: Sequence[str],
    documents: Mapping[str, Mapping[str, Any]],
    figures: Sequence[tuple[Path, str]] = (),
    extra: Sequence[Section] = (),
) -> Path:
    """Write ``out_dir/index.html``: ``documents`` maps each law to its median seed's gains
    document (``pyquad.gains.gains_document``), ``figures`` are (PNG path, caption) pairs
    (the ones that exist are embedded), ``provenance`` the footer's lines, ``extra`` sections
    after the test conditions (the paper protocol's check)."""
    out = Path(out_dir)
    sections = [
        Section("Summary", _summary(result)),
        Section(
            "Leaderboard",
            (
                Text(
                    "Click a column header to sort by it (again: the other way). Each law's "
                    "gains file (its median tuner seed) downloads from the last column."
                ),
                _leaderboard(result, documents),
            ),
        ),  # fmt: skip
        Section("Pairwise tests", (SortableTable.of(pairs_table(result)),)),
        Section("Test conditions", (SortableTable.of(conditions_table(result)),)),
        *extra,
    ]
    if figures:
        shown = images([p for p, _ in figures], [c for _, c in figures])
        if shown:
            sections.append(Section("Figures", shown))
    page = Page(
        f"quadbench league: {result.definition['protocol']}",
        tuple(sections),
        Section("Provenance", (Items(tuple(provenance)),)),
        subtitle="The league's leaderboard, pairwise tests and test conditions, from its "
        "database alone.",
        meta={"generator": "quadbench", "laws": ",".join(law_label(s.law) for s in result.laws)},
    )
    text = _links(render_page(page), result, documents)
    return atomic_write_bytes(out / "index.html", text.encode("utf-8"))

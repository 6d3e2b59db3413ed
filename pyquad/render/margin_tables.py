"""The margins table (Markdown, CSV, LaTeX), its JSON file and the writer of
``quadbench margins``' outputs under ``--out``."""

from __future__ import annotations

from pathlib import Path
from typing import Union

from ..fileio import atomic_write_bytes, dumps_json, moved, staged_directory
from ..results.margins import HEADINGS, MarginResult
from ..safe_read import MAX_RESULT_BYTES, read_json
from .tables import Table, _beyond_note, _num, controller_cell, write_table

PathLike = Union[str, Path]

STEM = "margins"
FIGURE_STEM = "margins_chart"

CSV_COLUMNS = (
    "controller",
    "axis",
    "side",
    "unit",
    "base",
    "status",
    "margin",
    "unstable_neighbour",
    "range_lo",
    "range_hi",
    "points",
    "text",
)


def _base_cell(result: MarginResult, controller: str) -> str:
    b = result.base(controller)
    if b.stable:
        return _num(b.worst_itse)
    return "unstable (seeds " + ", ".join(map(str, b.failed_seeds)) + ")"


def _caption(result: MarginResult) -> str:
    seeds = result.seeds
    what = "no divergence" + (
        "" if result.performance is None else f" and ITSE <= {result.performance:g} x the base's"
    )
    return (
        f"Robustness margins from the {result.scenario} scenario: how far each uncertainty "
        f"can move, the others held, with {what} for all {len(seeds)} seeds "
        f"{seeds[0]}..{seeds[-1]} (worst case), to {100 * result.tolerance:g} % "
        f"(T = {result.duration:g} s, dt = {result.dt:g} s)"
    )


def _range_note(result: MarginResult) -> str:
    parts = []
    for axis, side in result.columns:
        m = next(m for m in result.margins if (m.axis, m.side) == (axis, side))
        parts.append(f"{HEADINGS[(axis, side)]} {m.lo:.4g}..{m.hi:.4g}")
    return "Search ranges: " + "; ".join(parts) + "."


def margins_table(result: MarginResult) -> Table:
    """One row per controller: the base's worst ITSE, then each margin."""
    cols = result.columns
    rows = []
    for c in result.controllers:
        cells = [controller_cell(c), _base_cell(result, c)]
        cells += [result.margin(c, a, s).text for a, s in cols]
        rows.append(tuple(cells))
    raw = tuple(
        (
            m.controller,
            m.axis,
            m.side,
            m.unit,
            m.base,
            m.status,
            m.value,
            m.unstable,
            m.lo,
            m.hi,
            m.points,
            m.text,
        )  # fmt: skip
        for m in result.margins
    )
    notes = (
        "Each margin is the last value flown stable next to the first unstable one "
        '(bracketing outward from the base, then bisection); "> x" / "< x": still '
        'stable at the end x of the search range; "base unstable": some seed fails '
        "already at the base. Mass ratio: plant mass over the base plant's; disturbance "
        "and noise: multipliers of the base's amplitudes and standard deviations.",
        _range_note(result),
        *result.notes,
    ) + _beyond_note(result.controllers)
    return Table(
        _caption(result),
        ("Controller", "Base worst ITSE", *(HEADINGS[k] for k in cols)),
        tuple(rows),
        CSV_COLUMNS,
        raw,
        notes,
        label="tab:margins",
    )


def save_margins_json(result: MarginResult, path: PathLike) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write_bytes(p, (dumps_json(result.as_dict(), indent=2) + "\n").encode())


def load_margins(path: PathLike) -> MarginResult:
    d = read_json(path, what="margins result", max_bytes=MAX_RESULT_BYTES)  # FileReadError
    if not isinstance(d, dict) or d.get("kind") != "margins":
        kind = d.get("kind") if isinstance(d, dict) else None
        raise ValueError(f"{path}: not a margins result (kind {kind!r})")
    try:
        return MarginResult.from_dict(d)
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ValueError(f"{path}: not a margins result ({type(exc).__name__}: {exc})") from None


def write_margins(result: MarginResult, out_dir: PathLike, *, figures: bool = True) -> list[Path]:
    """Table (md, csv, tex), JSON and, with ``figures``, the chart (png, pdf) of a margins
    result into ``out_dir``, all renamed into place together."""
    out = Path(out_dir)
    with staged_directory(out) as stage:
        paths = write_table(margins_table(result), stage / STEM)
        paths.append(save_margins_json(result, stage / f"{STEM}.json"))
        if figures:
            from .margin_figures import margins_figure  # matplotlib only when drawn

            paths += margins_figure(result, stage / FIGURE_STEM)
    return moved(paths, stage, out)

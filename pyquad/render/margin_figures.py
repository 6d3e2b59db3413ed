"""The margins chart (matplotlib, PNG and PDF): one panel per margin, one row per
controller; a bar from the base value to the margin and a dot at the margin, an arrow to
the range's end for a margin beyond it, a cross for a base that is itself unstable."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Union

from ..results.margins import HEADINGS, Margin, MarginResult
from .figures import COLORS, _save, plt

PathLike = Union[str, Path]

_LOG_AXES = ("mass", "cap")


def _draw(axes, y: int, m: Margin, color: str) -> None:
    if m.status == "base-unstable":
        axes.plot([m.lo if m.side == "high" else m.hi], [y], "x", color="k", ms=9)
        return
    end = m.value if m.value is not None else (m.hi if m.status == "above" else m.lo)
    start = m.base if math.isfinite(m.base) else m.hi
    inward = (m.side, m.status) in (("high", "below"), ("low", "above"))
    if not inward:  # a margin short of the base's side of its range end gets no bar
        axes.plot([start, end], [y, y], "-", color=color, lw=6, alpha=0.35)
    if m.status == "found":
        axes.plot([end], [y], "o", color=color, ms=7)
    else:  # beyond the range's end
        axes.plot([end], [y], ">" if m.status == "above" else "<", color=color, ms=9)
    if math.isfinite(m.base):
        axes.plot([m.base], [y], "|", color="k", ms=12)


def _limits(a, ms: list[Margin], log: bool) -> None:
    """The panel's x range: the search range, cut to the values drawn when none reaches
    its top (a margin of 6 on a 0..100 range would be a dot at the edge)."""
    lo, hi = ms[0].lo, ms[0].hi
    drawn = [v for m in ms for v in (m.value, m.base) if v is not None and math.isfinite(v)]
    if drawn and not any(m.status == "above" for m in ms):
        hi = min(hi, max(max(drawn) * (1.5 if log else 1.25), lo + 1e-9))
    if log and lo > 0:
        from matplotlib.ticker import LogFormatterSciNotation, NullFormatter

        a.set_xscale("log")
        a.xaxis.set_major_formatter(LogFormatterSciNotation(labelOnlyBase=False))
        a.xaxis.set_minor_formatter(NullFormatter())
    a.set_xlim(lo, hi)


def margins_figure(result: MarginResult, stem: PathLike) -> list[Path]:
    """``stem``.png and .pdf of ``result``'s margins."""
    cols = result.columns
    ctrls = result.controllers
    n = len(cols)
    ncol = min(n, 4)
    nrow = math.ceil(n / ncol)
    fig, grid = plt.subplots(
        nrow, ncol, figsize=(3.4 * ncol, 0.45 * len(ctrls) * nrow + 1.6), squeeze=False
    )
    for k, (axis, side) in enumerate(cols):
        a = grid[k // ncol][k % ncol]
        for y, c in enumerate(ctrls):
            _draw(a, y, result.margin(c, axis, side), COLORS.get(c, "tab:gray"))
        _limits(a, [result.margin(c, axis, side) for c in ctrls], axis in _LOG_AXES)
        a.set_yticks(range(len(ctrls)))
        a.set_yticklabels([c.upper() for c in ctrls])
        a.set_ylim(len(ctrls) - 0.5, -0.5)
        a.set_title(HEADINGS[(axis, side)], fontsize=9)
        a.grid(True, axis="x", alpha=0.3)
    for k in range(n, nrow * ncol):
        grid[k // ncol][k % ncol].set_visible(False)
    fig.suptitle(
        f"Margins from {result.scenario} ({len(result.seeds)} seeds, worst case): "
        "bar base -> margin, | base, > or < beyond the value marked, x base unstable",
        fontsize=9,
    )
    fig.tight_layout()
    return _save(fig, stem)

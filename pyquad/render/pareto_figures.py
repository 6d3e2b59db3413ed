"""Pareto figures (PNG and PDF): one controller's front with its knee, and every
controller's front overlaid, log ITSE against the effort measure (log scale too: the
budgets 1.5-4 sit at its low end)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Union

from ..results.pareto import EFFORT_LABELS, FrontsResult, ParetoFront
from .figures import COLORS, _save, plt

PathLike = Union[str, Path]

#: The overlay's ITSE axis ends here (the fronts' files hold every point).
ITSE_SHOWN = 100.0


def _axis_label(effort_name: str) -> str:
    label, unit = EFFORT_LABELS[effort_name]
    return label + ("" if unit == "-" else f" ({unit})")


def _log_axes(ax) -> None:
    """Both axes logarithmic, the effort's ticks as plain numbers (1.5, 2, 3, 4 readable)."""
    from matplotlib.ticker import LogFormatter

    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.xaxis.set_major_formatter(LogFormatter(labelOnlyBase=False))
    ax.xaxis.set_minor_formatter(LogFormatter(labelOnlyBase=False, minor_thresholds=(2, 0.5)))


def _draw(ax, front: ParetoFront, color: str, label: str) -> None:
    if not len(front):
        return
    ax.step(front.effort, front.itse, where="post", color=color, lw=1.0, alpha=0.6)
    ax.plot(front.effort, front.itse, "o", color=color, ms=3.5, label=label)
    k = front.knee
    ax.plot([front.effort[k]], [front.itse[k]], "*", color=color, ms=13, mec="k", mew=0.6)


def front_figure(front: ParetoFront, stem: PathLike) -> list[Path]:
    """``stem``.png and .pdf: the front (dots, a staircase through them) and its knee (star)."""
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    _draw(ax, front, COLORS.get(front.controller, "tab:blue"), front.controller.upper())
    _log_axes(ax)
    ax.set_xlabel(_axis_label(front.effort_name))
    ax.set_ylabel("ITSE")
    ax.grid(True, which="both", alpha=0.3)
    if len(front):
        k = front.knee
        ax.set_title(
            f"{front.controller.upper()} on {front.scenario}: {len(front)} non-dominated of "
            f"{front.evaluations} evaluated; knee (star) ITSE {front.itse[k]:.4g} at "
            f"{front.effort[k]:.3g}",
            fontsize=9,
        )
    else:
        ax.set_title(f"{front.controller.upper()} on {front.scenario}: no stable point", fontsize=9)
    fig.tight_layout()
    return _save(fig, stem)


def fronts_figure(result: FrontsResult, stem: PathLike) -> list[Path]:
    """``stem``.png and .pdf: every controller's front overlaid, the budgets as dashed lines."""
    fig, ax = plt.subplots(figsize=(7.2, 4.8))
    for f in result.fronts:
        _draw(ax, f, COLORS.get(f.controller, "tab:gray"), f.controller.upper())
    if result.effort_name == "peak_tw":
        for b in result.budgets:
            if math.isfinite(b):
                ax.axvline(b, color="k", ls=":", lw=0.8, alpha=0.5)
    _log_axes(ax)
    ax.set_xlabel(_axis_label(result.effort_name))
    ax.set_ylabel("ITSE")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    top = max((float(f.itse.max()) for f in result.fronts if len(f)), default=1.0)
    cut = top > ITSE_SHOWN
    if cut:  # the lowest-effort ends climb to ITSE 1e4: they would squash the rest
        ax.set_ylim(top=ITSE_SHOWN)
    ax.set_title(
        f"Pareto fronts on {result.scenario}: ITSE against {EFFORT_LABELS[result.effort_name][0]}"
        " (star: knee" + (f"; ITSE above {ITSE_SHOWN:g} not shown)" if cut else ")"),
        fontsize=9,
    )
    fig.tight_layout()
    return _save(fig, stem)

"""Figures of a league's report (PNG): each law's score with its interval, the law x
condition heatmap of the score, score against peak T/W (one point per law and tuner seed)
and every law's median-seed flight on the hardest condition (x-y path and reference).

They read a league result by its fields only (rendering imports no study)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Union

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..engine import SimResult  # noqa: E402
from .league_tables import law_cell, score_label  # noqa: E402

PathLike = Union[str, Path]
DPI = 120


def _save(fig: Any, stem: PathLike) -> list[Path]:
    p = Path(stem).with_suffix(".png")
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=DPI)
    plt.close(fig)
    return [p]


def _colors(laws: list[str]) -> dict[str, Any]:
    cmap = plt.get_cmap("tab10")
    return {law: cmap(i % 10) for i, law in enumerate(laws)}


def _finite(v: float, fallback: float) -> float:
    return v if math.isfinite(v) else fallback


def score_figure(result: Any, stem: PathLike) -> list[Path]:
    """Each law's median score and its bootstrap 95 % interval, in rank order."""
    laws = list(result.laws)
    fig, ax = plt.subplots(figsize=(max(4.0, 0.9 * len(laws) + 2), 3.8))
    x = np.arange(len(laws))
    med = np.array([s.score for s in laws], dtype=float)
    lo = np.array([_finite(s.score - s.score_low, 0.0) for s in laws])
    hi = np.array([_finite(s.score_high - s.score, 0.0) for s in laws])
    ax.errorbar(x, med, yerr=[np.maximum(lo, 0), np.maximum(hi, 0)], fmt="o", capsize=4)
    ax.set_xticks(x, [f"{s.rank}. {law_cell(s.law)}" for s in laws])
    ax.set_ylabel(score_label(result.definition))
    ax.set_title(
        f"League {result.definition['protocol']}: median score over tuner seeds, 95 % interval",
        fontsize=9,
    )
    ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    return _save(fig, stem)


def heatmap_figure(result: Any, stem: PathLike) -> list[Path]:
    """The median score of each law (rows, rank order) on each test condition (columns)."""
    laws = [s.law for s in result.laws]
    tests = list(result.tests)
    cells = {(c.law, c.test): c.score for c in result.cells}
    grid = np.array([[cells.get((law, t), math.nan) for t in tests] for law in laws], float)
    fig, ax = plt.subplots(figsize=(max(4.5, 1.3 * len(tests) + 2.5), 0.5 * len(laws) + 2))
    im = ax.imshow(np.ma.masked_invalid(grid), cmap="viridis_r", aspect="auto")
    ax.set_xticks(range(len(tests)), tests, rotation=30, ha="right")
    ax.set_yticks(range(len(laws)), [law_cell(law) for law in laws])
    for i in range(len(laws)):
        for j in range(len(tests)):
            if math.isfinite(grid[i, j]):
                ax.text(j, i, f"{grid[i, j]:.3g}", ha="center", va="center", fontsize=8,
                        color="w" if grid[i, j] > np.nanmean(grid) else "k")  # fmt: skip
    fig.colorbar(im, ax=ax, label="median " + score_label(result.definition))
    ax.set_title("Score per law and test condition", fontsize=9)
    fig.tight_layout()
    return _save(fig, stem)


def tradeoff_figure(result: Any, stem: PathLike) -> list[Path]:
    """Score against mean peak T/W: one point per (law, tuner seed)."""
    laws = [s.law for s in result.laws]
    colors = _colors(laws)
    fig, ax = plt.subplots(figsize=(5.6, 4.0))
    for law in laws:
        pts = [(s.peak_tw, s.score) for s in result.seeds if s.law == law]
        if pts:
            xs, ys = zip(*pts)
            ax.scatter(xs, ys, color=colors[law], label=law_cell(law), s=28)
    ax.set_xlabel("mean peak T/W over the test flights")
    ax.set_ylabel(score_label(result.definition))
    ax.set_title("Score against peak thrust-to-weight, one point per tuner seed", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, stem)


def _frame(ax: Any, ref: np.ndarray) -> None:
    """Axes around the reference (a margin of half its extent, 1 m at least): a flight that
    diverged leaves the frame instead of shrinking the others to a dot."""
    lo, hi = ref.min(axis=0), ref.max(axis=0)
    margin = max(1.0, 0.5 * float(np.max(hi - lo)))
    ax.set_xlim(lo[0] - margin, hi[0] + margin)
    ax.set_ylim(lo[1] - margin, hi[1] + margin)


def hardest_figure(runs: Mapping[str, SimResult], title: str, stem: PathLike) -> list[Path]:
    """Each law's flight (x-y path) against the reference, one line per law."""
    fig, ax = plt.subplots(figsize=(5.6, 5.0))
    colors = _colors(list(runs))
    first = next(iter(runs.values()), None)
    if first is not None and len(first.reference):
        ax.plot(first.reference[:, 0], first.reference[:, 1], "k--", lw=1.2, label="reference")
    for law, res in runs.items():
        if len(res.state):
            end = "" if res.status == "ok" else f" ({res.status} at {res.t_end:.3g} s)"
            ax.plot(res.state[:, 0], res.state[:, 1], color=colors[law], lw=1.2,
                    label=law_cell(law) + end)  # fmt: skip
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if first is not None and len(first.reference):
        _frame(ax, first.reference[:, :2])
    ax.set_aspect("equal", adjustable="box")
    ax.set_title(title, fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, stem)

"""Figures of the experiments (matplotlib, Agg backend): Figures 4 and 5 (the five
controllers overlaid on x(t), y(t), z(t) and the 3-D spiral), each controller's tracking
errors and U1..U4, and the Monte Carlo box plot. Each is saved as PNG and PDF.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Union

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..engine import CONTROLLERS, SimResult  # noqa: E402
from ..metrics import verdict  # noqa: E402
from ..results import PAPER_ITSE, MonteCarloResult  # noqa: E402

PathLike = Union[str, Path]
FORMATS = ("png", "pdf")

#: One colour per controller, the same in every figure.
COLORS = dict(
    zip(
        CONTROLLERS,
        ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown"),
    )
)


def _save(fig: plt.Figure, stem: PathLike, dpi: int = 120) -> list[Path]:
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    for ext in FORMATS:
        p = stem.with_name(f"{stem.name}.{ext}")
        # A fixed creation date keeps the PDF bytes reproducible.
        meta = {"CreationDate": None} if ext == "pdf" else {}
        fig.savefig(p, dpi=dpi, metadata=meta)
        paths.append(p)
    plt.close(fig)
    return paths


def _label(res: SimResult) -> str:
    v = verdict(res.status, res.itse, res.t_end, res.reason)
    return (
        f"{res.controller.upper()} (ITSE {v})"
        if res.status == "ok"
        else f"{res.controller.upper()} ({v})"
    )


def _limits(ref: np.ndarray, stable: list[np.ndarray]) -> tuple[float, float]:
    # Axis limits from the reference and the stable runs, so that a diverged run (which
    # may fly off by 100 m before it is stopped) does not squash everything else.
    vals = [ref] + stable
    lo = min(float(np.min(v)) for v in vals)
    hi = max(float(np.max(v)) for v in vals)
    pad = 0.08 * max(hi - lo, 1.0)
    return lo - pad, hi + pad


def overlay_figure(runs: Mapping[str, SimResult], stem: PathLike, title: str = "") -> list[Path]:
    """Figure 4/5: (a) x(t), (b) y(t), (c) z(t) with the reference, (d) the 3-D trajectory,
    all controllers overlaid. A diverged run is drawn up to where it stopped, marked x."""
    if not runs:
        raise ValueError("runs: need at least one run")
    first = max(runs.values(), key=lambda r: len(r.t))
    fig = plt.figure(figsize=(13, 8), constrained_layout=True)
    grid = fig.add_gridspec(3, 2, width_ratios=(1.1, 1))
    for i, name in enumerate("xyz"):
        ax = fig.add_subplot(grid[i, 0])
        ax.plot(first.t, first.reference[:, i], "k--", lw=1.2, label="reference")
        for c, res in runs.items():
            ax.plot(res.t, res.state[:, i], color=COLORS.get(c), lw=1.1, label=_label(res))
            if res.status != "ok" and len(res.t):
                ax.plot(res.t[-1], res.state[-1, i], "x", color=COLORS.get(c), ms=8, mew=2)
        stable = [r.state[:, i] for r in runs.values() if r.status == "ok" and len(r.t)]
        ax.set_ylim(*_limits(first.reference[:, i], stable))
        ax.set_xlim(0, first.t[-1] if len(first.t) else 1)
        ax.set_ylabel(f"{name} (m)")
        ax.set_title(f"({'abc'[i]}) {name}-position", fontsize=10, loc="left")
        ax.grid(alpha=0.3)
    ax.set_xlabel("t (s)")
    ax3 = fig.add_subplot(grid[:, 1], projection="3d")
    ax3.plot(*first.reference[:, :3].T, "k--", lw=1.2, label="reference")
    for c, res in runs.items():
        s = res.state[:, :3]
        if res.status != "ok":
            # Keep the 3-D box readable: draw a diverged run only while near the spiral.
            near = np.all(np.abs(s - res.reference[:, :3]) < 5.0, axis=1)
            cut = int(np.argmin(near)) if not near.all() else len(near)
            s = s[:cut]
        if len(s):
            ax3.plot(*s.T, color=COLORS.get(c), lw=1.1, label=_label(res))
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("z (m)")
    ax3.set_box_aspect(None, zoom=0.88)  # room for the z label
    ax3.set_title("(d) 3-D trajectory", fontsize=10, loc="left")
    ax3.legend(loc="upper left", fontsize=8)
    if title:
        fig.suptitle(title)
    return _save(fig, stem)


def controller_figure(res: SimResult, stem: PathLike) -> list[Path]:
    """One controller's tracking errors (position in m, attitude in deg) and U1..U4 over time."""
    fig = plt.figure(figsize=(12, 8), constrained_layout=True)
    grid = fig.add_gridspec(4, 2)
    ax = fig.add_subplot(grid[0:2, 0])
    for i, name in enumerate("xyz"):
        ax.plot(res.t, res.errors[:, i], lw=1, label=f"e_{name}")
    ax.set_ylabel("position error (m)")
    ax.legend(fontsize=8, ncol=3)
    ax.grid(alpha=0.3)
    ax = fig.add_subplot(grid[2:4, 0])
    for i, name in enumerate(("phi", "theta", "psi")):
        ax.plot(res.t, np.degrees(res.errors[:, 3 + i]), lw=1, label=f"e_{name}")
    ax.set_ylabel("attitude error (deg)")
    ax.set_xlabel("t (s)")
    ax.legend(fontsize=8, ncol=3)
    ax.grid(alpha=0.3)
    units = ("N", "N m", "N m", "N m")
    for i in range(4):
        ax = fig.add_subplot(grid[i, 1])
        ax.plot(res.t, res.U[:, i], color=COLORS.get(res.controller), lw=1)
        ax.set_ylabel(f"U{i + 1} ({units[i]})")
        ax.grid(alpha=0.3)
    ax.set_xlabel("t (s)")
    fig.suptitle(
        f"{res.controller.upper()}, {res.scenario}: tracking errors and control inputs "
        f"- {_label(res)}"
    )
    return _save(fig, stem, dpi=100)


def boxplot_figure(result: MonteCarloResult, stem: PathLike) -> list[Path]:
    """ITSE over the disturbance seeds per controller (stable runs; log scale), the number
    of unstable runs above each box and the paper's Table 4 value as a star."""
    fig, ax = plt.subplots(figsize=(8, 5), constrained_layout=True)
    names = [r.controller for r in result.rows]
    data = [r.stable_itse for r in result.rows]
    pos = np.arange(1, len(names) + 1)
    nonempty = [(p, d) for p, d in zip(pos, data) if d.size]
    if nonempty:
        bp = ax.boxplot(
            [d for _, d in nonempty],
            positions=[p for p, _ in nonempty],
            widths=0.55,
            patch_artist=True,
            showfliers=True,
        )
        for patch, (p, _) in zip(bp["boxes"], nonempty):
            patch.set_facecolor(COLORS.get(names[p - 1], "lightgray"))
            patch.set_alpha(0.45)
    paper_label = True
    for p, c in zip(pos, names):
        v = PAPER_ITSE["robust"].get(c)
        if v is not None:
            ax.plot(p, v, "*", color="k", ms=11, label="paper, Table 4" if paper_label else None)
            paper_label = False
    ax.set_yscale("log")
    ax.set_xticks(pos)
    ax.set_xticklabels([c.upper() for c in names])
    ymax = ax.get_ylim()[1]
    for p, r in zip(pos, result.rows):
        ax.text(
            p,
            ymax,
            f"unstable {r.n_unstable}/{len(r.seeds)}",
            ha="center",
            va="bottom",
            fontsize=8,
            color="firebrick" if r.n_unstable else "dimgray",
        )
    ax.set_ylabel("ITSE (stable runs)")
    ax.set_title(
        f"Monte Carlo: {result.scenario} scenario over {len(result.seeds)} disturbance seeds",
        pad=18,
    )
    ax.grid(alpha=0.3, axis="y", which="both")
    if not paper_label:
        ax.legend(loc="lower right", fontsize=8)
    return _save(fig, stem)

"""The map figures (matplotlib, PNG and PDF): a heatmap of one controller's worst ITSE
(log colour, one scale for every controller of the result; unstable cells grey) with the
stability boundary as a contour, and an overlay of every controller's boundary. The
paper's operating point is marked with a star, the base scenario with a cross."""

from __future__ import annotations

from pathlib import Path
from typing import Union

import numpy as np

from ..results.maps import MapAxis, MapResult
from .figures import COLORS, _save, plt

PathLike = Union[str, Path]


def _edges(a: MapAxis) -> np.ndarray:
    """Cell edges around the grid values: midpoints (geometric on a log axis)."""
    v = np.asarray(a.values, dtype=float)
    if len(v) == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = np.sqrt(v[:-1] * v[1:]) if a.log else 0.5 * (v[:-1] + v[1:])
    first = v[0] ** 2 / mid[0] if a.log else 2 * v[0] - mid[0]
    last = v[-1] ** 2 / mid[-1] if a.log else 2 * v[-1] - mid[-1]
    return np.concatenate([[first], mid, [last]])


def _axis_label(a: MapAxis, result: MapResult) -> str:
    mass = result.provenance.get("base_mass")
    unit = f"x {mass:g} kg" if a.name == "mass" and isinstance(mass, (int, float)) else a.unit
    return f"{a.label} ({unit})"


def _frame(axes, result: MapResult) -> None:
    from matplotlib.ticker import FormatStrFormatter, LogLocator, NullFormatter

    for a, which in ((result.x, axes.xaxis), (result.y, axes.yaxis)):
        if a.log:
            (axes.set_xscale if which is axes.xaxis else axes.set_yscale)("log")
            which.set_major_locator(LogLocator(base=2.0))  # 0.25, 0.5, 1, 2, 4: ratios
            which.set_major_formatter(FormatStrFormatter("%g"))
            which.set_minor_formatter(NullFormatter())
    e_x, e_y = _edges(result.x), _edges(result.y)
    axes.set_xlim(e_x[0], e_x[-1])
    axes.set_ylim(e_y[0], e_y[-1])
    axes.set_xlabel(_axis_label(result.x, result))
    axes.set_ylabel(_axis_label(result.y, result))


def _boundary(axes, result: MapResult, stable: np.ndarray, color: str, label: str | None):
    """The 0.5 level of the stable indicator between cell centres: the boundary. None when
    the grid is all stable or all unstable (there is no boundary to draw)."""
    if stable.all() or not stable.any() or min(stable.shape) < 2:
        return None
    return axes.contour(
        np.asarray(result.x.values), np.asarray(result.y.values), stable.astype(float),
        levels=[0.5], colors=[color], linewidths=2.0,
    )  # fmt: skip


def _marks(axes, result: MapResult) -> None:
    if result.x.paper is not None and result.y.paper is not None:
        axes.plot([result.x.paper], [result.y.paper], "*", ms=15, mfc="gold", mec="k",
                  label="paper's operating point", zorder=5)  # fmt: skip
    base = (result.x.base, result.y.base)
    if np.all(np.isfinite(base)) and base != (result.x.paper, result.y.paper):
        axes.plot(*base, "x", ms=9, color="k", label="base scenario", zorder=5)


def _itse_limits(result: MapResult) -> tuple[float, float]:
    vals = np.concatenate([m.itse[np.isfinite(m.itse) & (m.itse > 0)] for m in result.maps])
    if vals.size == 0:
        return 1e-3, 1.0
    lo, hi = float(vals.min()), float(vals.max())
    return lo, max(hi, lo * 10)


def heatmap_figure(result: MapResult, controller: str, stem: PathLike) -> list[Path]:
    """``stem``.png and .pdf: ``controller``'s worst ITSE over the grid, its boundary."""
    from matplotlib.colors import LogNorm
    from matplotlib.lines import Line2D

    m = result.map(controller)
    fig, axes = plt.subplots(figsize=(6.4, 5.6))
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.8")
    data = np.ma.masked_invalid(np.where(m.stable, m.itse, np.nan))
    lo, hi = _itse_limits(result)
    mesh = axes.pcolormesh(_edges(result.x), _edges(result.y), data, cmap=cmap,
                           norm=LogNorm(lo, hi), shading="flat")  # fmt: skip
    fig.colorbar(mesh, ax=axes, label=f"worst ITSE over {len(result.seeds)} seeds (stable cells)")
    _boundary(axes, result, m.stable, "w", None)
    _frame(axes, result)
    _marks(axes, result)
    handles = [
        Line2D([], [], color="w", lw=2, label="stability boundary"),
        Line2D([], [], color="0.8", lw=8, label="unstable (some seed diverges)"),
    ]
    h, _ = axes.get_legend_handles_labels()
    leg = axes.legend(handles=h + handles, loc="upper center", bbox_to_anchor=(0.5, -0.13),
                      ncol=3, fontsize=8, frameon=True)  # fmt: skip
    leg.get_frame().set_facecolor("0.6")
    axes.set_title(
        f"{controller.upper()}: {result.x.name} x {result.y.name} from {result.scenario} "
        f"({100 * m.stable_fraction:.0f} % of cells stable)",
        fontsize=10,
    )
    fig.tight_layout()
    return _save(fig, stem)


def overlay_figure(result: MapResult, stem: PathLike) -> list[Path]:
    """``stem``.png and .pdf: every controller's stability boundary on one grid (each
    stable on the side of the base scenario)."""
    from matplotlib.lines import Line2D

    fig, axes = plt.subplots(figsize=(8.0, 5.0))
    handles = []
    for m in result.maps:
        color = COLORS.get(m.controller, "tab:gray")
        drawn = _boundary(axes, result, m.stable, color, m.controller)
        note = (
            "" if drawn is not None else (" (all stable)" if m.stable.all() else " (none stable)")
        )
        handles.append(Line2D([], [], color=color, lw=2, label=f"{m.controller.upper()}{note}"))
    _frame(axes, result)
    _marks(axes, result)
    h, _ = axes.get_legend_handles_labels()
    axes.legend(handles=handles + h, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)
    axes.grid(True, alpha=0.3, which="both")
    axes.set_title(
        f"Stability boundaries from {result.scenario} ({len(result.seeds)} seeds, worst "
        "case)\neach law stable on the side of the paper's point",
        fontsize=10,
    )
    fig.tight_layout()
    return _save(fig, stem)

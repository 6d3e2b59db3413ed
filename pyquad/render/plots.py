"""Figures of runs (matplotlib, no screen needed)."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ..engine import SimResult  # noqa: E402
from ..fileio import atomic_write_bytes  # noqa: E402


def plot_run(res: SimResult, path: str | Path) -> Path:
    """x, y, z against the reference, the 3-D path, the six errors and U1..U4 of one run."""
    path = Path(path)
    fig = plt.figure(figsize=(12, 9), constrained_layout=True)
    grid = fig.add_gridspec(3, 3)
    for i, label in enumerate("xyz"):
        ax = fig.add_subplot(grid[i, 0])
        ax.plot(res.t, res.reference[:, i], "k--", lw=1, label="reference")
        ax.plot(res.t, res.state[:, i], lw=1.2, label=res.controller)
        ax.set_ylabel(f"{label} (m)")
        if i == 0:
            ax.legend(loc="best", fontsize=8)
    ax.set_xlabel("t (s)")
    ax3 = fig.add_subplot(grid[0:2, 1], projection="3d")
    ax3.plot(*res.reference[:, :3].T, "k--", lw=1)
    ax3.plot(*res.state[:, :3].T, lw=1.2)
    ax3.set_xlabel("x")
    ax3.set_ylabel("y")
    ax3.set_zlabel("z")
    ax = fig.add_subplot(grid[2, 1])
    for i, label in enumerate(("x", "y", "z", "phi", "theta", "psi")):
        ax.plot(res.t, res.errors[:, i], lw=1, label=f"e_{label}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("error")
    ax.legend(fontsize=7, ncol=3)
    panels = (("U1 (N)", (0,)), ("U2 (N m)", (1,)), ("U3, U4 (N m)", (2, 3)))
    for i, (label, columns) in enumerate(panels):
        ax = fig.add_subplot(grid[i, 2])
        for c in columns:
            ax.plot(res.t, res.U[:, c], lw=1, label=f"U{c + 1}")
        if len(columns) > 1:
            ax.legend(fontsize=8)
        ax.set_ylabel(label)
    ax.set_xlabel("t (s)")
    status = res.status if res.status == "ok" else f"{res.status} at {res.t_end:g} s"
    fig.suptitle(f"{res.controller.upper()} - {res.scenario}: ITSE {res.itse:.4g} ({status})")
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    try:
        fig.savefig(buf, dpi=110, format=path.suffix.lstrip(".").lower() or None)
    finally:
        plt.close(fig)
    return atomic_write_bytes(path, buf.getvalue())

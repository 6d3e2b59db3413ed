"""Figures of the optimizer study (PNG and PDF): convergence (median best cost against
evaluations with the interquartile band), runtime distributions (COCO-style ECDF of the
evaluations to reach the targets, aggregated over targets) and the final costs' box plot."""

from __future__ import annotations

from pathlib import Path
from typing import Union

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ..results.optstudy import ECDF_DELTAS, ControllerStudy  # noqa: E402
from .figures import _save  # noqa: E402

PathLike = Union[str, Path]

#: One colour per optimizer, the same in every figure.
OPT_COLORS = {
    "fpa-ga": "tab:red",
    "fpa": "tab:orange",
    "ga": "tab:olive",
    "cma": "tab:blue",
    "de": "tab:green",
    "random": "tab:gray",
}


def _title(study: ControllerStudy, what: str, case: str) -> str:
    return f"{study.controller.upper()} ({case}): {what}"


def convergence_figure(study: ControllerStudy, stem: PathLike, case: str) -> list[Path]:
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for o in study.optimizers:
        q25, q50, q75 = study.convergence[o]
        c = OPT_COLORS.get(o)
        ax.plot(study.grid, q50, color=c, label=o, lw=1.5)
        ax.fill_between(study.grid, q25, q75, color=c, alpha=0.2, lw=0)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("evaluations")
    ax.set_ylabel("best cost so far (ITSE)")
    ax.set_title(_title(study, "median and interquartile band over seeds", case), fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, stem)


def runtime_figure(study: ControllerStudy, stem: PathLike, case: str) -> list[Path]:
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for o in study.optimizers:
        ax.step(study.grid, study.runtime[o], where="post", color=OPT_COLORS.get(o), label=o)
    ax.set_xscale("log")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("evaluations")
    ax.set_ylabel("fraction of (run, target) pairs reached")
    lo, hi = min(ECDF_DELTAS), max(ECDF_DELTAS)
    ax.set_title(
        _title(study, f"runtime ECDF, {len(ECDF_DELTAS)} targets f*(1+d), d={hi:g}..{lo:g}", case),
        fontsize=9,
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    return _save(fig, stem)


def finals_figure(study: ControllerStudy, stem: PathLike, case: str) -> list[Path]:
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    data = [study.finals[o] for o in study.optimizers]
    ax.boxplot(data, showfliers=True)
    ax.set_xticks(range(1, len(data) + 1), study.optimizers)
    for i, d in enumerate(data, start=1):
        ax.plot([i] * len(d), d, ".", color=OPT_COLORS.get(study.optimizers[i - 1]), alpha=0.6)
    ax.set_yscale("log")
    ax.set_ylabel("final best cost (ITSE)")
    ax.set_title(_title(study, "final costs over seeds", case), fontsize=9)
    ax.grid(True, axis="y", which="both", alpha=0.3)
    fig.tight_layout()
    return _save(fig, stem)

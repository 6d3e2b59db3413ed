"""The files a finished tuning run leaves in its directory: ``gains.json`` (with provenance),
``history.csv``, ``metadata.json`` and, when asked for, ``convergence.png``. All are written
into a staging directory first and renamed into place together, so a failure (a full disk, a
figure that cannot be drawn) leaves the earlier files as they were and no temporary file."""

from __future__ import annotations

import csv
import io
import sys
from pathlib import Path
from typing import Any

import numpy as np

from .._core import __version__
from ..engine import simulate
from ..fileio import atomic_write_bytes, dumps_json, staged_directory
from ..gains import save_gains
from .cost import combined_cost
from .options import TuneOptions
from .store import RunState


def write_history(path: Path, history: list[dict]) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["generation", "evaluations", "best", "median"])
    for h in history:
        w.writerow([h["generation"], h["evaluations"], repr(h["best"]), repr(h["median"])])
    atomic_write_bytes(path, buf.getvalue().encode())


def plot_convergence(history: list[dict], path: Path, title: str = "") -> Path:
    """Best and median population cost (log scale) against evaluations, as PNG."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    ev = [h["evaluations"] for h in history]
    fig = Figure(figsize=(6.4, 4.0), dpi=120)
    ax = fig.add_subplot()
    ax.semilogy(ev, [h["best"] for h in history], label="best")
    ax.semilogy(ev, [h["median"] for h in history], label="median", alpha=0.7)
    ax.set_xlabel("evaluations")
    ax.set_ylabel("ITSE (penalty if diverged)")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    atomic_write_bytes(path, buf.getvalue())
    return path


def check_runs(opts: TuneOptions, best_x: np.ndarray) -> tuple[dict[str, Any], dict[str, Any]]:
    """The best gains flown again in every scenario: the ``check`` of ``metadata.json`` and,
    for several scenarios, the per-scenario keys of ``gains.json`` and ``metadata.json``."""
    checks = {
        name: simulate(
            opts.controller,
            best_x,
            name,
            opts.duration,
            opts.dt,
            opts.seed,
            max_rotor_speed=opts.max_rotor_speed,
        )
        for name in opts.scenarios
    }
    check = checks[opts.scenarios[0]]
    check_doc: dict[str, Any] = {"itse": check.itse, "cost": check.cost, "status": check.status}
    by_scenario: dict[str, Any] = {}
    if len(opts.scenarios) > 1:
        statuses = [c.status for c in checks.values()]
        check_doc = {
            "itse": float(sum(c.itse for c in checks.values())),
            "cost": combined_cost(
                [c.cost for c in checks.values()], [st == "diverged" for st in statuses]
            ),
            "status": "ok" if all(st == "ok" for st in statuses) else "diverged",
            "by_scenario": {n: {"itse": c.itse, "status": c.status} for n, c in checks.items()},
        }
        by_scenario = {
            "scenarios": list(opts.scenarios),
            "itse_by_scenario": {n: c.itse for n, c in checks.items()},
            "status_by_scenario": {n: c.status for n, c in checks.items()},
        }
    return check_doc, by_scenario


def metadata(
    opts: TuneOptions,
    settings: dict[str, Any],
    state: RunState,
    best_cost: float,
    checked: tuple[dict[str, Any], dict[str, Any]],
    wall: float,
) -> dict[str, Any]:
    """The document of ``metadata.json``: settings, budget, executor, speed, versions."""
    check_doc, by_scenario = checked
    counters = state.counters
    steps_saved = 1.0 - counters["rk4_steps"] / max(counters["rk4_steps_full"], 1)
    return {
        "controller": opts.controller,
        "scenario": opts.scenario,
        **by_scenario,
        "optimizer": opts.optimizer,
        "optimizer_settings": settings["optimizer_settings"],
        "seed": opts.seed,
        "duration": opts.duration,
        "dt": opts.dt,
        "max_rotor_speed": opts.max_rotor_speed,
        "population": opts.population,
        "iterations": opts.iterations,
        "generations": len(state.history),
        "evaluations": counters["evaluations"],
        "evaluations_rule": "initial population + iterations x population",
        "early_abandon": opts.early_abandon,
        "workers": opts.workers,
        "executor": opts.executor,
        "best_itse": best_cost,
        "check": check_doc,
        "rk4_steps": counters["rk4_steps"],
        "abandoned_runs": counters["abandoned"],
        "diverged_runs": counters["diverged"],
        "rk4_steps_saved_at_most": steps_saved,
        "wall_time": wall,
        "evaluations_per_second": counters["evaluations"] / max(wall, 1e-9),
        "version": __version__,
        "command": opts.command,
        "python": sys.version.split()[0],
        "numpy": np.__version__,
    }


def write_outputs(
    opts: TuneOptions,
    settings: dict[str, Any],
    state: RunState,
    best: tuple[np.ndarray, float],
    wall: float,
) -> None:
    """gains.json, history.csv, metadata.json and, with ``opts.plot``, convergence.png of the
    finished run."""
    best_x, best_cost = best
    checked = check_runs(opts, best_x)
    check_doc, by_scenario = checked
    meta = metadata(opts, settings, state, best_cost, checked, wall)
    # The gains file records what the scalar reference engine gives these gains (as every
    # table and `simulate` will); the search's own value, from the batched engine, is
    # metadata's best_itse. The engines agree bit for bit, so the two are equal.
    shipped = (best_x, check_doc.get("cost", best_cost))
    with staged_directory(opts.run_dir) as stage:
        _write_all(stage, opts, state, shipped, check_doc["status"], by_scenario, meta, wall)


def _write_all(
    run_dir: Path,
    opts: TuneOptions,
    state: RunState,
    best: tuple[np.ndarray, float],
    status: str,
    by_scenario: dict[str, Any],
    meta: dict[str, Any],
    wall: float,
) -> None:
    best_x, best_cost = best
    save_gains(
        run_dir / "gains.json",
        opts.controller,
        best_x,
        itse=best_cost,
        status=status,
        scenario=opts.scenario,
        **by_scenario,
        seed=opts.seed,
        optimizer=opts.optimizer,
        population=opts.population,
        iterations=opts.iterations,
        evaluations=state.counters["evaluations"],
        wall_time=wall,
        duration=opts.duration,
        dt=opts.dt,
        max_rotor_speed=opts.max_rotor_speed,
        version=__version__,
        command=opts.command,
    )
    write_history(run_dir / "history.csv", state.history)
    limit = opts.max_rotor_speed
    if opts.plot:  # asked for: matplotlib's import and savefig outlast a short tune
        plot_convergence(
            state.history,
            run_dir / "convergence.png",
            f"{opts.controller}, {opts.optimizer}, {opts.scenario}"
            + ("" if limit is None else f", rotors <= {limit:.0f} rad/s")
            + f": best {best_cost:.4g}",
        )
    text = dumps_json(meta, indent=2) + "\n"  # as json.dumps, but never NaN or Infinity
    atomic_write_bytes(run_dir / "metadata.json", text.encode())

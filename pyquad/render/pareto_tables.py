"""The files of ``quadbench pareto``: one controller's front (CSV, JSON, one gains file per
point, the knee's gains, the figure) and the effort-budget table of several fronts
(Markdown, CSV, LaTeX, JSON)."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any, Union

from ..fileio import atomic_write_bytes, dumps_json, moved, staged_directory
from ..gains import gains_document, save_gains
from ..results.pareto import EFFORT_LABELS, FrontsResult, ParetoFront
from .tables import Table, _beyond_note, _num, controller_cell, write_table

PathLike = Union[str, Path]

FRONT_STEM = "front"
FRONTS_STEM = "fronts"
BUDGET_STEM = "fronts_budgets"


def _point_name(i: int) -> str:
    return f"points/point_{i:03d}.json"


def _provenance(front: ParetoFront, i: int) -> dict[str, Any]:
    return {
        "itse": float(front.itse[i]),
        "effort": {front.effort_name: float(front.effort[i])},
        "scenario": front.scenario,
        "source": "quadbench pareto",
        "point": i,
        "knee": i == front.knee,
        "seed": front.seed,
        "command": front.settings.get("command"),
        "version": front.settings.get("version"),
    }


def front_csv(front: ParetoFront) -> str:
    """One row per point: its objectives, its gains file and every gain (full precision)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["point", "itse", front.effort_name, "knee", "gains_file", *front.param_names])
    for i in range(len(front)):
        w.writerow(
            [i, repr(float(front.itse[i])), repr(float(front.effort[i])), int(i == front.knee)]
            + [_point_name(i)]
            + [repr(float(v)) for v in front.gains[i]]
        )
    return buf.getvalue()


def front_json(front: ParetoFront, controller: Any) -> dict[str, Any]:
    """The front with provenance; each of ``points`` is a gains document (loadable as one)."""
    d = front.as_dict()
    d["points"] = [
        gains_document(controller, g, **_provenance(front, i)) for i, g in enumerate(front.gains)
    ]
    return d


def write_front(
    front: ParetoFront, controller: Any, out_dir: PathLike, *, figures: bool = True
) -> list[Path]:
    """front.csv, front.json, points/point_NNN.json, knee.json (gains files) and, with
    ``figures``, front.png/.pdf into ``out_dir``, renamed into place together."""
    out = Path(out_dir)
    with staged_directory(out) as stage:
        paths = [
            atomic_write_bytes(stage / f"{FRONT_STEM}.csv", front_csv(front).encode()),
            atomic_write_bytes(
                stage / f"{FRONT_STEM}.json",
                (dumps_json(front_json(front, controller), indent=1) + "\n").encode(),
            ),
        ]
        for i, g in enumerate(front.gains):
            path = stage / _point_name(i)
            paths.append(save_gains(path, controller, g, **_provenance(front, i)))
        if len(front):
            k = front.knee
            paths.append(
                save_gains(stage / "knee.json", controller, front.gains[k], **_provenance(front, k))
            )
        if figures:
            from .pareto_figures import front_figure  # matplotlib only when drawn

            paths += front_figure(front, stage / FRONT_STEM)
    return moved(paths, stage, out)


def _budget_heading(b: float, unit: str) -> str:
    return "unlimited" if math.isinf(b) else f"<= {b:g}" + ("" if unit == "-" else f" {unit}")


def budget_table(result: FrontsResult) -> Table:
    """The best ITSE each controller reaches within each effort budget."""
    label, unit = EFFORT_LABELS[result.effort_name]
    heads = tuple(_budget_heading(b, unit) for b in result.budgets)
    rows, raw = [], []
    for c, values in result.table():
        rows.append((controller_cell(c), *(("-" if v is None else _num(v)) for v in values)))
        raw.append((c, *("" if v is None else repr(v) for v in values)))
    ranking = []
    for b in result.budgets:
        order = result.ranking(b)
        ranking.append(f"{_budget_heading(b, unit)}: " + (" < ".join(order) or "none"))
    f0 = result.fronts[0] if result.fronts else None
    budget_txt = "" if f0 is None else f"population {f0.population} x {f0.generations + 1}, "
    notes = (
        f"Best ITSE among all stable points evaluated with {label} within the budget "
        '("-": no stable point within it); NSGA-II, ' + budget_txt + "seed "
        f"{'-' if f0 is None else f0.seed}.",
        "Ranking (best first): " + "; ".join(ranking) + ".",
        *result.notes,
    ) + _beyond_note(tuple(f.controller for f in result.fronts))
    return Table(
        f"Best ITSE within {label} budgets, {result.scenario} scenario",
        ("Controller", *heads),
        tuple(rows),
        ("controller", *(f"budget_{'inf' if math.isinf(b) else f'{b:g}'}" for b in result.budgets)),
        tuple(raw),
        notes,
        label=f"tab:pareto_{result.scenario}",
    )


def write_fronts(result: FrontsResult, out_dir: PathLike, *, figures: bool = True) -> list[Path]:
    """fronts_budgets.md/.csv/.tex/.json and, with ``figures``, the overlay fronts.png/.pdf
    into ``out_dir``."""
    out = Path(out_dir)
    with staged_directory(out) as stage:
        paths = write_table(budget_table(result), stage / BUDGET_STEM)
        text = dumps_json(result.as_dict(), indent=1) + "\n"
        paths.append(atomic_write_bytes(stage / f"{BUDGET_STEM}.json", text.encode()))
        if figures:
            from .pareto_figures import fronts_figure

            paths += fronts_figure(result, stage / FRONTS_STEM)
    return moved(paths, stage, out)

"""The map's files: per controller ``map_<ctrl>.json`` (the grid, stability and worst
ITSE, with provenance) and ``map_<ctrl>.csv`` (one line per cell), the summary table
``map_summary`` (md, csv, tex) and, with figures, ``map_<ctrl>.png`` / ``.pdf`` (heatmaps)
and ``map_overlay.png`` / ``.pdf``; all renamed into place together."""

from __future__ import annotations

import csv
import io
from dataclasses import replace
from pathlib import Path
from typing import Union

from ..fileio import atomic_write_bytes, dumps_json, moved, staged_directory
from ..results.maps import MapResult
from ..safe_read import MAX_RESULT_BYTES, read_json
from .tables import Table, _beyond_note, _num, controller_cell, write_table

PathLike = Union[str, Path]

SUMMARY_STEM = "map_summary"
OVERLAY_STEM = "map_overlay"
CELL_COLUMNS = ("controller", "x_axis", "x", "y_axis", "y", "stable", "worst_itse")
SUMMARY_CSV = (
    "controller",
    "stable_cells",
    "cells",
    "paper_point_stable",
    "paper_point_itse",
    "runs",
)


def map_stem(controller: str) -> str:
    return f"map_{controller}"


def _paper(result: MapResult, controller: str) -> tuple[str, bool | None, float | None]:
    cell = result.paper_cell()
    if cell is None:
        return "off the grid", None, None
    m = result.map(controller)
    ok = bool(m.stable[cell])
    return ("stable" if ok else "unstable"), ok, (float(m.itse[cell]) if ok else None)


def summary_table(result: MapResult) -> Table:
    rows, raw = [], []
    for m in result.maps:
        text, ok, itse = _paper(result, m.controller)
        n = int(m.stable.size)
        rows.append((controller_cell(m.controller), f"{int(m.stable.sum())} / {n} "
                     f"({100 * m.stable_fraction:.0f} %)", text,
                     "-" if itse is None else _num(itse), str(m.runs)))  # fmt: skip
        raw.append((m.controller, int(m.stable.sum()), n, ok, itse, m.runs))
    x, y = result.x, result.y
    caption = (
        f"Robustness map from {result.scenario}: {x.name} {x.values[0]:g}..{x.values[-1]:g} "
        f"x {y.name} {y.values[0]:g}..{y.values[-1]:g}, {len(x.values)} x {len(y.values)} "
        f"cells, {len(result.seeds)} seeds (worst case), {result.duration:g} s runs."
    )
    return Table(
        caption,
        ("Controller", "Stable cells", "Paper's point", "Worst ITSE there", "Runs flown"),
        tuple(rows),
        SUMMARY_CSV,
        tuple(raw),
        result.notes + _beyond_note(result.controllers),
        label="tab:map",
    )


def cells_csv(result: MapResult, controller: str) -> str:
    m = result.map(controller)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CELL_COLUMNS)
    for j, yv in enumerate(result.y.values):
        for i, xv in enumerate(result.x.values):
            ok = bool(m.stable[j, i])
            itse = repr(float(m.itse[j, i])) if ok else ""
            w.writerow(
                (controller, result.x.name, repr(xv), result.y.name, repr(yv), int(ok), itse)
            )
    return buf.getvalue()


def one_controller(result: MapResult, controller: str) -> MapResult:
    return replace(result, maps=(result.map(controller),))


def save_map_json(result: MapResult, path: PathLike) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write_bytes(p, (dumps_json(result.as_dict(), indent=1) + "\n").encode())


def load_map(path: PathLike) -> MapResult:
    """A map JSON file back (ValueError naming the file if it is not one)."""
    d = read_json(path, what="map result", max_bytes=MAX_RESULT_BYTES)  # FileReadError
    try:
        if not isinstance(d, dict) or d.get("kind") != "map":
            raise ValueError(f"kind {d.get('kind') if isinstance(d, dict) else None!r}")
        return MapResult.from_dict(d)
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ValueError(f"{path}: not a map result ({exc})") from None


def write_map(result: MapResult, out_dir: PathLike, *, figures: bool = True) -> list[Path]:
    """Every file of a map result into ``out_dir`` (see the module's docstring)."""
    out = Path(out_dir)
    with staged_directory(out) as stage:
        paths = write_table(summary_table(result), stage / SUMMARY_STEM)
        for c in result.controllers:
            paths.append(save_map_json(one_controller(result, c), stage / f"{map_stem(c)}.json"))
            p = stage / f"{map_stem(c)}.csv"
            p.write_text(cells_csv(result, c))
            paths.append(p)
        if figures:
            from .map_figures import heatmap_figure, overlay_figure  # matplotlib only when drawn

            for c in result.controllers:
                paths += heatmap_figure(result, c, stage / map_stem(c))
            paths += overlay_figure(result, stage / OVERLAY_STEM)
    return moved(paths, stage, out)

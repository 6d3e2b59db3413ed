"""The robustness map (beyond the paper): per controller, stability and worst ITSE on a 2-D
grid of two uncertainties (the margins' axes, every other value the base scenario's).

A cell is stable when every seed's run ends "ok" and its ITSE is the worst over the seeds
(``margin_common.worst_over_seeds``, the margins' predicate). A row of the grid (one value
of y, every value of x) is flown through the ``Evaluator`` in two batches: the first seed
of every cell, then the other seeds of the cells that survived it, so that an unstable
cell costs one run, not K; ``ROW_BLOCK`` rows share their batches. Every run carries the
ITSE threshold no stable run can exceed (``stable_itse_bound``), so a diverging run stops
early without changing any verdict.
After every block of rows the checkpoint is saved (``map_store``); ``resume`` continues
after the last saved row.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from contextlib import nullcontext
from pathlib import Path
from typing import Any

import numpy as np

from ..engine import stable_itse_bound
from ..gains_sets import GainsSet, provenance
from ..names import check_controller, controller_label
from ..parallel import Evaluator
from ..progress import progress_bar
from ..results.maps import ControllerMap, MapAxis, MapResult
from ..scenarios import Scenario
from ..tuning.store import one_writer
from . import map_grid as mg
from . import margin_axes as ax
from .map_store import MapStore
from .margin_common import (
    DEFAULT_MARGIN_SEEDS,
    base_scenario,
    check_seeds,
    check_workers,
)

#: The most runs of a row handed to the Evaluator at once: a row is up to 401 cells x
#: 100,000 seeds, which as one batch (gains, scenarios, seeds) would take some 10 GB.
ROW_CHUNK = 2**16


#: Rows of a map flown together, each pass of their cells one Evaluator batch: a row's
#: first pass alone is only its cells (41 by default), of very different lengths, so a
#: batch of one row leaves lanes and workers idle at its end. The checkpoint is saved after
#: each block of rows; the rows' results do not depend on the block.
ROW_BLOCK = 8


def fly_rows(
    ev: Evaluator,
    gains: np.ndarray,
    rows: Sequence[Sequence[Scenario | None]],
    seeds: Sequence[int],
) -> list[dict[str, Any]]:
    """Rows flown together, each row's result ``stable`` and worst ``itse`` (None where
    unstable) of every cell, and the engine ``runs`` flown for that row; a cell of None is
    known unstable and not flown. The first seed of every cell of every row is
    one batch, then the other seeds of the cells that survived it; the runs go in chunks of
    at most ROW_CHUNK and each cell keeps only whether all its runs ended "ok" and the
    largest ITSE flown (``worst_over_seeds``), so memory does not grow with the seeds."""
    cells = [c for row in rows for c in row]
    owner = [r for r, row in enumerate(rows) for _ in row]
    th = stable_itse_bound(ev.duration)
    all_ok = [c is not None for c in cells]
    worst: list[float | None] = [None] * len(cells)  # max() as worst_over_seeds takes it
    alive = [i for i, c in enumerate(cells) if c is not None]
    runs = [0] * len(rows)
    for batch in (seeds[:1], seeds[1:]):
        pairs = ((i, int(s)) for i in alive for s in batch)
        while todo := list(itertools.islice(pairs, ROW_CHUNK)):
            r = ev.each(
                np.repeat(gains[None, :], len(todo), axis=0),
                [cells[i] for i, _ in todo],
                [s for _, s in todo],
                [th] * len(todo),
            )
            for (i, _), st, v in zip(todo, r.status, r.itse):
                runs[owner[i]] += 1
                all_ok[i] = all_ok[i] and str(st) == "ok"
                w, v = worst[i], float(v)
                worst[i] = v if w is None or v > w else w
        alive = [i for i in alive if all_ok[i]]
    itse = [(0.0 if w is None else w) if ok else None for ok, w in zip(all_ok, worst)]
    out, k = [], 0
    for r, row in enumerate(rows):
        n = len(row)
        out.append({"stable": all_ok[k : k + n], "itse": itse[k : k + n], "runs": runs[r]})
        k += n
    return out


def _row_cells(sc: Scenario, x: MapAxis, y: MapAxis, j: int, columns=None) -> list:
    """Row j's cells: ``mg.cell_scenario`` of each x value at y's j-th, from ``columns`` (the
    base with each x value, ``_columns``) when given, so that they are not made again."""
    columns = _columns(sc, x) if columns is None else columns
    cells = [ax.with_value(col, y.name, y.values[j]) for col in columns]
    return [None if mg.derived_unstable(c) else c for c in cells]


def _columns(sc: Scenario, x: MapAxis) -> list[Scenario]:
    """The base with each of x's values: cell_scenario's first step, the same for every row."""
    return [ax.with_value(sc, x.name, xv) for xv in x.values]


def _settings(entries, sc: Scenario, x: MapAxis, y: MapAxis, seeds, run) -> dict[str, Any]:
    return {
        "controllers": [controller_label(c) for c, _ in entries],
        "gains": {controller_label(c): [float(v) for v in e.gains] for c, e in entries},
        "scenario": sc.name,
        "scenario_data": _plain(sc.data),
        "x": {"name": x.name, "values": list(x.values)},
        "y": {"name": y.name, "values": list(y.values)},
        "seeds": list(seeds),
        "duration": float(run["duration"]),
        "dt": float(run["dt"]),
    }


def _plain(v: Any) -> Any:
    if isinstance(v, Mapping):
        return {str(k): _plain(w) for k, w in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(w) for w in v]
    return v


def _notes(sc: Scenario, x: MapAxis, y: MapAxis) -> tuple[str, ...]:
    notes = [
        f"Stable: every seed's run ends without divergence (worst case); ITSE: the worst "
        f"over the seeds. Axes as in the margins (base {sc.name}).",
    ]
    if x.paper is not None and y.paper is not None:
        notes.append(
            f"Paper's operating point ({mg.PAPER_SCENARIO}: +20 % mass, the paper "
            f"disturbance): {x.name} = {x.paper:g}, {y.name} = {y.paper:g}."
        )
    if "cap" in (x.name, y.name):
        notes.append("A rotor cap at or below the cell plant's hover speed is unstable, not flown.")
    return tuple(notes)


def robustness_map(
    gains_set: GainsSet,
    scenario: Any = "robust",
    *,
    x: str = mg.DEFAULT_X,
    y: str = mg.DEFAULT_Y,
    x_range: tuple[float, float] | None = None,
    y_range: tuple[float, float] | None = None,
    points: int | tuple[int, int] = mg.DEFAULT_POINTS,
    seeds: int | Sequence[int] = DEFAULT_MARGIN_SEEDS,
    duration: float | None = None,
    dt: float | None = None,
    workers: int = 2,
    dask_address: str | None = None,
    checkpoint_dir: Path | str | None = None,
    resume: bool = False,
    progress: bool = False,
    command: str | None = None,
    on_row: Callable[[str, int], None] | None = None,
    make_evaluator: Callable[..., Evaluator] = Evaluator,
) -> MapResult:
    """Every controller's map over ``x`` x ``y`` (names of ``margin_axes.AXES``, two
    different ones) from the base ``scenario``; ranges default to ``map_grid.MAP_RANGES``.
    Every option is checked before anything runs (ValueError naming it). With
    ``checkpoint_dir`` the map is checkpointed there after every block of rows (and resumed
    from it with ``resume``); ``on_row(controller, row)`` is called after each saved row;
    ``make_evaluator`` (``Evaluator``'s arguments) builds what flies the runs."""
    seed_list = check_seeds(seeds)
    check_workers(workers)
    nx, ny = mg.check_points(points)
    if x == y:
        raise ValueError(f"y: {y!r} is the x axis too; allowed: two different axes")
    for c in gains_set:
        check_controller(c)
    sc = base_scenario(scenario, duration, dt)
    xa = mg.plan_axis(sc, x, x_range, nx, "x_range")
    ya = mg.plan_axis(sc, y, y_range, ny, "y_range")
    run = sc.data["run"]
    entries = list(gains_set.items())
    store = None
    if checkpoint_dir is not None:
        store = MapStore(checkpoint_dir, _settings(entries, sc, xa, ya, seed_list, run))
    rows = store.start(resume) if store is not None else {}
    rows = {controller_label(c): list(rows.get(controller_label(c), [])) for c, _ in entries}
    # One writer per checkpoint folder (flock, released when the process ends).
    lock = one_writer(Path(checkpoint_dir), "map") if store is not None else nullcontext()
    cols = _columns(sc, xa)
    with lock:
        total = len(entries) * len(ya.values)
        with progress_bar(total, "map", "row", progress, sum(len(v) for v in rows.values())) as bar:
            for c, e in entries:
                done = rows[controller_label(c)]
                if len(done) == len(ya.values):
                    continue
                with make_evaluator(
                    c, sc, float(run["duration"]), float(run["dt"]), workers=workers,
                    dask_address=dask_address,
                ) as ev:  # fmt: skip
                    for j0 in range(len(done), len(ya.values), ROW_BLOCK):
                        block = range(j0, min(j0 + ROW_BLOCK, len(ya.values)))
                        cells = [_row_cells(sc, xa, ya, j, cols) for j in block]
                        done.extend(fly_rows(ev, np.asarray(e.gains, float), cells, seed_list))
                        if store is not None:
                            store.save(rows)
                        bar.update(len(block))
                        if on_row is not None:
                            for j in block:
                                on_row(controller_label(c), j)
    maps = tuple(
        _controller_map(controller_label(c), rows[controller_label(c)]) for c, _ in entries
    )
    prov = provenance(
        gains_set, command, scenario=sc.name, seeds=list(seed_list), duration=run["duration"],
        dt=run["dt"], x=xa.name, y=ya.name, x_range=[xa.values[0], xa.values[-1]],
        y_range=[ya.values[0], ya.values[-1]], points=[nx, ny],
        itse_threshold=stable_itse_bound(float(run["duration"])),
        base_mass=float(sc.data["plant"]["mass"]),
    )  # fmt: skip
    return MapResult(
        sc.name, float(run["duration"]), float(run["dt"]), seed_list, xa, ya, maps,
        _notes(sc, xa, ya), prov,
    )  # fmt: skip


def _controller_map(label: str, rows: list[dict]) -> ControllerMap:
    stable = np.array([r["stable"] for r in rows], dtype=bool)
    itse = np.array([[math.nan if v is None else float(v) for v in r["itse"]] for r in rows])
    return ControllerMap(
        label, stable, itse.reshape(stable.shape), sum(int(r["runs"]) for r in rows)
    )

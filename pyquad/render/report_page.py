"""``index.html`` of ``quadbench reproduce``: what ``report.md`` says, as one self-contained
page (``render.html``): the tables sortable, the paper's numbers beside ours, the figures
and every law's clip of the flights given embedded, the provenance at the bottom."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Union

from ..engine import SimResult
from ..names import controller_label
from ..results import Budget, MonteCarloResult, ScenarioResult, TuneRecord
from .animation import AnimationSettings, FlightAnimation, animation_bytes
from .files import montecarlo_stems, result_stems
from .html import Gallery, Items, Page, Section, SortableTable, Text, Video, images, write_page
from .report import _provenance
from .tables import controller_cell, montecarlo_table, scenario_table

PathLike = Union[str, Path]

#: The page's clips: small and few frames, so that twelve of them cost seconds, not
#: minutes (a 20 s flight at twice its speed and 8 fps: 80 frames of 320 x 240).
CLIP_WIDTH = 320
CLIP_FPS = 8
CLIP_SPEED: dict[str, float | str] = {"nominal": 2.0}  # others: auto (a flip is slowed down)


def clip_settings(scenario: str) -> AnimationSettings:
    """How the page draws a flight of ``scenario``: the whole path for a full flight, the
    vehicle followed and slowed down for one that ends within seconds."""
    speed = CLIP_SPEED.get(scenario, "auto")
    view = "path" if scenario == "nominal" else "follow"
    return AnimationSettings(fps=CLIP_FPS, speed=speed, view=view, width=CLIP_WIDTH)


def _outcome(res: SimResult) -> str:
    if res.status == "ok":
        return f"ok, ITSE {res.itse:.3g}"
    return f"{res.status} at {res.t_end:.3g} s ({res.reason})"


def flight_clips(
    scenario: str, runs: Mapping[str, SimResult], log: Callable[[str], None] | None = None
) -> tuple[Video, ...]:
    """One MP4 clip per run of ``scenario`` (each law alone, drawn from its recording)."""
    clips = []
    t0 = time.perf_counter()
    for c, res in runs.items():
        anim = FlightAnimation([res], clip_settings(scenario), title=scenario)
        data = animation_bytes(anim, ".mp4")
        speed = "" if anim.speed == 1 else f", shown at x{anim.speed:g}"
        caption = f"{controller_cell(c)} - {scenario}: {_outcome(res)}{speed}"
        clips.append(Video(data, caption, duration=len(anim) / anim.settings.fps))
    if log:
        log(f"page clips of {scenario}: {len(clips)} in {time.perf_counter() - t0:.1f} s")
    return tuple(clips)


def _comparison(
    nom: ScenarioResult, rob: ScenarioResult, shipped: tuple[ScenarioResult, ScenarioResult] | None
) -> SortableTable:
    cols = ["Controller", "Table 3 ours", "Table 3 paper", "Table 4 ours", "Table 4 paper"]
    if shipped:
        cols += ["Table 3 shipped gains", "Table 4 shipped gains"]
    rows = []
    for r in nom.rows:
        rr = rob.row(r.controller)
        cells = [controller_cell(r.controller), r.verdict, r.paper_verdict, rr.verdict]
        cells.append(rr.paper_verdict)
        if shipped:
            cells += [shipped[0].row(r.controller).verdict, shipped[1].row(r.controller).verdict]
        rows.append(tuple(cells))
    return SortableTable("Our ITSE beside the paper's", tuple(cols), tuple(rows))


def _tuning(tuning: Sequence[TuneRecord]) -> SortableTable:
    cols = ("Controller", "Population x iterations", "Seed", "Optimizer", "Best nominal ITSE")
    rows = tuple(
        (
            t.controller.upper(),
            f"{t.budget.population} x {t.budget.iterations}",
            str(t.seed),
            t.optimizer,
            f"{t.best_itse:.6g}",
        )
        + (f"{t.wall_time:.1f}", t.gains_file)
        for t in tuning
    )
    return SortableTable("Tuning", cols + ("Wall time (s)", "Gains file"), rows)


def _scenario(res: ScenarioResult, out: Path, figures: bool) -> Section:
    stem, fstem, _ = result_stems(res)
    title = f"{res.table_name}: {res.scenario} scenario" + (
        ""
        if res.max_rotor_speed is None
        else f", rotors limited to {res.max_rotor_speed:.0f} rad/s"
    )
    blocks: list = [SortableTable.of(scenario_table(res))]
    unstable = [r for r in res.rows if not r.stable]
    if unstable:
        blocks.append(Text("Unstable runs: " + "; ".join(f"{r.controller.upper()} {r.verdict}"
                                                         for r in unstable) + "."))  # fmt: skip
    if figures:
        fig = "Figure 4" if res.scenario == "nominal" else "Figure 5"
        blocks += images([out / f"{fstem}.png"], [f"{fig}: {stem}"])
    return Section(title, tuple(blocks))


def _montecarlo(mc: MonteCarloResult, out: Path, figures: bool) -> Section:
    _, fstem = montecarlo_stems(mc)
    blocks: list = [SortableTable.of(montecarlo_table(mc))]
    if figures:
        blocks += images([out / f"{fstem}.png"], ["Monte Carlo box plot"])
    return Section("Monte Carlo robustness", tuple(blocks))


def _footer(provenance: list[str]) -> Section:
    items = [line[2:].replace("`", "") for line in provenance if line.startswith("- ")]
    return Section("Provenance", (Items(tuple(items)),))


def write_report_page(
    out_dir: PathLike,
    *,
    budget: Budget,
    tuning: Sequence[TuneRecord],
    nominal: ScenarioResult,
    robust: ScenarioResult,
    montecarlo: MonteCarloResult,
    limited: Sequence[ScenarioResult] = (),
    shipped: tuple[ScenarioResult, ScenarioResult] | None = None,
    flights: Mapping[str, Mapping[str, SimResult]] | None = None,
    command: str | None = None,
    wall_time: float = float("nan"),
    workers: int = 2,
    figures: bool = True,
    log: Callable[[str], None] | None = None,
) -> Path:
    """Write ``out_dir/index.html`` (as ``report.md``, with ``figures`` the PNGs already
    written into ``out_dir`` embedded) and, for each scenario of ``flights`` (scenario ->
    controller -> recording), every law's clip. Returns its path."""
    out = Path(out_dir)
    sections = [
        Section("Summary", (_comparison(nominal, robust, shipped),)),
        Section("Tuning", (_tuning(tuning),)),
        _scenario(nominal, out, figures),
        _scenario(robust, out, figures),
        _montecarlo(montecarlo, out, figures),
        *(_scenario(res, out, figures) for res in limited),
    ]
    for scenario, runs in (flights or {}).items():
        clips = flight_clips(scenario, runs, log)
        text = Text(
            f"Each law's {scenario} flight with the tuned gains, drawn from its recording: "
            "the vehicle (arms, rotors, thrust in red), the reference dashed, the flown trail."
        )
        sections.append(Section(f"Flights: {scenario}", (text, Gallery(clips))))
    prov = _provenance(budget, nominal, robust, montecarlo, command, wall_time, workers)
    page = Page(
        "quadbench reproduction report",
        tuple(sections),
        _footer(prov),
        subtitle='Kareem, Oleiwi, Mohamed, "Optimal Trajectory Tracking: A Comparative Study '
        'of Autonomous Quadcopter Controllers", Sec. 5: Tables 3 and 4, Figures 4 and 5, and '
        "a Monte Carlo robustness study beyond the paper. Click a column header to sort.",
        meta={"generator": "quadbench", "controllers": ",".join(
            controller_label(r.controller) for r in nominal.rows)},
    )  # fmt: skip
    return write_page(page, out / "index.html")

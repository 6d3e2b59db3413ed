"""``reproduce``: tune every controller, run Tables 3 and 4 and the Monte Carlo study with the
tuned gains, and write one report with the provenance of every number."""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any, Callable

from ..engine import CONTROLLERS, simulate
from ..gains_sets import GainsEntry, PathLike, gains_file_in, load_gains_set
from ..metrics import HOVER_ROTOR_SPEED
from ..names import check_controllers
from ..render.files import write_montecarlo, write_scenario
from ..render.report import write_report
from ..results import Budget, ReproduceResult, ScenarioResult, TuneRecord, get_budget
from ..shipped import shipped_gains_available
from ..tuning import CheckpointStore, TuneOptions, check_max_rotor_speed, tune
from .montecarlo import DEFAULT_MC_SEEDS, monte_carlo, seed_list
from .paper_tables import nominal_table, robustness_table

#: Rotor-speed limit of reproduce's actuator check (beyond the paper): twice the hover
#: speed, i.e. a thrust-to-weight ratio of 4, generous for a real heavy multirotor.
ROTOR_LIMIT_OVER_HOVER = 2.0


def _tune_one(
    c: str, b: Budget, out: Path, log: Callable[[str], None], **tune_kw: Any
) -> TuneRecord:
    limit, seed, workers = tune_kw["max_rotor_speed"], tune_kw["seed"], tune_kw["workers"]
    log(
        f"tuning {c}: {b.population} x {b.iterations}, seed {seed}, {workers} workers"
        + ("" if limit is None else f", rotors <= {limit:g} rad/s")
    )
    tr = tune(
        c,
        scenario="nominal",
        population=b.population,
        iterations=b.iterations,
        out_dir=str(out / "tuning"),
        **tune_kw,
    )
    gfile = gains_file_in(out / "tuning", c)
    log(f"tuned {c}: ITSE {tr.best_itse:.6g} in {tr.wall_time:.1f} s")
    return TuneRecord(
        c,
        b,
        seed,
        tune_kw["optimizer"],
        float(tr.best_itse),
        float(tr.wall_time),
        gfile.relative_to(out).as_posix(),
    )


def _check_tuning(ctrls: tuple[str, ...], b: Budget, out: Path, **tune_kw: Any) -> None:
    """Every controller's tuning options, output directory and checkpoint checked before
    the first one is tuned (TuningError), so that a bad option or a conflicting run
    directory is found before minutes of tuning, and nothing is written."""
    for c in ctrls:
        opts = TuneOptions.build(
            c,
            scenario="nominal",
            population=b.population,
            iterations=b.iterations,
            out_dir=str(out / "tuning"),
            **tune_kw,
        )
        opt = opts.make_optimizer()
        store = CheckpointStore(opts.run_dir)
        if opts.resume and not store.holds_a_run():
            continue  # not reached before the interruption: tune says so in its turn
        store.start(opts.settings(opt), opt, resume=opts.resume)


def _tuned_set(out: Path, ctrls: tuple[str, ...]) -> dict[str, GainsEntry]:
    tuned = load_gains_set(out / "tuning", ctrls)
    # Sources relative to the report, so the report does not depend on where it was run.
    return {
        c: GainsEntry(
            c,
            e.gains,
            Path(e.source).relative_to(out).as_posix()
            if Path(e.source).is_relative_to(out)
            else e.source,
            e.provenance,
        )
        for c, e in tuned.items()
    }


def _actuator_check(
    tuned: dict[str, GainsEntry], sim: dict[str, Any], command: str | None
) -> tuple[ScenarioResult, ...]:
    """Without a limit of the whole study: the tuned gains again, rotors at 2x hover speed."""
    if sim["max_rotor_speed"] is not None:
        return ()
    check = dict(sim, max_rotor_speed=ROTOR_LIMIT_OVER_HOVER * HOVER_ROTOR_SPEED)
    return (
        nominal_table(tuned, **check, command=command),
        robustness_table(tuned, **check, command=command),
    )


def _shipped_tables(
    ctrls: tuple[str, ...], sim: dict[str, Any]
) -> tuple[ScenarioResult, ScenarioResult] | None:
    if not all(shipped_gains_available(c) for c in ctrls):
        return None
    ship = load_gains_set(None, ctrls)
    return nominal_table(ship, **sim), robustness_table(ship, **sim)


#: The flight beside the nominal one that index.html animates for every law.
PAGE_FLIGHT = "realistic"


def _report_page(
    out: Path,
    report_args: dict[str, Any],
    nom: ScenarioResult,
    tuned: dict[str, GainsEntry],
    sim: dict[str, Any],
    workers: int,
    figures: bool,
    log: Callable[[str], None],
) -> Path:
    """index.html beside report.md; with ``figures``, every law's clip of the nominal
    flight (its recording from Table 3) and of PAGE_FLIGHT (flown here for the study's
    duration, one run each)."""
    from ..render.report_page import write_report_page  # imageio only when a page is made

    flights: dict[str, dict] = {}
    if figures:
        limit = sim["max_rotor_speed"]
        flights = {
            "nominal": nom.runs,
            PAGE_FLIGHT: {
                c: simulate(c, e.gains, PAGE_FLIGHT, sim["duration"], max_rotor_speed=limit)
                for c, e in tuned.items()
            },
        }
    return write_report_page(
        out, **report_args, flights=flights, workers=workers, figures=figures, log=log
    )


def reproduce(
    budget: str | Budget = "quick",
    out_dir: PathLike = "reproduce",
    *,
    controllers: Iterable[str] = CONTROLLERS,
    seed: int = 0,
    workers: int = 2,
    seeds: int | Sequence[int] = DEFAULT_MC_SEEDS,
    duration: float = 20.0,
    dt: float = 0.001,
    optimizer: str = "fpa-ga",
    max_rotor_speed: float | None = None,
    resume: bool = False,
    figures: bool = True,
    progress: bool = True,
    command: str | None = None,
    log: Callable[[str], None] = print,
) -> ReproduceResult:
    """Tune every controller (nominal ITSE, Sec. 4), run Table 3, Table 4 and the Monte Carlo
    study with the tuned gains, and write ``out_dir/report.md`` with tables, figures and
    the provenance of every number, and ``out_dir/index.html``, the same as one
    self-contained page with every law's clip of the nominal and the realistic flight.

    Tuning output goes to ``out_dir/tuning/<ctrl>/``; ``resume`` continues an interrupted
    tuning there. With the shipped tuned gains present, the report also gives their
    Table 3/4 numbers for comparison.

    Without ``max_rotor_speed`` the model is the paper's, and the report adds an actuator
    check: the tuned gains rerun with the rotors limited to twice the hover speed. With
    ``max_rotor_speed`` (rad/s) the rotors are limited to it everywhere - in tuning, in
    Tables 3 and 4 and in the Monte Carlo study, and for the shipped gains compared with -
    so the whole study is of one vehicle with bounded actuators.
    """
    ctrls = check_controllers(controllers)
    b = get_budget(budget)
    # Checked before any tuning starts; the tuner's own check gives the same message.
    limit = check_max_rotor_speed(max_rotor_speed)
    seeds = seed_list(seeds)  # the Monte Carlo study's, refused now rather than after tuning
    out = Path(out_dir)
    t0 = time.perf_counter()
    tune_kw = dict(seed=seed, workers=workers, optimizer=optimizer, resume=resume)
    tune_kw.update(duration=duration, dt=dt, max_rotor_speed=limit, progress=progress)
    _check_tuning(ctrls, b, out, **tune_kw)
    out.mkdir(parents=True, exist_ok=True)
    records = tuple(_tune_one(c, b, out, log, **tune_kw) for c in ctrls)
    tuned = _tuned_set(out, ctrls)
    log("running Table 3 (nominal), Table 4 (robust) and the Monte Carlo study")
    sim = {"duration": duration, "dt": dt, "max_rotor_speed": limit}
    nom = nominal_table(tuned, **sim, command=command)
    rob = robustness_table(tuned, **sim, command=command)
    mc = monte_carlo(tuned, seeds, **sim, command=command)
    limited = _actuator_check(tuned, sim, command)
    write_scenario(nom, out, figures=figures)
    write_scenario(rob, out, figures=figures)
    write_montecarlo(mc, out, figures=figures)
    for lim in limited:
        write_scenario(lim, out, figures=figures, per_controller=False)
    shipped = _shipped_tables(ctrls, sim)
    wall = time.perf_counter() - t0
    report_args = dict(budget=b, tuning=records, nominal=nom, robust=rob, montecarlo=mc)
    report_args.update(limited=limited, shipped=shipped, command=command, wall_time=wall)
    report = write_report(out, **report_args, workers=workers, figures=figures)
    log(f"report: {report} ({wall:.0f} s)")
    page = _report_page(out, report_args, nom, tuned, sim, workers, figures, log)
    log(f"page: {page} ({time.perf_counter() - t0 - wall:.0f} s more)")
    return ReproduceResult(out, b, records, nom, rob, mc, limited, shipped, report, wall, limit)

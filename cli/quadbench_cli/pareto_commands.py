"""``quadbench pareto``: NSGA-II fronts of ITSE against an effort measure, one controller's
or every controller's overlaid with the effort-budget table (docs/pareto.md)."""

from __future__ import annotations

import sys
from pathlib import Path

import click

import pyquad
from pyquad.names import check_controller
from pyquad.render.pareto_tables import budget_table
from pyquad.render.tables import to_markdown
from pyquad.results.pareto import ParetoFront
from pyquad.studies.pareto import GENERATIONS, MAX_GENERATIONS, POPULATION, STARTS, pareto
from pyquad.studies.pareto_fronts import fronts
from pyquad.tuning import TuningError, TuningInterrupted
from pyquad.tuning.effort import EFFORT_BOUNDS
from pyquad.tuning.errors import CheckpointError
from pyquad.tuning.options import MAX_POPULATION

from .errors import BadUsage, short
from .options import (
    SCENARIO,
    dask_option,
    duration_options,
    seed_option,
    usable_out,
    workers_option,
)


def _controllers(values: tuple[str, ...]) -> tuple[str, ...]:
    if not values or any(v.lower() == "all" for v in values):
        return tuple(pyquad.CONTROLLERS)
    out = []
    for v in values:
        try:
            out.append(check_controller(v if v in pyquad.CONTROLLERS else v.lower()))
        except ValueError:
            try:
                out.append(check_controller(v))
            except ValueError as exc:
                raise click.BadParameter(str(exc), param_hint="--ctrl") from None
    laws = [c for c in out if c not in pyquad.CONTROLLERS]
    if laws:
        from pyquad.names import controller_label

        from .lawguard import supervise

        supervise(controller_label(laws[0]))  # a Python law: flown in a watched child process
    return tuple(out)


def _print_front(front: ParetoFront, out: Path) -> None:
    if not len(front):
        click.echo(f"{front.controller}: no stable point in {front.evaluations} evaluations")
        return
    k = front.knee
    click.echo(
        f"{front.controller} {front.scenario}: {len(front)} non-dominated points of "
        f"{front.evaluations} evaluated in {front.wall_time:.1f} s; best ITSE "
        f"{front.itse.min():.5g}, knee ITSE {front.itse[k]:.5g} at {front.effort_name} "
        f"{front.effort[k]:.4g}"
    )
    click.echo(f"  front: {out / 'front.csv'}, knee gains: {out / 'knee.json'}")


@click.command("pareto")
@click.option(
    "--ctrl",
    "controllers",
    multiple=True,
    metavar="all|[" + "|".join(pyquad.CONTROLLERS) + "|FILE.py:CLASS|FILE.so:NAME]",
    help="Controller (repeatable), or 'all' for every law overlaid with the budget table. "
    "Default: all.",
)
@click.option(
    "--scenario",
    type=SCENARIO,
    default="nominal",
    show_default=True,
    help="Scenario (a built-in name or a scenario file) whose ITSE is minimised.",
)
@click.option(
    "--effort",
    type=click.Choice(tuple(EFFORT_BOUNDS)),
    default="peak_tw",
    show_default=True,
    help="Effort measure minimised with ITSE: peak_tw (peak thrust over the plant's weight), "
    "peak_rotor_speed (rad/s), thrust_rms (RMS of U1 minus hover thrust, N), rotor_energy (J).",
)
@click.option(
    "--population",
    type=click.IntRange(min=5, max=MAX_POPULATION),
    default=POPULATION,
    show_default=True,
    help="NSGA-II population (Table 2's), at most 100000; population x (generations + 1) "
    "is bounded too: the archive of every point evaluated may take at most 4 GiB (about 8 "
    "million evaluations of an 18-gain law; docs/pareto.md).",
)
@click.option(
    "--generations",
    type=click.IntRange(min=0, max=MAX_GENERATIONS),
    default=GENERATIONS,
    show_default=True,
    help="Generations after the initial population (population x (generations + 1) runs, "
    "bounded as --population says).",
)
@seed_option("Seed of NSGA-II (and of the robust scenario's disturbance).")
@click.option(
    "--start",
    type=click.Choice(STARTS),
    default="tuned",
    show_default=True,
    help="Generation 0: 'tuned' holds the shipped tuned gains and the example gains (those "
    "the law has), the rest uniform in the bounds; 'uniform' only uniform points.",
)
@workers_option(
    "Workers: threads for built-in and compiled laws (the engine's kernels sharing each "
    "generation), processes for interpreted Python laws and plugins (a chunk each)"
)
@dask_option("Evaluate")
@click.option(
    "--budgets",
    default=None,
    metavar="B1,B2,...",
    help="Effort budgets of the table (numbers > 0, inf for unlimited). "
    "Default: 1.5,2,3,4,inf for peak_tw, inf for the other measures.",
)
@click.option(
    "--out",
    "out_dir",
    type=click.Path(path_type=Path, file_okay=False),
    default=Path("runs/pareto"),
    show_default=True,
    help="Output directory (DIR/SCENARIO/CTRL/..., the overlay and table in DIR/SCENARIO).",
)
@click.option("--resume", is_flag=True, help="Continue the checkpoints in DIR. Default: off.")
@duration_options
@click.option("--no-figures", is_flag=True, help="Write no figure. Default: off.")
@click.option("--no-progress", is_flag=True, help="No progress bar. Default: off.")
def pareto_command(
    controllers: tuple[str, ...],
    scenario: str,
    effort: str,
    population: int,
    generations: int,
    seed: int,
    start: str,
    workers: int,
    dask_address: str | None,
    budgets: str | None,
    out_dir: Path,
    resume: bool,
    duration: float | None,
    dt: float | None,
    no_figures: bool,
    no_progress: bool,
) -> None:
    """Pareto fronts of ITSE against an effort measure (NSGA-II, pymoo).

    One controller: DIR/SCENARIO/CTRL/front.csv and front.json (each point loadable as a
    gains file: points/point_NNN.json), knee.json, front.png and a checkpoint after every
    generation. Several (or 'all'): each front, then fronts.png (overlay) and
    fronts_budgets.md/.csv/.tex/.json (best ITSE within each budget) in DIR/SCENARIO.
    """
    usable_out(out_dir)
    ctrls = _controllers(controllers)
    opts = dict(
        scenario=scenario,
        effort=effort,
        population=population,
        generations=generations,
        seed=seed,
        start=start,
        workers=workers,
        dask_address=dask_address,
        duration=duration,
        dt=dt,
        progress=not no_progress,
        figures=not no_figures,
    )
    try:
        if len(ctrls) == 1 and budgets is None:
            front = pareto(ctrls[0], out_dir=out_dir, resume=resume, **opts)
            _print_front(front, out_dir / front.scenario / front.controller)
            return
        result = fronts(
            ctrls,
            budgets=budgets,
            out_dir=out_dir,
            resume=resume,
            on_front=lambda f: _print_front(f, out_dir / f.scenario / f.controller),
            **opts,
        )
    except TuningInterrupted as exc:
        click.echo(f"\n{exc.message}", err=True)
        sys.exit(130)
    except CheckpointError as exc:
        raise click.ClickException(short(str(exc))) from exc
    except TuningError as exc:
        raise BadUsage(short(str(exc))) from exc
    click.echo("")
    click.echo(to_markdown(budget_table(result)))
    click.echo(f"  overlay and table: {out_dir / result.scenario}/fronts.png, fronts_budgets.md")

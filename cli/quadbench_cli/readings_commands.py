"""``quadbench readings``: Tables 3 and 4, tuning included, under each plausible reading
of what the paper leaves open, and how far each agrees with the paper."""

from __future__ import annotations

from pathlib import Path

import click

from pyquad.render.tables import to_markdown
from pyquad.results import get_budget
from pyquad.studies.montecarlo import MAX_MC_SEEDS
from pyquad.studies.readings import READING_NAMES
from pyquad.studies.readings_run import DEFAULT_READING_SEEDS, run_readings
from pyquad.studies.readings_tables import readings_list, summary_table, write_readings
from pyquad.tuning.errors import CheckpointError

from .errors import short
from .options import (
    CTRL,
    budget_options,
    command_line,
    dask_option,
    seed_option,
    usable_out,
    workers_option,
)


@click.command("readings")
@click.option(
    "--list",
    "list_only",
    is_flag=True,
    help="Print the readings (name, what each changes) and exit. Default: off.",
)
@click.option(
    "--reading",
    "readings",
    type=click.Choice(READING_NAMES),
    metavar="NAME",
    multiple=True,
    help="Reading to run (repeatable; `--list` shows them). Default: all.",
)
@budget_options("law and reading", min_population=5)
@click.option(
    "--ctrl",
    "controllers",
    type=CTRL,
    multiple=True,
    help="Controller (repeatable). Default: all of them (the paper's five, which are counted "
    "against the paper, and those beyond it, shown only).",
)
@seed_option("Tuner seed.")
@click.option(
    "--seeds",
    type=click.IntRange(min=1, max=MAX_MC_SEEDS),
    default=DEFAULT_READING_SEEDS,
    show_default=True,
    help="Disturbance seeds 0..K-1 of each robust verdict (unstable: at least half diverge).",
)
@click.option(
    "--tuner-seeds",
    type=click.IntRange(min=1, max=1000),
    default=1,
    show_default=True,
    help="Tune every law with seeds 0..K-1 (K >= 2: each reading runs as a league of the "
    "paper's protocol, OUT/readings/NAME/league.sqlite, and OUT/readings_seeds.md says how "
    "often Tables 3 and 4 come out).",
)
@click.option(
    "--out",
    "out_dir",
    type=click.Path(path_type=Path, file_okay=False),
    default=Path("readings"),
    show_default=True,
    help="Directory of the tuning runs (OUT/readings/NAME/) and the tables.",
)
@workers_option("Tuner worker processes (the robust runs take one)")
@dask_option("Evaluate")
@click.option(
    "--resume",
    is_flag=True,
    help="Continue interrupted tuning runs in --out (finished readings and tunings are "
    "always reused). Default: off.",
)
@click.option("--quiet", is_flag=True, help="No progress bars. Default: off (shown).")
@click.pass_context
def readings(
    ctx: click.Context,
    list_only: bool,
    readings: tuple[str, ...],
    budget: str,
    population: int | None,
    iterations: int | None,
    controllers: tuple[str, ...],
    seed: int,
    seeds: int,
    tuner_seeds: int,
    out_dir: Path,
    workers: int,
    dask_address: str | None,
    resume: bool,
    quiet: bool,
) -> None:
    """Re-run Tables 3 and 4, tuning included, under each reading of what the paper
    leaves open (run length, disturbance as acceleration or force, its random draw,
    filtered or exact position derivatives, corner unit, tilt limit, rotor cap), and
    compare each with the paper: Table 3's pairwise ranking, Table 4's verdicts. Writes
    OUT/readings.{md,csv,tex,json} (sorted by agreement) and OUT/readings_detail.*."""
    if list_only:
        click.echo(to_markdown(readings_list()), nl=False)
        return
    usable_out(out_dir)
    if tuner_seeds > 1:
        _over_tuner_seeds(ctx, readings, budget, population, iterations, controllers,
                          tuner_seeds, seeds, out_dir, workers, dask_address, quiet)  # fmt: skip
        return
    choice = {"controllers": controllers} if controllers else {}
    try:
        b = get_budget(budget, population, iterations)
        res = run_readings(
            readings or None,
            b,
            out_dir,
            **choice,
            seed=seed,
            seeds=seeds,
            workers=workers,
            dask_address=dask_address,
            resume=resume,
            progress=not quiet,
            command=command_line(ctx),
            log=lambda m: click.echo(m, err=True),
        )
    except CheckpointError as exc:
        raise click.ClickException(short(str(exc))) from exc
    except ValueError as exc:
        from .errors import usage_error

        raise usage_error(exc, short(str(exc))) from exc
    except KeyboardInterrupt as exc:
        click.echo(f"\n{getattr(exc, 'message', 'interrupted')}", err=True)
        again = command_line(ctx) + ("" if resume else " --resume")
        click.echo(f"continue with: {again}", err=True)
        raise SystemExit(130) from exc
    paths = write_readings(res)
    click.echo(to_markdown(summary_table(res)), nl=False)
    for p in paths:
        click.echo(f"wrote {p}", err=True)
    click.echo(
        f"wall time: {res.wall_time:.0f} s ({res.tunings_run} tuning runs, "
        f"{len(res.skipped)} readings reused)",
        err=True,
    )


def _over_tuner_seeds(ctx, readings, budget, population, iterations, controllers, tuner_seeds,
                      seeds, out_dir, workers, dask_address, quiet) -> None:  # fmt: skip
    """--tuner-seeds K >= 2: each reading as a league (pyquad.league.readings)."""
    from pyquad import CONTROLLERS
    from pyquad.league.readings import run_reading_seeds, seeds_summary_rows, write_reading_seeds
    from pyquad.league.store import LeagueError

    try:
        b = get_budget(budget, population, iterations)
        res = run_reading_seeds(
            readings or None, b, out_dir, tuner_seeds=tuner_seeds, seeds=seeds,
            controllers=controllers or CONTROLLERS, workers=workers,
            dask_address=dask_address, progress=not quiet,
        )  # fmt: skip
    except KeyboardInterrupt:
        click.echo("\ninterrupted; finished tunings are kept. Rerun the same command to go on.",
                   err=True)  # fmt: skip
        raise SystemExit(130) from None
    except (LeagueError, ValueError) as exc:
        from .errors import usage_error

        raise usage_error(exc, short(str(exc))) from exc
    columns, rows = seeds_summary_rows(res)
    click.echo(" | ".join(columns))
    for row in rows:
        click.echo(" | ".join(row))
    for p in write_reading_seeds(res, out_dir):
        click.echo(f"wrote {p}", err=True)

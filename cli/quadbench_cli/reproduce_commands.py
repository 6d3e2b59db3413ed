"""``quadbench reproduce``: tuning, Tables 3 and 4, the Monte Carlo study and one report."""

from __future__ import annotations

from pathlib import Path

import click

from pyquad.gains_sets import GainsError
from pyquad.metrics import HOVER_ROTOR_SPEED
from pyquad.results import get_budget
from pyquad.studies.montecarlo import DEFAULT_MC_SEEDS, MAX_MC_SEEDS
from pyquad.studies.reproduction import ROTOR_LIMIT_OVER_HOVER
from pyquad.studies.reproduction import reproduce as run_reproduce
from pyquad.tuning.errors import CheckpointError

from .errors import short
from .options import (
    CTRL,
    budget_options,
    command_line,
    duration_options,
    limit_option,
    seed_option,
    usable_out,
    workers_option,
)


@click.command()
@budget_options(
    "controller", ", about 2-3 min in all on 2 cores", ", about 8-10 min", min_population=2
)
@click.option(
    "--out",
    "out_dir",
    type=click.Path(path_type=Path, file_okay=False),
    default=Path("reproduce"),
    show_default=True,
    help="Directory for the tuning runs, tables, figures and report.md.",
)
@click.option(
    "--ctrl",
    "controllers",
    type=CTRL,
    multiple=True,
    help="Controller (repeatable). Default: all of them.",
)
@seed_option("Tuner seed.")
@workers_option("Tuner worker processes")
@click.option(
    "--seeds",
    type=click.IntRange(min=1, max=MAX_MC_SEEDS),
    default=DEFAULT_MC_SEEDS,
    show_default=True,
    help=f"Monte Carlo disturbance seeds (0..N-1), at most {MAX_MC_SEEDS}.",
)
@duration_options
@limit_option(
    "Limit the rotors to this speed, rad/s, in tuning, both tables and the Monte Carlo "
    "study (an actuator limit the paper does not have; hover takes about "
    f"{HOVER_ROTOR_SPEED:.0f} rad/s). Without it the report adds a check of the "
    f"tuned gains at {ROTOR_LIMIT_OVER_HOVER:g}x the hover speed."
)
@click.option("--resume", is_flag=True, help="Continue an interrupted tuning in --out.")
@click.option("--no-figures", is_flag=True, help="Tables and report only.")
@click.option("--quiet", is_flag=True, help="No progress bars.")
@click.pass_context
def reproduce(
    ctx: click.Context,
    budget: str,
    population: int | None,
    iterations: int | None,
    out_dir: Path,
    controllers: tuple[str, ...],
    seed: int,
    workers: int,
    seeds: int,
    duration: float,
    dt: float,
    max_rotor_speed: float | None,
    resume: bool,
    no_figures: bool,
    quiet: bool,
) -> None:
    """Tune all five controllers, run Tables 3 and 4 and the Monte Carlo study, and write
    OUT/report.md with the tables, figures and provenance of every number.

    OUT/index.html is the same as one self-contained web page (tables sortable, figures
    and every law's clip of the nominal and the realistic flight embedded)."""
    usable_out(out_dir)
    choice = {"controllers": controllers} if controllers else {}
    try:
        b = get_budget(budget, population, iterations)
        res = run_reproduce(
            b,
            out_dir,
            **choice,
            seed=seed,
            workers=workers,
            seeds=seeds,
            duration=20.0 if duration is None else duration,  # the paper's scenarios'
            dt=0.001 if dt is None else dt,
            max_rotor_speed=max_rotor_speed,
            resume=resume,
            figures=not no_figures,
            progress=not quiet,
            command=command_line(ctx),
            log=lambda m: click.echo(m, err=True),
        )
    except (GainsError, CheckpointError) as exc:
        raise click.ClickException(short(str(exc))) from exc
    except ValueError as exc:
        from .errors import usage_error

        raise usage_error(exc, short(str(exc))) from exc
    except KeyboardInterrupt as exc:
        # The tuner checkpoints every generation: the same command with --resume continues.
        click.echo(f"\n{getattr(exc, 'message', 'interrupted')}", err=True)
        again = command_line(ctx)
        again += "" if resume else " --resume"
        click.echo(f"continue the whole reproduction with: {again}", err=True)
        raise SystemExit(130) from exc
    click.echo(f"report: {res.report}")
    click.echo(f"page: {res.report.with_name('index.html')}")
    click.echo(f"wall time: {res.wall_time:.0f} s")

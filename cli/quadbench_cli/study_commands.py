"""``quadbench study``: every (controller, optimizer, seed) tuning run into one SQLite
database; ``quadbench study report``: its statistics, tables and figures; ``quadbench study
export``: the best gains of its runs as gains files."""

from __future__ import annotations

from pathlib import Path

import click

from pyquad.optim import OPTIMIZERS
from pyquad.studies.optstudy import StudyError, run_study, study_report
from pyquad.studies.optstudy.export import export_gains

from .db_commands import db_option, failed, out_option, run_into, write_into
from .options import (
    CTRL,
    ROTOR_LIMIT,
    SCENARIO,
    dask_option,
    duration_options,
    workers_option,
)


@click.group(invoke_without_command=True)
@click.option(
    "--ctrl",
    "controllers",
    type=CTRL,
    multiple=True,
    help="Controller to study (repeatable). Default: none (required to run a study).",
)
@click.option(
    "--optimizers",
    default=",".join(OPTIMIZERS),
    show_default=True,
    help="Comma-separated optimizers: " + ", ".join(OPTIMIZERS) + ".",
)
@click.option(
    "--seeds",
    type=click.IntRange(min=1, max=10_000),
    default=15,
    show_default=True,
    help="Independent runs per (controller, optimizer): seeds 0..N-1, N at most 10,000.",
)
@click.option(
    "--budget",
    type=click.IntRange(min=1),
    default=20_000,
    show_default=True,
    help="Evaluations per run: a multiple of --population and at least 2 x --population "
    "(the initial population included).",
)
@click.option(
    "--population",
    type=click.IntRange(min=5, max=100_000),
    default=80,
    show_default=True,
    help="Population of every optimizer (CMA-ES's first; IPOP doubles it at each restart).",
)
@click.option(
    "--scenario",
    "scenarios",
    type=SCENARIO,
    multiple=True,
    default=("nominal",),
    show_default=True,
    help="Scenario minimised (repeat for the sum over several, as tune does).",
)
@click.option(
    "--max-rotor-speed",
    type=ROTOR_LIMIT,
    default=None,
    metavar="W",
    help="Rotor-speed cap of every run, rad/s. Default: none (unlimited rotors).",
)
@click.option(
    "--db",
    "db_path",
    type=click.Path(path_type=Path, dir_okay=False),
    default=None,
    help="The study's SQLite database (created, or extended under the same definition). "
    "Default: none (required).",
)
@duration_options
@workers_option("Runs at once (local worker processes)")
@dask_option("Run whole runs as tasks")
@click.option("--no-progress", is_flag=True, help="No progress bar. Default: off.")
@click.pass_context
def study(
    ctx: click.Context,
    controllers: tuple[str, ...],
    optimizers: str,
    seeds: int,
    budget: int,
    population: int,
    scenarios: tuple[str, ...],
    max_rotor_speed: float | None,
    db_path: Path | None,
    duration: float | None,
    dt: float | None,
    workers: int,
    dask_address: str | None,
    no_progress: bool,
) -> None:
    """Run an optimizer study: every (controller, optimizer, seed) through the tuner with
    the same budget, recorded in --db; a rerun skips finished runs and resumes the others.

    \b
    quadbench study --ctrl bsc --optimizers fpa-ga,cma,de --seeds 15 --budget 20000 --db s.sqlite
    quadbench study report --db s.sqlite --out study-report
    """
    if ctx.invoked_subcommand is not None:
        return
    if not controllers:
        raise click.UsageError("--ctrl: give at least one controller", ctx)
    if db_path is None:
        raise click.UsageError("--db: give the study's database file", ctx)
    run_into(db_path, "runs", StudyError, lambda: run_study(
        db_path, controllers, optimizers, seeds, budget, population=population,
        scenario=scenarios, duration=duration, dt=dt, max_rotor_speed=max_rotor_speed,
        workers=workers, dask_address=dask_address, progress=not no_progress,
    ))  # fmt: skip


#: --db of the commands that read a finished study (report, export, migrate).
DB_OPTION = db_option("study")


@study.command("report")
@DB_OPTION
@out_option("study-report", "Output directory of the tables, figures and report.md.")
@click.option("--no-figures", is_flag=True, help="Tables and JSON only. Default: off.")
def report(db_path: Path, out_dir: Path, no_figures: bool) -> None:
    """Convergence, runtime distributions, final costs and pairwise tests of a study."""
    write_into(out_dir, "files", StudyError,
               lambda: study_report(db_path, out_dir, figures=not no_figures))  # fmt: skip


@study.command("export")
@DB_OPTION
@out_option(
    "study-gains", "Directory of the gains files (DIR/<optimizer>-seed<N>/<ctrl>/gains.json)."
)
def export(db_path: Path, out_dir: Path) -> None:
    """The best gains of every run of a study as gains files (`quadbench simulate --gains`)."""
    write_into(out_dir, "gains files", StudyError, lambda: export_gains(db_path, out_dir))


@study.command("migrate")
@DB_OPTION
def migrate_command(db_path: Path) -> None:
    """Bring a study database of schema 1 (before its runs carried a digest) to schema 2 in
    place, after checking every value; a database with a value that fails is left as it was."""
    from pyquad.studies.optstudy.migrate import migrate

    try:
        n = migrate(db_path)
    except ValueError as exc:
        raise failed(exc, StudyError) from exc
    click.echo(f"{db_path}: {n} runs checked and signed" if n else f"{db_path}: up to date")

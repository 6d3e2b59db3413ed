"""``quadbench nominal``, ``robustness`` and ``montecarlo``: the paper's tables (Sec. 5) and
the Monte Carlo study, written as tables (md, csv, tex, json) and figures (png, pdf)."""

from __future__ import annotations

import functools
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Callable

import click

from pyquad.gains_sets import GainsEntry, GainsError, load_gains_set
from pyquad.render import tables
from pyquad.render.files import write_montecarlo, write_scenario
from pyquad.studies.montecarlo import DEFAULT_MC_SEEDS, MAX_MC_SEEDS, monte_carlo
from pyquad.studies.paper_tables import run_scenario

from .options import (
    SCENARIO,
    command_line,
    duration_options,
    gains_options,
    limit_option,
    seed_option,
    usable_out,
)


def scenario_option(default: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    return click.option(
        "--scenario",
        type=SCENARIO,
        default=default,
        show_default=True,
        help="Scenario to fly: a built-in name or a scenario file (quadbench scenarios).",
    )


def output_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    fn = click.option("--no-figures", is_flag=True, help="Write the tables only.")(fn)
    return click.option(
        "--out",
        "out_dir",
        type=click.Path(path_type=Path, file_okay=False),
        default=Path("results"),
        show_default=True,
        help="Directory for tables (md, csv, tex, json) and figures (png, pdf).",
    )(fn)


table_limit = limit_option(
    "Limit the rotors to this speed, rad/s (an actuator limit the paper does not have; "
    "output files get a _limited suffix)."
)


def _gains(
    gains_dir: Path | None,
    example: bool,
    controllers: Sequence[str],
    gains_set: str | None = None,
) -> dict[str, GainsEntry]:
    if sum((example, gains_dir is not None, gains_set is not None)) > 1:
        raise click.UsageError("give only one of --gains-dir, --gains-set and --example-gains")
    try:
        if controllers:
            return load_gains_set(gains_dir, controllers, example=example, gains_set=gains_set)
        return load_gains_set(gains_dir, example=example, gains_set=gains_set)
    except GainsError as exc:
        hint = (
            "--gains-dir" if gains_dir is not None
            else "--gains-set" if gains_set is not None else "shipped gains"
        )  # fmt: skip
        raise click.BadParameter(str(exc), param_hint=hint) from exc
    except ValueError as exc:
        raise click.UsageError(str(exc)) from exc


def _print_written(paths: Sequence[Path], out_dir: Path) -> None:
    kinds = sorted({p.suffix.lstrip(".") for p in paths})
    click.echo(f"wrote {len(paths)} files ({', '.join(kinds)}) under {out_dir}", err=True)


def _study_command(ctx: click.Context, study: Callable[..., Any], write, table, **kw: Any) -> None:
    """What every table command does: check the output, load the gains, run ``study``
    (gains set, run settings), write its files, print its table."""
    usable_out(kw["out_dir"])
    gs = _gains(kw["gains_dir"], kw["example_gains"], kw["controllers"], kw.get("gains_set"))
    try:
        res = study(
            gs,
            duration=kw["duration"],
            dt=kw["dt"],
            max_rotor_speed=kw["max_rotor_speed"],
            command=command_line(ctx),
        )
    except ValueError as exc:
        from .errors import usage_error

        raise usage_error(exc) from exc
    paths = write(res, kw["out_dir"], figures=not kw["no_figures"])
    click.echo(tables.to_markdown(table(res)))
    _print_written(paths, kw["out_dir"])


def _scenario_command(ctx: click.Context, scenario: str, seed: int | None, **kw: Any) -> None:
    study = functools.partial(run_scenario, scenario=scenario, seed=seed)
    _study_command(ctx, study, write_scenario, tables.scenario_table, **kw)


@click.command()
@gains_options
@duration_options
@output_options
@table_limit
@scenario_option("nominal")
@click.pass_context
def nominal(ctx: click.Context, scenario: str, **kw: Any) -> None:
    """Table 3 and Figure 4: the nominal plant, our ITSE beside the paper's (or any
    scenario's table with --scenario)."""
    _scenario_command(ctx, scenario, None, **kw)


@click.command()
@gains_options
@duration_options
@output_options
@table_limit
@seed_option("Disturbance seed.")
@scenario_option("robust")
@click.pass_context
def robustness(ctx: click.Context, seed: int, scenario: str, **kw: Any) -> None:
    """Table 4 and Figure 5: +20 % mass and random disturbance, same gains (or any
    scenario's table with --scenario)."""
    _scenario_command(ctx, scenario, seed, **kw)


@click.command()
@gains_options
@duration_options
@output_options
@table_limit
@click.option(
    "--seeds",
    type=click.IntRange(min=1, max=MAX_MC_SEEDS),
    default=DEFAULT_MC_SEEDS,
    show_default=True,
    help=f"Number of disturbance seeds (0..N-1), at most {MAX_MC_SEEDS}.",
)
@scenario_option("robust")
@click.pass_context
def montecarlo(ctx: click.Context, seeds: int, scenario: str, **kw: Any) -> None:
    """Monte Carlo robustness: the robust scenario over N disturbance seeds, per controller
    mean, std and worst ITSE and the share of unstable runs, with a box plot."""
    study = functools.partial(monte_carlo, seeds=seeds, scenario=scenario)
    _study_command(ctx, study, write_montecarlo, tables.montecarlo_table, **kw)

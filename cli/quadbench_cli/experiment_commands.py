"""``quadbench nominal``, ``robustness``, ``montecarlo`` and ``reproduce`` (the paper's Sec. 5)."""

from __future__ import annotations

import functools
import shlex
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Callable

import click
from click.core import ParameterSource

import pyquad
from pyquad import experiments as ex
from pyquad.metrics import HOVER_ROTOR_SPEED

CTRL = click.Choice(list(pyquad.CONTROLLERS), case_sensitive=False)


def _command_line(ctx: click.Context) -> str:
    """The command as a user would retype it: its name and every option not left at default."""
    parts = ["quadbench", ctx.info_name or ctx.command.name or ""]
    for p in ctx.command.params:
        if not isinstance(p, click.Option) or p.name is None:
            continue
        if ctx.get_parameter_source(p.name) in (ParameterSource.DEFAULT, None):
            continue
        value = ctx.params.get(p.name)
        flag = max(p.opts, key=len)
        if p.is_flag:
            if value:
                parts.append(flag)
            continue
        values = value if p.multiple else (value,)
        for v in values:
            parts += [flag, shlex.quote(str(v))]
    return " ".join(parts)


def gains_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    """--gains-dir, --example-gains and --ctrl, shared by the table commands."""

    @click.option(
        "--gains-dir",
        type=click.Path(path_type=Path),
        default=None,
        help="Directory of tuned gains: the --out of `quadbench tune` "
        "(DIR/<ctrl>/gains.json) or DIR/<ctrl>.json. Default: the shipped "
        "tuned gains.",
    )
    @click.option(
        "--example-gains",
        is_flag=True,
        help="Use the hand-chosen example gains instead of tuned ones.",
    )
    @click.option(
        "--ctrl",
        "controllers",
        type=CTRL,
        multiple=True,
        help="Controller (repeatable). Default: all five.",
    )
    @functools.wraps(fn)
    def wrapper(*args: Any, **kw: Any) -> Any:
        return fn(*args, **kw)

    return wrapper


def sim_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    @click.option(
        "--duration",
        type=click.FloatRange(min=0, min_open=True),
        default=20.0,
        show_default=True,
        help="Simulated time, s.",
    )
    @click.option(
        "--dt",
        type=click.FloatRange(min=0, min_open=True),
        default=0.001,
        show_default=True,
        help="Step, s.",
    )
    @click.option(
        "--out",
        "out_dir",
        type=click.Path(path_type=Path, file_okay=False),
        default=Path("results"),
        show_default=True,
        help="Directory for tables (md, csv, tex, json) and figures (png, pdf).",
    )
    @click.option("--no-figures", is_flag=True, help="Write the tables only.")
    @functools.wraps(fn)
    def wrapper(*args: Any, **kw: Any) -> Any:
        return fn(*args, **kw)

    return wrapper


def _limit_option(help: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    return click.option(
        "--max-rotor-speed",
        type=click.FloatRange(min=0, min_open=True),
        default=None,
        help=help,
    )


limit_option = _limit_option(
    "Limit the rotors to this speed, rad/s (an actuator limit the paper does not have; "
    "output files get a _limited suffix)."
)


def _gains(gains_dir: Path | None, example: bool, controllers: Sequence[str]) -> dict:
    ctrls = tuple(c.lower() for c in controllers) or pyquad.CONTROLLERS
    if example and gains_dir is not None:
        raise click.UsageError("give either --gains-dir or --example-gains, not both")
    try:
        return ex.load_gains_set(gains_dir, ctrls, example=example)
    except ex.GainsError as exc:
        hint = "--gains-dir" if gains_dir is not None else "shipped gains"
        raise click.BadParameter(str(exc), param_hint=hint) from exc
    except ValueError as exc:
        raise click.UsageError(str(exc)) from exc


def _print_written(paths: Sequence[Path], out_dir: Path) -> None:
    kinds = sorted({p.suffix.lstrip(".") for p in paths})
    click.echo(f"wrote {len(paths)} files ({', '.join(kinds)}) under {out_dir}", err=True)


def _scenario_command(
    ctx: click.Context,
    scenario: str,
    gains_dir: Path | None,
    example_gains: bool,
    controllers: Sequence[str],
    seed: int,
    duration: float,
    dt: float,
    out_dir: Path,
    no_figures: bool,
    max_rotor_speed: float | None,
) -> None:
    from pyquad import tables

    gs = _gains(gains_dir, example_gains, controllers)
    try:
        res = ex.run_scenario(
            gs,
            scenario,
            seed=seed,
            duration=duration,
            dt=dt,
            max_rotor_speed=max_rotor_speed,
            command=_command_line(ctx),
        )
    except ValueError as exc:
        raise click.UsageError(str(exc)) from exc
    paths = ex.write_scenario(res, out_dir, figures=not no_figures)
    click.echo(tables.to_markdown(tables.scenario_table(res)))
    _print_written(paths, out_dir)


@click.command()
@gains_options
@sim_options
@limit_option
@click.pass_context
def nominal(
    ctx: click.Context,
    gains_dir: Path | None,
    example_gains: bool,
    controllers: tuple[str, ...],
    duration: float,
    dt: float,
    out_dir: Path,
    no_figures: bool,
    max_rotor_speed: float | None,
) -> None:
    """Table 3 and Figure 4: the nominal plant, our ITSE beside the paper's."""
    _scenario_command(
        ctx,
        "nominal",
        gains_dir,
        example_gains,
        controllers,
        0,
        duration,
        dt,
        out_dir,
        no_figures,
        max_rotor_speed,
    )


@click.command()
@gains_options
@sim_options
@limit_option
@click.option(
    "--seed", type=click.IntRange(min=0), default=0, show_default=True, help="Disturbance seed."
)
@click.pass_context
def robustness(
    ctx: click.Context,
    gains_dir: Path | None,
    example_gains: bool,
    controllers: tuple[str, ...],
    duration: float,
    dt: float,
    out_dir: Path,
    no_figures: bool,
    max_rotor_speed: float | None,
    seed: int,
) -> None:
    """Table 4 and Figure 5: +20 % mass and random disturbance, same gains."""
    _scenario_command(
        ctx,
        "robust",
        gains_dir,
        example_gains,
        controllers,
        seed,
        duration,
        dt,
        out_dir,
        no_figures,
        max_rotor_speed,
    )


@click.command()
@gains_options
@sim_options
@limit_option
@click.option(
    "--seeds",
    type=click.IntRange(min=1),
    default=ex.DEFAULT_MC_SEEDS,
    show_default=True,
    help="Number of disturbance seeds (0..N-1).",
)
@click.pass_context
def montecarlo(
    ctx: click.Context,
    gains_dir: Path | None,
    example_gains: bool,
    controllers: tuple[str, ...],
    duration: float,
    dt: float,
    out_dir: Path,
    no_figures: bool,
    max_rotor_speed: float | None,
    seeds: int,
) -> None:
    """Monte Carlo robustness: the robust scenario over N disturbance seeds, per controller
    mean, std and worst ITSE and the share of unstable runs, with a box plot."""
    from pyquad import tables

    gs = _gains(gains_dir, example_gains, controllers)
    try:
        res = ex.monte_carlo(
            gs,
            seeds,
            duration=duration,
            dt=dt,
            max_rotor_speed=max_rotor_speed,
            command=_command_line(ctx),
        )
    except ValueError as exc:
        raise click.UsageError(str(exc)) from exc
    paths = ex.write_montecarlo(res, out_dir, figures=not no_figures)
    click.echo(tables.to_markdown(tables.montecarlo_table(res)))
    _print_written(paths, out_dir)


@click.command()
@click.option(
    "--budget",
    type=click.Choice(list(ex.BUDGETS)),
    default="quick",
    show_default=True,
    help="Tuning budget per controller: quick "
    f"({ex.BUDGETS['quick'].population} x {ex.BUDGETS['quick'].iterations}, "
    "about 2-3 min in all on 2 cores) or paper (Table 2: 80 x 1000, about 8-10 min).",
)
@click.option(
    "--population",
    type=click.IntRange(min=2),
    default=None,
    help="Override the budget's population.",
)
@click.option(
    "--iterations",
    type=click.IntRange(min=0),
    default=None,
    help="Override the budget's iterations.",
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
    help="Controller (repeatable). Default: all five.",
)
@click.option(
    "--seed", type=click.IntRange(min=0), default=0, show_default=True, help="Tuner seed."
)
@click.option(
    "--workers",
    type=click.IntRange(min=1),
    default=2,
    show_default=True,
    help="Tuner worker processes.",
)
@click.option(
    "--seeds",
    type=click.IntRange(min=1),
    default=ex.DEFAULT_MC_SEEDS,
    show_default=True,
    help="Monte Carlo disturbance seeds (0..N-1).",
)
@click.option(
    "--duration",
    type=click.FloatRange(min=0, min_open=True),
    default=20.0,
    show_default=True,
    help="Simulated time, s (tuning and experiments).",
)
@click.option(
    "--dt",
    type=click.FloatRange(min=0, min_open=True),
    default=0.001,
    show_default=True,
    help="Step, s.",
)
@_limit_option(
    "Limit the rotors to this speed, rad/s, in tuning, both tables and the Monte Carlo "
    "study (an actuator limit the paper does not have; hover takes about "
    f"{HOVER_ROTOR_SPEED:.0f} rad/s). Default: none; the report then adds a check of the "
    f"tuned gains at {ex.ROTOR_LIMIT_OVER_HOVER:g}x the hover speed."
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
    OUT/report.md with the tables, figures and provenance of every number."""
    try:
        b = ex.get_budget(budget, population, iterations)
        res = ex.reproduce(
            b,
            out_dir,
            controllers=tuple(c.lower() for c in controllers) or pyquad.CONTROLLERS,
            seed=seed,
            workers=workers,
            seeds=seeds,
            duration=duration,
            dt=dt,
            max_rotor_speed=max_rotor_speed,
            resume=resume,
            figures=not no_figures,
            progress=not quiet,
            command=_command_line(ctx),
            log=lambda m: click.echo(m, err=True),
        )
    except ex.GainsError as exc:
        raise click.ClickException(str(exc)) from exc
    except ValueError as exc:
        raise click.UsageError(str(exc)) from exc
    except KeyboardInterrupt as exc:
        # The tuner checkpoints every generation: the same command with --resume continues.
        click.echo(f"\n{getattr(exc, 'message', 'interrupted')}", err=True)
        again = _command_line(ctx)
        again += "" if resume else " --resume"
        click.echo(f"continue the whole reproduction with: {again}", err=True)
        raise SystemExit(130) from exc
    click.echo(f"report: {res.report}")
    click.echo(f"wall time: {res.wall_time:.0f} s")

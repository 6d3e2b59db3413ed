"""What several commands share: the controller type, common options, the command line."""

from __future__ import annotations

import functools
import math
import shlex
from pathlib import Path
from typing import Any, Callable

import click
from click.core import ParameterSource

import pyquad
from pyquad.fileio import OutputPathError, check_output_dir, check_plot_path
from pyquad.names import check_controller
from pyquad.parallel import MAX_WORKERS
from pyquad.results import BUDGETS
from pyquad.tuning.options import MAX_POPULATION, MAX_SEED

from .errors import BadUsage, short


class ScenarioType(click.ParamType):
    """A built-in scenario's name or a scenario file's path, checked (file, key, value)
    before anything runs; the value stays as given (a name, or the path)."""

    name = "scenario"

    def get_metavar(self, param: click.Parameter, ctx: click.Context | None = None) -> str:
        return "[" + "|".join(pyquad.SCENARIOS) + "|FILE.toml]"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        text = str(value)
        if text.lower() in pyquad.SCENARIOS:
            return text.lower()
        try:
            pyquad.engine.resolve_scenario(text)
        except ValueError as exc:
            self.fail(str(exc), param, ctx)
        return text


SCENARIO = ScenarioType()


class ControllerType(click.ParamType):
    """A controller as ``pyquad.names.check_controller`` accepts it (with ``case_sensitive``
    off, "BSC" is also tried as "bsc")."""

    name = "controller"

    def __init__(self, case_sensitive: bool = True) -> None:
        self.case_sensitive = case_sensitive

    def get_metavar(self, param: click.Parameter, ctx: click.Context | None = None) -> str:
        return "[" + "|".join(pyquad.CONTROLLERS) + "|FILE.py:CLASS|FILE.so:NAME]"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        if isinstance(value, str) and not self.case_sensitive:
            value = value.lower() if value.lower() in pyquad.CONTROLLERS else value
        if not isinstance(value, str) or value in pyquad.CONTROLLERS:
            try:
                return check_controller(value)
            except ValueError as exc:
                self.fail(str(exc), param, ctx)
        from pyquad.names import controller_label

        from .lawguard import law_output_to_stderr, supervise

        try:
            with law_output_to_stderr():  # what the law's file prints at import: stderr
                ctrl = check_controller(value)
        except ValueError as exc:
            self.fail(str(exc), param, ctx)
        try:
            label = controller_label(ctrl)
        except ValueError:
            label = str(value)
        from pyquad.plugins import is_plugin_ref

        kind = "C++ plugin law" if is_plugin_ref(ctrl.rpartition(":")[0]) else "Python law"
        supervise(label, kind)  # a Python or plugin law: flown in a watched child process
        return ctrl


CTRL = ControllerType(case_sensitive=False)


class RotorLimitType(click.ParamType):
    """A rotor-speed limit: a finite number > 0, rad/s (inf and nan are refused, so that
    every result and its JSON hold a number)."""

    name = "W"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        try:
            v = float(value)
        except (TypeError, ValueError):
            v = math.nan
        if not (math.isfinite(v) and v > 0):
            self.fail(f"{value!r} is not allowed; allowed: a finite number > 0 (rad/s)", param, ctx)
        return v


ROTOR_LIMIT = RotorLimitType()


def usable_out(path: Any, option: str = "--out") -> None:
    """BadUsage (exit status 2) unless ``path`` is a directory that exists or can be created and
    written (checked before anything runs; nothing is written)."""
    try:
        check_output_dir(path, option)
    except OutputPathError as exc:
        raise BadUsage(short(str(exc))) from None


HTML_SUFFIXES = (".html", ".htm")


def usable_plot(path: Any, option: str = "--plot", *, html: bool = False) -> None:
    """BadUsage (exit status 2) unless a figure can be saved at ``path`` (a suffix matplotlib
    writes, or with ``html`` an .html page, in a writable directory)."""
    p = Path(path)
    try:
        if html and p.suffix.lower() in HTML_SUFFIXES:
            if p.is_dir():
                raise OutputPathError(f"{option}: {p} is a directory; allowed: a file name")
            check_output_dir(p.parent if str(p.parent) else ".", option)
            return
        check_plot_path(path, option)
    except OutputPathError as exc:
        msg = str(exc)
        if html and "allowed: a file ending in" in msg:
            msg += ", or .html (an interactive page)"
        raise BadUsage(short(msg)) from None


def command_line(ctx: click.Context) -> str:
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
        help="Controller (repeatable). Default: all of them (the paper's five, then those "
        "beyond it).",
    )
    @gains_set_option
    @functools.wraps(fn)
    def wrapper(*args: Any, **kw: Any) -> Any:
        return fn(*args, **kw)

    return wrapper


def duration_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    """--duration and --dt (s)."""

    @click.option(
        "--duration",
        type=click.FloatRange(min=0, min_open=True),
        default=None,
        help="Simulated time, s.  [default: the scenario's; 20 for the paper's]",
    )
    @click.option(
        "--dt",
        type=click.FloatRange(min=0, min_open=True),
        default=None,
        help="Step, s.  [default: the scenario's; 0.001 for the paper's]",
    )
    @functools.wraps(fn)
    def wrapper(*args: Any, **kw: Any) -> Any:
        return fn(*args, **kw)

    return wrapper


def seed_option(help: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """--seed (an integer 0..MAX_SEED, default 0); ``help`` says what it seeds."""
    return click.option(
        "--seed",
        type=click.IntRange(min=0, max=MAX_SEED),
        default=0,
        show_default=True,
        help=help,
    )


def workers_option(what: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """--workers (local processes, default 2, bounded as the Evaluator bounds them)."""
    return click.option(
        "--workers",
        type=click.IntRange(min=1, max=MAX_WORKERS),
        default=2,
        show_default=True,
        help=f"{what}, at most {MAX_WORKERS}.",
    )


def dask_option(what: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """--dask ADDRESS (default none: local processes)."""
    return click.option(
        "--dask",
        "dask_address",
        metavar="ADDRESS",
        default=None,
        help=f"{what} on a Dask cluster (scheduler address) instead of local processes. "
        "Default: none (local processes, see --workers).",
    )


def flight_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    """--scenario (default nominal) and --duration (default the scenario's) of one flight
    (simulate, animate)."""
    fn = click.option(
        "--duration",
        type=float,
        default=None,
        help="Simulated time, s. Default: the scenario's [run] duration (20 s in the built-ins).",
    )(fn)
    return click.option(
        "--scenario", type=SCENARIO, default="nominal", show_default=True, help="Scenario to fly."
    )(fn)


#: --tuned [SET]: the shipped gains tuned with the paper's budget, or a shipped league's
#: median-seed gains (simulate, animate).
tuned_option = click.option(
    "--tuned",
    is_flag=False,
    flag_value="paper",
    default=None,
    metavar="[SET]",
    help="Use shipped tuned gains: alone, those tuned with the paper's full budget; with a "
    "set's name (paper, or a shipped league's protocol such as realistic), that set's.",
)


def gains_set_option(fn: Callable[..., Any]) -> Callable[..., Any]:
    """--gains-set NAME: a shipped gains set for the table commands."""
    return click.option(
        "--gains-set",
        default=None,
        metavar="NAME",
        help="A shipped gains set: paper (the default tuned gains) or a shipped league's "
        "median-seed gains (its protocol's name, e.g. realistic). Default: paper.",
    )(fn)


def limit_option(help: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """--max-rotor-speed (rad/s, default none) with the command's own help text."""
    return click.option(
        "--max-rotor-speed",
        type=ROTOR_LIMIT,
        default=None,
        metavar="W",
        help=help + " Default: none (the paper's unlimited rotors).",
    )


def budget_options(
    what: str, quick_time: str = "", paper_time: str = "", min_population: int = 2
) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """--budget (quick by default) and the --population and --iterations that override it:
    the options of a command that tunes every law (reproduce, readings). ``what`` is what
    one budget tunes; ``quick_time``, ``paper_time`` what each costs, if known."""
    quick = BUDGETS["quick"]
    lowest = "at most" if min_population <= 2 else f"{min_population} to"
    options = [
        click.option(
            "--budget",
            type=click.Choice(list(BUDGETS)),
            default="quick",
            show_default=True,
            help=f"Tuning budget per {what}: quick ({quick.population} x {quick.iterations}"
            f"{quick_time}) or paper (Table 2: 80 x 1000{paper_time}).",
        ),
        click.option(
            "--population",
            type=click.IntRange(min=min_population, max=MAX_POPULATION),
            default=None,
            help=f"Override the budget's population ({lowest} {MAX_POPULATION}). "
            "Default: the budget's.",
        ),
        click.option(
            "--iterations",
            type=click.IntRange(min=0),
            default=None,
            help="Override the budget's iterations. Default: the budget's.",
        ),
    ]

    def decorate(fn: Callable[..., Any]) -> Callable[..., Any]:
        for option in reversed(options):
            fn = option(fn)
        return fn

    return decorate

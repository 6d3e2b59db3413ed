"""``quadbench league``: every law tuned alike under a protocol over tuner seeds and judged
on held-out flights, recorded in one SQLite database; ``league report``: the leaderboard,
its tables, figures and page; ``league export``: each law's median-seed gains.
``quadbench protocols``: the shipped protocols, listed and shown."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from .db_commands import db_option, out_option, run_into, write_into
from .errors import short
from .options import CTRL, dask_option, workers_option


class ProtocolType(click.ParamType):
    """A shipped protocol's name or a protocol file's path, read and checked at once."""

    name = "protocol"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        from pyquad.league.protocol import ProtocolError, load_protocol

        try:
            load_protocol(str(value))
        except ProtocolError as exc:
            self.fail(short(str(exc)), param, ctx)
        return str(value)


PROTOCOL = ProtocolType()


def _laws(values: tuple[str, ...], ctx: click.Context) -> list[str]:
    """--ctrl values: "all" (or none) is every built-in law; others as CTRL checks them."""
    from pyquad import CONTROLLERS

    out: list[str] = []
    for v in values or ("all",):
        for law in CONTROLLERS if v.lower() == "all" else (CTRL.convert(v, None, ctx),):
            if law not in out:
                out.append(law)
    return out


@click.group(invoke_without_command=True)
@click.option(
    "--protocol",
    type=PROTOCOL,
    default="realistic",
    show_default=True,
    help="The protocol: a shipped name (`quadbench protocols`) or a protocol file.",
)
@click.option(
    "--db",
    "db_path",
    type=click.Path(path_type=Path, dir_okay=False),
    default=None,
    help="The league's SQLite database (created, or extended under the same protocol). "
    "Default: none (required).",
)
@click.option(
    "--ctrl",
    "laws",
    multiple=True,
    metavar="[all|NAME|FILE.py:CLASS|FILE.so:NAME]",
    help="Law to enter (repeatable): a built-in name, a Python law, or all. Default: all "
    "built-in laws.",
)
@click.option(
    "--budget",
    type=click.Choice(["full", "quick"]),
    default="full",
    show_default=True,
    help="full: the protocol as written; quick: 800 evaluations per tuning (40 x 20), 3 "
    "tuner seeds, 2 seeds per test (a smoke run; its own database).",
)
@workers_option("Tunings at once (local worker processes)")
@dask_option("Run whole tunings as tasks")
@click.option("--no-progress", is_flag=True, help="No progress bar. Default: off.")
@click.pass_context
def league(
    ctx: click.Context,
    protocol: str,
    db_path: Path | None,
    laws: tuple[str, ...],
    budget: str,
    workers: int,
    dask_address: str | None,
    no_progress: bool,
) -> None:
    """The league: every law tuned alike under a protocol over tuner seeds, then judged on
    held-out flights, recorded in --db; a rerun skips what is done and resumes the rest.

    \b
    quadbench league --protocol realistic --budget quick --db q.sqlite
    quadbench league report --db q.sqlite --out q
    quadbench league export --db q.sqlite --out q-gains
    """
    if ctx.invoked_subcommand is not None:
        return
    if db_path is None:
        raise click.UsageError("--db: give the league's database file", ctx)
    from pyquad.league.runner import run_league
    from pyquad.league.store import LeagueError

    names = _laws(laws, ctx)
    run_into(db_path, "tunings", LeagueError, lambda: run_league(
        db_path, names, protocol, budget=budget, workers=workers, dask_address=dask_address,
        progress=not no_progress,
    ))  # fmt: skip


DB_OPTION = db_option("league")


@league.command("report")
@DB_OPTION
@out_option("league-report", "Output directory of the leaderboard, tables, figures and index.html.")
@click.option("--no-figures", is_flag=True, help="Tables and JSON only. Default: off.")
def report(db_path: Path, out_dir: Path, no_figures: bool) -> None:
    """The leaderboard of a league: scores with intervals, pairwise tests, conditions."""
    from pyquad.league.report import league_report
    from pyquad.league.store import LeagueError

    write_into(out_dir, "files", LeagueError,
               lambda: league_report(db_path, out_dir, figures=not no_figures))  # fmt: skip


@league.command("export")
@DB_OPTION
@out_option("league-gains", "Directory of the gains files (DIR/<ctrl>.json).")
def export(db_path: Path, out_dir: Path) -> None:
    """Each law's median-seed gains as gains files (`--gains-dir DIR` of the table commands)."""
    from pyquad.league.export import export_gains
    from pyquad.league.store import LeagueError

    write_into(out_dir, "gains files", LeagueError, lambda: export_gains(db_path, out_dir))


@click.group(invoke_without_command=True)
@click.pass_context
def protocols(ctx: click.Context) -> None:
    """The shipped league protocols, one line each; 'protocols show NAME' prints one's file.

    Every --protocol takes one of these names or the path of your own file (docs/league.md
    has the keys, units and defaults)."""
    if ctx.invoked_subcommand is None:
        from pyquad.league.protocol import builtin_protocols

        names = builtin_protocols()
        width = max(map(len, names), default=0)
        for name, description in names.items():
            click.echo(f"{name:<{width}}  {description}")


@protocols.command()
@click.argument("protocol", type=PROTOCOL)
def show(protocol: str) -> None:
    """Print the TOML file of a shipped protocol (or of a path)."""
    from pyquad.league.protocol import protocol_text

    click.echo(protocol_text(protocol), nl=False)

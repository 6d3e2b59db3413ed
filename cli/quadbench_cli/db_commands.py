"""What the commands over a study's or a league's SQLite database share: the --db and
--out options, how a run into the database stops (Ctrl-C, a refused file, a failing law)
and what report and export print."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from .errors import BadUsage, short
from .options import usable_out


def db_option(kind: str) -> Callable:
    """--db of the commands that read or extend a ``kind`` ("study", "league") database."""
    return click.option(
        "--db",
        "db_path",
        type=click.Path(path_type=Path, dir_okay=False),
        required=True,
        help=f"The {kind}'s SQLite database. Default: none (required).",
    )


def out_option(default: str, help: str) -> Callable:
    return click.option(
        "--out",
        "out_dir",
        type=click.Path(path_type=Path, file_okay=False),
        default=Path(default),
        show_default=True,
        help=help,
    )


def failed(exc: Exception, own: type[Exception]) -> click.ClickException:
    """The database's own errors and a law failing while flying exit 1; bad input, 2."""
    from pyquad.controllers import ControllerError

    if isinstance(exc, (own, ControllerError)):
        return click.ClickException(short(str(exc)))
    return BadUsage(short(str(exc)))


def run_into(db_path: Path, what: str, own: type[Exception], run: Callable[[], dict]) -> None:
    """``run()`` (the study's or league's runner, giving its counts) into ``db_path``; Ctrl-C
    says where the finished ``what`` ("runs", "tunings") are and how to go on (exit 130)."""
    try:
        counts = run()
    except KeyboardInterrupt:
        click.echo(
            f"\ninterrupted; finished {what} are in {db_path}. Rerun the same command to go on.",
            err=True,
        )
        raise click.exceptions.Exit(130) from None
    except ValueError as exc:
        raise failed(exc, own) from exc
    click.echo(
        f"{db_path}: {counts['planned']} {what} planned, {counts['done_before']} already done, "
        f"{counts['ran']} run now"
    )


def write_into(out_dir: Path, what: str, own: type[Exception], make: Callable[[], Any]) -> None:
    """``make()`` writing ``what`` ("files", "gains files") into a usable ``out_dir``."""
    usable_out(out_dir)
    try:
        paths = make()
    except ValueError as exc:
        raise failed(exc, own) from exc
    click.echo(f"wrote {len(paths)} {what} into {out_dir}")

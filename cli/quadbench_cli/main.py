"""Entry point of the ``quadbench`` command: one module per command group."""

from __future__ import annotations

import os
import sys
import traceback
from typing import Any

import click

from pyquad import __version__

from .engine_commands import bench, params, simulate
from .errors import to_click
from .map_commands import map_command
from .margin_commands import margins_command
from .pareto_commands import pareto_command
from .readings_commands import readings
from .reproduce_commands import reproduce
from .scenario_commands import scenarios
from .study_commands import study
from .table_commands import montecarlo, nominal, robustness
from .tune_commands import tune


class QuadbenchGroup(click.Group):
    """Every error of a command becomes a short message and an exit status (errors.py);
    with ``--debug`` the traceback is shown."""

    def invoke(self, ctx: click.Context) -> Any:
        debug = bool(ctx.params.get("debug"))
        try:
            return super().invoke(ctx)
        except (click.exceptions.Exit, click.exceptions.Abort):
            raise
        except BrokenPipeError:
            # The reader went away (`quadbench ... | head`): stop quietly, as Unix tools do.
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            raise click.exceptions.Exit(141) from None
        except KeyboardInterrupt:
            if debug:
                raise
            click.echo("\ninterrupted", err=True)
            raise click.exceptions.Exit(130) from None
        except click.ClickException as exc:
            if debug and exc.__cause__ is not None:
                traceback.print_exception(exc.__cause__)
            raise
        except Exception as exc:
            if debug:
                raise
            raise to_click(exc) from exc


@click.group(cls=QuadbenchGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="quadbench")
@click.option(
    "--debug",
    is_flag=True,
    help="Show the full traceback of an error instead of a short message. Default: off.",
)
def cli(debug: bool) -> None:
    """quadbench: an open benchmark of quadcopter trajectory-tracking controllers.

    Exit status: 0 done, 1 the run failed (disk full, a worker died, a checkpoint
    refused, a controller raised), 2 a usage error (a bad option or output), 130 Ctrl-C.
    """


for _command in (
    params,
    simulate,
    bench,
    tune,
    nominal,
    robustness,
    montecarlo,
    margins_command,
    map_command,
    pareto_command,
    reproduce,
    scenarios,
    readings,
    study,
):
    cli.add_command(_command)

if __name__ == "__main__":  # pragma: no cover
    cli()

"""Entry point of the ``quadbench`` command: one module per command group."""

from __future__ import annotations

import click

from pyquad import __version__

from .engine_commands import bench, params, simulate
from .reproduce_commands import reproduce
from .table_commands import montecarlo, nominal, robustness
from .tune_commands import tune


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="quadbench")
def cli() -> None:
    """quadbench: an open benchmark of quadcopter trajectory-tracking controllers."""


for _command in (params, simulate, bench, tune, nominal, robustness, montecarlo, reproduce):
    cli.add_command(_command)

if __name__ == "__main__":  # pragma: no cover
    cli()

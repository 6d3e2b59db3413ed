"""Entry point of the ``quadbench`` command."""

from __future__ import annotations

import click

from pyquad import __version__

from .engine_commands import bench, params, simulate


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="quadbench")
def cli() -> None:
    """quadbench: an open benchmark of quadcopter trajectory-tracking controllers."""


cli.add_command(params)
cli.add_command(simulate)
cli.add_command(bench)


def _register_optional() -> None:
    # Commands that live in their own modules (tuning, experiments) register here.
    try:
        from .tune_commands import tune
    except ImportError:
        return
    cli.add_command(tune)


_register_optional()

if __name__ == "__main__":  # pragma: no cover
    cli()

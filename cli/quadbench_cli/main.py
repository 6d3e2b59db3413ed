"""Entry point of the ``quadbench`` command."""

from __future__ import annotations

import importlib
import importlib.util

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
    # Command groups that live in their own modules register here once they exist;
    # an error inside such a module is not hidden.
    for module, names in (
        ("tune_commands", ("tune",)),
        ("experiment_commands", ("nominal", "robustness", "montecarlo", "reproduce")),
    ):
        if importlib.util.find_spec(f"{__package__}.{module}") is None:
            continue
        mod = importlib.import_module(f"{__package__}.{module}")
        for name in names:
            if hasattr(mod, name):
                cli.add_command(getattr(mod, name))


_register_optional()

if __name__ == "__main__":  # pragma: no cover
    cli()

"""quadbench scenarios: the built-in scenario files, listed and shown."""

from __future__ import annotations

import click

from pyquad.scenarios import builtin_scenarios, scenario_text

from .options import SCENARIO


@click.group(invoke_without_command=True)
@click.pass_context
def scenarios(ctx: click.Context) -> None:
    """The built-in scenarios, one line each; 'scenarios show NAME' prints one's file.

    Every command's --scenario takes one of these names or the path of your own file
    (docs/scenarios.md has the keys, units and defaults)."""
    if ctx.invoked_subcommand is None:
        names = builtin_scenarios()
        width = max(map(len, names))
        for name, description in names.items():
            click.echo(f"{name:<{width}}  {description}")


@scenarios.command()
@click.argument("scenario", type=SCENARIO)
def show(scenario: str) -> None:
    """Print the TOML file of a built-in scenario (or of a path)."""
    click.echo(scenario_text(scenario), nl=False)

"""Entry point of the ``quadbench`` command: one module per command group, imported only
when its command runs, so that ``quadbench --help`` and a short command start fast."""

from __future__ import annotations

import importlib
import os
import sys
import traceback
from typing import Any

import click

#: Every command: its module in this package, the click command's name there, and its
#: one-line help as ``quadbench --help`` lists it (so listing them imports none;
#: tests/python/test_startup.py checks each line against the command's own help).
COMMANDS: dict[str, tuple[str, str, str]] = {
    "animate": ("animate_commands", "animate",
        "Animate flights: each law's vehicle, reference and trail in 3-D, from its recording."),
    "bench": ("engine_commands", "bench",
        'Engine speed on one core: 20 s runs per second in the scalar and the batched engine.'),
    "league": ("league_commands", "league",
        "The league: every law tuned alike under a protocol over tuner seeds, then judged on "
        "held-out flights, recorded in --db; a rerun skips what is done and resumes the rest."),
    "map": ("map_commands", "map_command",
        'Robustness map: per controller, stability (every seed) and worst ITSE on a grid of '
        'two uncertainties, the others held at the base scenario; a heatmap per controller '
        "with the stability boundary, an overlay of all boundaries, the paper's point marked."),
    "margins": ("margin_commands", "margins_command",
        'Robustness margins: per controller, how far the plant mass (low and high), the '
        'disturbance amplitude, the input delay, the motor time constant, the rotor-speed cap'
        ' and the sensor noise can move from the base scenario, the others held, before some '
        "seed's run diverges."),
    "montecarlo": ("table_commands", "montecarlo",
        'Monte Carlo robustness: the robust scenario over N disturbance seeds, per controller'
        ' mean, std and worst ITSE and the share of unstable runs, with a box plot.'),
    "nominal": ("table_commands", "nominal",
        "Table 3 and Figure 4: the nominal plant, our ITSE beside the paper's (or any "
        "scenario's table with --scenario)."),
    "params": ("engine_commands", "params",
        "List a controller's parameters and their Table 2 bounds."),
    "pareto": ("pareto_commands", "pareto_command",
        'Pareto fronts of ITSE against an effort measure (NSGA-II, pymoo).'),
    "protocols": ("league_commands", "protocols",
        "The shipped league protocols, one line each; 'protocols show NAME' prints one's file."),
    "readings": ("readings_commands", "readings",
        'Re-run Tables 3 and 4, tuning included, under each reading of what the paper leaves '
        'open (run length, disturbance as acceleration or force, its random draw, filtered or'
        ' exact position derivatives, corner unit, tilt limit, rotor cap), and compare each '
        "with the paper: Table 3's pairwise ranking, Table 4's verdicts."),
    "reproduce": ("reproduce_commands", "reproduce",
        'Tune all five controllers, run Tables 3 and 4 and the Monte Carlo study, and write '
        'OUT/report.md with the tables, figures and provenance of every number.'),
    "robustness": ("table_commands", "robustness",
        'Table 4 and Figure 5: +20 % mass and random disturbance, same gains (or any '
        "scenario's table with --scenario)."),
    "scenarios": ("scenario_commands", "scenarios",
        "The built-in scenarios, one line each; 'scenarios show NAME' prints one's file."),
    "simulate": ("engine_commands", "simulate",
        'Run one closed-loop simulation on the spiral and report its ITSE.'),
    "study": ("study_commands", "study",
        'Run an optimizer study: every (controller, optimizer, seed) through the tuner with '
        'the same budget, recorded in --db; a rerun skips finished runs and resumes the '
        'others.'),
    "tune": ("tune_commands", "tune",
        "Tune a controller's gains by minimising ITSE (the paper's FPA-GA by default)."),
}  # fmt: skip


def load_command(name: str) -> click.Command:
    """The click command ``name`` of COMMANDS, its module imported now."""
    module, attribute, _ = COMMANDS[name]
    command = getattr(importlib.import_module(f"{__package__}.{module}"), attribute)
    assert isinstance(command, click.Command) and command.name == name, (name, command)
    return command


class QuadbenchGroup(click.Group):
    """The commands of COMMANDS, each imported when it runs (click's lazy-group pattern);
    every error of a command becomes a short message and an exit status (errors.py); with
    ``--debug`` the traceback is shown."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(COMMANDS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        return load_command(cmd_name) if cmd_name in COMMANDS else None

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        """The command list from COMMANDS' help lines, importing no command module."""
        names = self.list_commands(ctx)
        limit = formatter.width - 6 - max(len(n) for n in names)
        # a bare Command shortens each line exactly as the real one would
        rows = [(n, click.Command(n, help=COMMANDS[n][2]).get_short_help_str(limit)) for n in names]
        with formatter.section("Commands"):
            formatter.write_dl(rows)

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
            from .errors import to_click  # imports the pyquad error types: only on an error

            raise to_click(exc) from exc


@click.group(cls=QuadbenchGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="quadbench", prog_name="quadbench")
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


def main() -> None:
    """The ``quadbench`` command (the console script and ``python -m quadbench_cli.main``):
    ``cli`` as a program of its own, so a Python law may be flown in a watched child
    process (lawguard.py), which ``cli`` called from other Python code never is."""
    from .lawguard import enable

    enable()
    cli()


if __name__ == "__main__":  # pragma: no cover
    main()

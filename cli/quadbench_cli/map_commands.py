"""``quadbench map``: each controller's stability and worst ITSE on a grid of two
uncertainties, written as JSON and CSV per controller, a summary table (md, csv, tex),
a heatmap per controller and an overlay of the boundaries (png, pdf)."""

from __future__ import annotations

from typing import Any

import click

from pyquad.render.map_tables import summary_table, write_map
from pyquad.render.tables import to_markdown
from pyquad.studies.map_grid import (
    DEFAULT_POINTS,
    DEFAULT_X,
    DEFAULT_Y,
    MAX_POINTS,
    RANGE_TEXT,
    parse_span,
)
from pyquad.studies.maps import robustness_map
from pyquad.studies.margin_axes import AXES
from pyquad.studies.margin_common import DEFAULT_MARGIN_SEEDS
from pyquad.tuning.errors import CheckpointError

from .options import (
    command_line,
    dask_option,
    duration_options,
    gains_options,
    usable_out,
    workers_option,
)
from .table_commands import _gains, _print_written, output_options, scenario_option

_AXES_HELP = (
    "mass (plant-mass ratio), disturbance (amplitude multiplier), delay (input delay, ms), "
    "tau (motor time constant, ms), cap (rotor-speed cap, rad/s), noise (sensor-noise multiplier)"
)


def _span(text: str | None, option: str) -> tuple[float, float] | None:
    if text is None:
        return None
    try:
        return parse_span(text, option)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint=option) from None


@click.command()
@gains_options
@duration_options
@output_options
@scenario_option("robust")
@click.option(
    "--x",
    "x_axis",
    type=click.Choice(tuple(AXES)),
    default=DEFAULT_X,
    show_default=True,
    help=f"Axis across the map: {_AXES_HELP}.",
)
@click.option(
    "--y",
    "y_axis",
    type=click.Choice(tuple(AXES)),
    default=DEFAULT_Y,
    show_default=True,
    help="Axis up the map (another of --x's).",
)
@click.option(
    "--x-range",
    metavar="LO:HI",
    default=None,
    help=f"Range of --x, in its unit; it must contain the base scenario's value. "
    f"Default: {RANGE_TEXT}.",
)
@click.option(
    "--y-range",
    metavar="LO:HI",
    default=None,
    help="Range of --y, as --x-range. Default: as for --x-range.",
)
@click.option(
    "--points",
    type=click.IntRange(2, MAX_POINTS),
    default=DEFAULT_POINTS,
    show_default=True,
    help="Values along each axis (geometric for mass and cap).",
)
@click.option(
    "--seeds",
    type=click.IntRange(min=1),
    default=DEFAULT_MARGIN_SEEDS,
    show_default=True,
    help="Disturbance/noise seeds 0..K-1, K at most 100,000; a cell is stable only if every "
    "seed's run is.",
)
@click.option(
    "--resume",
    is_flag=True,
    help="Continue the map checkpointed in --out (same settings). Default: start "
    "a new map (refused if --out holds one).",
)
@workers_option(
    "Workers the runs of a row are dealt out to: threads for built-in and compiled laws "
    "(the engine's kernels sharing them), else processes (with --dask: chunks per batch, "
    "set it to the cluster's worker count)"
)
@dask_option("Fly the rows")
@click.option("--no-progress", is_flag=True, help="No progress bar on stderr. Default: shown.")
@click.pass_context
def map_command(ctx: click.Context, **kw: Any) -> None:
    """Robustness map: per controller, stability (every seed) and worst ITSE on a grid of
    two uncertainties, the others held at the base scenario; a heatmap per controller with
    the stability boundary, an overlay of all boundaries, the paper's point marked."""
    usable_out(kw["out_dir"])
    x_range, y_range = _span(kw["x_range"], "--x-range"), _span(kw["y_range"], "--y-range")
    gs = _gains(kw["gains_dir"], kw["example_gains"], kw["controllers"], kw.get("gains_set"))
    command = command_line(ctx)
    try:
        res = robustness_map(
            gs,
            kw["scenario"],
            x=kw["x_axis"],
            y=kw["y_axis"],
            x_range=x_range,
            y_range=y_range,
            points=kw["points"],
            seeds=kw["seeds"],
            duration=kw["duration"],
            dt=kw["dt"],
            workers=kw["workers"],
            dask_address=kw["dask_address"],
            checkpoint_dir=kw["out_dir"],
            resume=kw["resume"],
            progress=not kw["no_progress"],
            command=command,
        )
    except KeyboardInterrupt:
        again = command if kw["resume"] else f"{command} --resume"
        click.echo(
            f"\nthe map's checkpoint holds every finished row; resume with: {again}", err=True
        )
        raise
    except ValueError as exc:
        if isinstance(exc, CheckpointError):
            raise
        from .errors import usage_error

        raise usage_error(exc, _option_name(str(exc))) from exc
    paths = write_map(res, kw["out_dir"], figures=not kw["no_figures"])
    click.echo(to_markdown(summary_table(res)))
    _print_written(paths, kw["out_dir"])


def _option_name(msg: str) -> str:
    """The study's argument names as the command's options (x_range: -> --x-range:)."""
    for name, opt in (("x_range", "--x-range"), ("y_range", "--y-range"), ("range", "range")):
        if msg.startswith(f"{name}:"):
            return opt + msg[len(name) :]
    return msg


map_command.name = "map"

"""``quadbench margins``: each controller's robustness margin along each uncertainty axis,
written as a table (md, csv, tex, json) and a chart (png, pdf)."""

from __future__ import annotations

from typing import Any

import click

from pyquad.render.margin_tables import margins_table, write_margins
from pyquad.render.tables import to_markdown
from pyquad.studies.margin_axes import AXES, parse_range
from pyquad.studies.margins import DEFAULT_MARGIN_SEEDS, DEFAULT_TOLERANCE, margins

from .options import (
    command_line,
    dask_option,
    duration_options,
    gains_options,
    usable_out,
    workers_option,
)
from .table_commands import _gains, _print_written, output_options, scenario_option

_RANGES = ", ".join(f"{a.name} {a.range_text} {a.unit}" for a in AXES.values())


def _ranges(texts: tuple[str, ...]) -> dict[str, tuple[float, float]]:
    out = {}
    for t in texts:
        try:
            axis, lo, hi = parse_range(t)
        except ValueError as exc:
            raise click.BadParameter(str(exc), param_hint="--range") from None
        out[axis] = (lo, hi)
    return out


@click.command()
@gains_options
@duration_options
@output_options
@scenario_option("robust")
@click.option(
    "--axis",
    "axes",
    type=click.Choice(tuple(AXES)),
    multiple=True,
    help="Uncertainty axis (repeatable): mass (plant-mass ratio, low and high), disturbance "
    "(amplitude multiplier), delay (input delay, ms), tau (motor time constant, ms), cap "
    "(lowest rotor-speed cap, rad/s), noise (sensor-noise multiplier). Default: all.",
)
@click.option(
    "--seeds",
    type=click.IntRange(min=1),
    default=DEFAULT_MARGIN_SEEDS,
    show_default=True,
    help="Disturbance/noise seeds 0..K-1, K at most 100,000; a value is stable only if every "
    "seed's run is.",
)
@click.option(
    "--performance",
    type=click.FloatRange(min=1),
    default=None,
    metavar="X",
    help="Also require every seed's ITSE <= X times the base's worst ITSE (a performance "
    "margin; X >= 1). Default: none (stability only).",
)
@click.option(
    "--tolerance",
    type=float,
    default=DEFAULT_TOLERANCE,
    show_default=True,
    help="Relative tolerance of each margin, a fraction of its value (0.005 = 0.5 %; the "
    "delay's is at least one step).",
)
@click.option(
    "--range",
    "ranges",
    multiple=True,
    metavar="AXIS=LO:HI",
    help=f"Search range of an axis, in its unit (repeatable). Default: {_RANGES}.",
)
@workers_option("Worker processes (one margin search per task)")
@dask_option("Run the searches")
@click.option("--no-progress", is_flag=True, help="No progress bar on stderr. Default: shown.")
@click.pass_context
def margins_command(ctx: click.Context, **kw: Any) -> None:
    """Robustness margins: per controller, how far the plant mass (low and high), the
    disturbance amplitude, the input delay, the motor time constant, the rotor-speed cap
    and the sensor noise can move from the base scenario, the others held, before some
    seed's run diverges. Bracketing and bisection to --tolerance."""
    usable_out(kw["out_dir"])
    ranges = _ranges(kw["ranges"])
    gs = _gains(kw["gains_dir"], kw["example_gains"], kw["controllers"], kw.get("gains_set"))
    if not (0 < kw["tolerance"] < 1):
        raise click.BadParameter(
            f"{kw['tolerance']!r} is not allowed; allowed: a fraction 0 < tolerance < 1 "
            "(0.005 = 0.5 %)",
            param_hint="--tolerance",
        )
    try:
        res = margins(
            gs,
            kw["scenario"],
            axes=kw["axes"],
            seeds=kw["seeds"],
            tolerance=kw["tolerance"],
            performance=kw["performance"],
            ranges=ranges,
            duration=kw["duration"],
            dt=kw["dt"],
            workers=kw["workers"],
            dask_address=kw["dask_address"],
            progress=not kw["no_progress"],
            command=command_line(ctx),
        )
    except ValueError as exc:
        from .errors import usage_error

        raise usage_error(exc) from exc
    paths = write_margins(res, kw["out_dir"], figures=not kw["no_figures"])
    click.echo(to_markdown(margins_table(res)))
    _print_written(paths, kw["out_dir"])


margins_command.name = "margins"

"""``quadbench params``, ``simulate`` and ``bench``."""

from __future__ import annotations

import sys
from pathlib import Path

import click
import numpy as np

import pyquad
from pyquad.fileio import dumps_json
from pyquad.gains_sets import GainsError, load_one
from pyquad.names import controller_label
from pyquad.studies.bench import MAX_BATCH, MAX_REPEAT
from pyquad.studies.single_run import single_run
from pyquad.values import MAX_THREADS

from .options import (
    CTRL,
    HTML_SUFFIXES,
    SCENARIO,
    flight_options,
    limit_option,
    seed_option,
    tuned_option,
    usable_plot,
)


@click.command()
@click.option("--ctrl", "controller", type=CTRL, required=True, help="Controller.")
@click.option("--json", "as_json", is_flag=True, help="Print JSON instead of a table.")
def params(controller: str, as_json: bool) -> None:
    """List a controller's parameters and their Table 2 bounds."""
    spec = pyquad.param_spec(controller)
    if as_json:
        rows = [
            {"name": n, "lower": float(lo), "upper": float(hi)}
            for n, lo, hi in zip(spec.names, spec.lower, spec.upper)
        ]
        click.echo(
            dumps_json({"controller": controller_label(controller), "parameters": rows}, indent=2)
        )
        return
    click.echo(f"{controller_label(controller)}: {len(spec)} parameters ({spec.description})")
    click.echo(f"{'name':<14}{'lower':>10}{'upper':>10}")
    for n, lo, hi in zip(spec.names, spec.lower, spec.upper):
        click.echo(f"{n:<14}{lo:>10g}{hi:>10g}")


def _load(controller: str, gains_file: Path | None, tuned: bool) -> np.ndarray:
    try:
        return load_one(controller, gains_file, tuned=tuned)
    except GainsError as exc:
        raise click.BadParameter(str(exc), param_hint="--tuned" if tuned else "--gains") from exc
    except ValueError as exc:
        raise click.UsageError(str(exc)) from exc


@click.command()
@click.option("--ctrl", "controller", type=CTRL, required=True, help="Controller.")
@click.option(
    "--gains",
    "gains_file",
    type=click.Path(path_type=Path, dir_okay=False),
    help="Gains JSON file; default: the shipped example gains.",
)
@tuned_option
@flight_options
@click.option(
    "--dt",
    type=float,
    default=None,
    help="Step, seconds. Default: the scenario's [run] dt (0.001 s in the built-ins).",
)
@seed_option("Disturbance seed (robust scenario).")
@limit_option("Limit the rotors to W rad/s (not in the paper; docs/model.md).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@click.option(
    "--plot",
    "plot_file",
    type=click.Path(path_type=Path),
    help="Save a figure of the run (PNG, PDF, ...; .html: one interactive page, the 3-D "
    "path to rotate). Default: no figure.",
)
def simulate(
    controller: str,
    gains_file: Path | None,
    tuned: bool,
    scenario: str,
    duration: float | None,
    dt: float | None,
    seed: int,
    max_rotor_speed: float | None,
    as_json: bool,
    plot_file: Path | None,
) -> None:
    """Run one closed-loop simulation on the spiral and report its ITSE."""
    if plot_file is not None:
        usable_plot(plot_file, html=True)
    gains = _load(controller, gains_file, tuned)
    source = "tuned" if tuned else str(gains_file) if gains_file else "example"
    from pyquad.controllers import ControllerError

    from .lawguard import law_output_to_stderr

    try:
        with law_output_to_stderr(as_json):  # a law's prints go to stderr, not in the JSON
            res, summary = single_run(
                controller,
                gains,
                scenario,
                duration,
                dt,
                seed,
                max_rotor_speed=max_rotor_speed,
                gains_source=source,
            )
    except ControllerError:
        raise  # a law that failed while flying: a run failure (status 1), as in every command
    except ValueError as exc:
        raise click.UsageError(str(exc)) from exc
    if plot_file is not None:
        if plot_file.suffix.lower() in HTML_SUFFIXES:
            from pyquad.render.plot_page import plot_run_html as plot_run
        else:
            from pyquad.render.plots import plot_run

        plot_run(res, plot_file)
        summary["plot"] = str(plot_file)
    if as_json:
        click.echo(dumps_json(summary))
        return
    line = f"{summary['controller']:<5} {scenario:<8} ITSE {res.itse:.6g}  status {res.status}"
    if res.status != "ok":
        line += f" at t = {res.t_end:g} s ({res.reason})"
    click.echo(line)
    if len(res.t):
        up = ", ".join(f"{v:.3g}" for v in summary["U_peak"])
        click.echo(
            f"      peak |U1..U4| {up} (T/W {summary['thrust_to_weight']:.1f}); peak rotor speed"
            f" {summary['rotor_speed_peak']:.0f} rad/s ({summary['rotor_speed_ratio']:.1f}x"
            f" hover); peak tilt {summary['tilt_peak_deg']:.1f} deg"
        )
    if plot_file is not None:
        click.echo(f"      plot: {plot_file}")


@click.command()
@click.option(
    "--repeat",
    type=click.IntRange(min=1, max=MAX_REPEAT),
    default=32,
    show_default=True,
    help=f"Simulations timed per controller and engine, at most {MAX_REPEAT}.",
)
@click.option(
    "--batch",
    type=click.IntRange(min=1, max=MAX_BATCH),
    default=80,
    show_default=True,
    help=f"Kept for scripts; the batched engine's batch is --repeat (at most {MAX_BATCH}).",
)
@click.option(
    "--ctrl",
    "controllers",
    type=CTRL,
    multiple=True,
    help="Controller to time (repeatable; a Python law as FILE.py:CLASS, a C++ plugin law "
    "as FILE.so:NAME).  [default: every "
    "built-in law]",
)
@click.option(
    "--scenario",
    type=SCENARIO,
    default="nominal",
    show_default=True,
    help="Scenario flown (its features' cost shows in ns/step; its run length is not used: "
    "every run is 20 s).",
)
@click.option(
    "--simd",
    type=click.Choice(["auto", *pyquad._core.simd_targets()]),
    default="auto",
    show_default=True,
    help="Instruction set of the batched engine: auto (the CPU's best) or one this CPU "
    "has, to measure a narrower machine.",
)
@click.option(
    "--threads",
    type=click.IntRange(min=1, max=MAX_THREADS),
    default=1,
    show_default=True,
    help="Kernels the batched engine flies its runs on at once, each on a thread (the "
    "scalar engine stays on one core): how it scales over cores.",
)
@click.option(
    "--startup",
    is_flag=True,
    help="Time what a short command pays instead: quadbench --help against Python importing "
    "numpy, the worker pool's start, an 8-generation tune on 1 and 2 workers, a one-row "
    "evaluate in each engine (best of 5, as ratios). Default: off.",
)
@click.option("--json", "as_json", is_flag=True, help="Print JSON.")
def bench(
    repeat: int,
    batch: int,
    controllers: tuple[str, ...],
    scenario: str,
    simd: str,
    threads: int,
    startup: bool,
    as_json: bool,
) -> None:
    """Engine speed on one core: 20 s runs per second in the scalar and the batched engine.

    Every run flies the example gains the whole 20 s (no early abandon); the speed-up is
    the batched engine's runs per second over the scalar engine's. With --startup, the
    start-up costs of the command line, the worker pool and a short tune instead.
    """
    if startup:
        return _bench_startup(as_json)
    from pyquad.studies.bench import run_bench

    from .lawguard import law_output_to_stderr

    with law_output_to_stderr(as_json):  # a Python law's prints go to stderr, not the JSON
        rows = run_bench(
            repeat=repeat,
            batch=batch,
            controllers=controllers or pyquad.CONTROLLERS,
            scenario=scenario,
            simd=simd,
            threads=threads,
        )
    if as_json:
        click.echo(dumps_json(rows, indent=2))
        return
    fast = next((r for r in rows if r["batched_sims_per_s"]), None)
    target = f"{fast['simd']}, {fast['lanes']} lanes" if fast else "none"
    cores = f"{threads} threads (batched)" if threads > 1 else "one core"
    click.echo(f"batched engine: {target}; {rows[0]['scenario']}; runs per second on {cores}")
    w = max(8, *(len(r["controller"]) + 2 for r in rows))
    click.echo(
        f"{'ctrl':<{w}}{'scalar/s':>10}{'batched/s':>11}{'speed-up':>10}"
        f"{'scalar ns/step':>16}{'batched ns/step':>17}"
    )
    for r in rows:
        b = r["batched_sims_per_s"]
        mark = "*" if r.get("batched_path") == "by lane" else " "
        click.echo(
            f"{r['controller']:<{w}}{r['sims_per_s']:>10.1f}"
            + (f"{b:>11.1f}{r['speedup']:>8.2f}x{mark}" if b else f"{'-':>11}{'-':>10}")
            + f"{r['ns_per_step']:>16.1f}"
            + (f"{r['batched_ns_per_step']:>17.1f}" if b else f"{'-':>17}")
        )
    if any(r.get("batched_path") == "by lane" for r in rows):
        click.echo(
            "* no lane code: the batched engine steps the law's scalar code lane by lane "
            "(plant and cost vectorised)"
        )
    sys.stdout.flush()


def _bench_startup(as_json: bool) -> None:
    from pyquad.studies.startup import startup_bench

    figures = startup_bench()
    if as_json:
        click.echo(dumps_json(figures, indent=2))
        return
    f = figures
    rows = [
        ("python -c 'import numpy'", f["import_numpy"], ""),
        ("quadbench --help", f["help"], f"{f['help_over_numpy']:.2f}x numpy's"),
        ("2 worker processes ready", f["pool_ready"], "built-in laws use threads instead"),
        ("tune, 8 generations, 1 worker", f["tune_1_worker"], ""),
        ("tune, 8 generations, 2 workers", f["tune_2_workers"], f"{f['tune_2_over_1']:.2f}x 1's"),
        ("evaluate one row, scalar", f["one_row_scalar"], ""),
        ("evaluate one row, auto", f["one_row_auto"], f"{f['one_row_auto_over_scalar']:.2f}x"),
    ]
    click.echo("start-up, best of 5 (wall time of whole commands; compare the ratios)")
    for what, seconds, ratio in rows:
        click.echo(f"{what:<32}{seconds:>9.4f} s  {ratio}".rstrip())

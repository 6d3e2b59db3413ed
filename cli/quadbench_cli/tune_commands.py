"""``quadbench tune``: FPA-GA (or a baseline) tuning of one controller's gains."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from pyquad.metrics import HOVER_ROTOR_SPEED
from pyquad.optim import OPTIMIZERS
from pyquad.parallel import WorkerError
from pyquad.tuning import TuningError, TuningInterrupted
from pyquad.tuning import tune as run_tune
from pyquad.tuning.errors import CheckpointError
from pyquad.tuning.options import MAX_POPULATION

from .errors import BadUsage, short, worker_message
from .options import (
    ROTOR_LIMIT,
    SCENARIO,
    ControllerType,
    dask_option,
    seed_option,
    usable_out,
    workers_option,
)


@click.command()
@click.option(
    "--ctrl",
    "controller",
    type=ControllerType(),
    required=True,
    help="Controller to tune.",
)
@click.option(
    "--scenario",
    "scenarios",
    type=SCENARIO,
    multiple=True,
    default=("nominal",),
    show_default=True,
    help="Scenario (a built-in name or a scenario file) whose ITSE is minimised; repeat it to "
    "minimise the sum over several "
    "(a diverged one counts k x the stable-ITSE bound x (2 - t_end/T), k scenarios).",
)
@click.option(
    "--population",
    type=click.IntRange(min=5, max=MAX_POPULATION),
    default=80,
    show_default=True,
    help=f"Population size (Table 2), at most {MAX_POPULATION}.",
)
@click.option(
    "--iterations",
    type=click.IntRange(min=0),
    default=1000,
    show_default=True,
    help="Iterations after the initial population (Table 2).",
)
@seed_option("Seed of the optimizer (and of the robust scenario's disturbance).")
@workers_option(
    "Workers: threads for built-in and compiled laws (the engine's kernels sharing each "
    "generation), processes for interpreted Python laws and plugins (a chunk each)"
)
@click.option(
    "--optimizer",
    type=click.Choice(list(OPTIMIZERS)),
    default="fpa-ga",
    show_default=True,
    help="The paper's FPA-GA or a baseline.",
)
@click.option(
    "--out",
    "out_dir",
    type=click.Path(path_type=Path, file_okay=False),
    default=Path("runs"),
    show_default=True,
    help="Output directory (DIR/CTRL/...).",
)
@click.option("--resume", is_flag=True, help="Continue the checkpoint in DIR/CTRL.")
@click.option(
    "--duration",
    type=float,
    default=None,
    help="Simulated time per evaluation, s.  [default: the (first) scenario's; 20 for the paper's]",
)
@click.option(
    "--dt",
    type=float,
    default=None,
    help="Step, s.  [default: the (first) scenario's; 0.001 for the paper's]",
)
@click.option(
    "--max-effort",
    default=None,
    metavar="NAME=BOUND[,...]",
    help="Minimise ITSE subject to effort bounds: peak_tw (peak thrust over the plant's "
    "weight), peak_rotor_speed (rad/s), thrust_rms (N), rotor_energy (J); e.g. peak_tw=3. "
    "Default: none.",
)
@click.option(
    "--max-rotor-speed",
    type=ROTOR_LIMIT,
    default=None,
    metavar="W",
    help="Tune for rotors limited to W rad/s (U is what the allocated rotors produce). "
    f"Default: none, the paper's unlimited actuators. Hover takes about "
    f"{HOVER_ROTOR_SPEED:.0f} rad/s at the nominal 5.2 kg (pyquad.metrics.HOVER_ROTOR_SPEED).",
)
@dask_option("Evaluate")
@click.option(
    "--no-early-abandon",
    "no_early_abandon",
    is_flag=True,
    help="Run every trial to the end (same results, more RK4 steps).",
)
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@click.option(
    "--plot",
    is_flag=True,
    help="Also write convergence.png, best and median cost against evaluations (matplotlib "
    "adds about a second to the run). Default: off; history.csv has the same numbers.",
)
def tune(
    controller: str,
    scenarios: tuple[str, ...],
    population: int,
    iterations: int,
    seed: int,
    workers: int,
    optimizer: str,
    out_dir: Path,
    resume: bool,
    duration: float,
    dt: float,
    max_effort: str | None,
    max_rotor_speed: float | None,
    dask_address: str | None,
    no_early_abandon: bool,
    no_progress: bool,
    plot: bool,
) -> None:
    """Tune a controller's gains by minimising ITSE (the paper's FPA-GA by default).

    Writes DIR/CTRL/gains.json (for 'quadbench simulate --gains'), history.csv,
    metadata.json, convergence.png with --plot, and a checkpoint (at most once a second
    and at every stop, Ctrl-C included).
    """
    usable_out(out_dir)
    try:
        res = run_tune(
            controller,
            scenario=scenarios,
            population=population,
            iterations=iterations,
            seed=seed,
            workers=workers,
            optimizer=optimizer,
            out_dir=out_dir,
            resume=resume,
            duration=duration,
            dt=dt,
            max_rotor_speed=max_rotor_speed,
            max_effort=max_effort,
            dask_address=dask_address,
            early_abandon=not no_early_abandon,
            progress=not no_progress,
            plot=plot,
        )
    except TuningInterrupted as exc:
        click.echo(f"\n{exc.message}", err=True)
        sys.exit(130)
    except CheckpointError as exc:
        raise click.ClickException(short(str(exc))) from exc
    except TuningError as exc:
        raise BadUsage(short(str(exc))) from exc
    except WorkerError as exc:
        raise click.ClickException(worker_message(exc)) from exc
    meta = res.out_dir / "metadata.json"
    limit = "" if max_rotor_speed is None else f" (rotors <= {max_rotor_speed:g} rad/s)"
    what = "best ITSE" if len(scenarios) == 1 else "best cost (sum over the scenarios)"
    click.echo(
        f"{controller} {optimizer} {res.scenario}{limit}: {what} {res.best_itse:.6g} after "
        f"{res.history[-1]['evaluations'] if res.history else 0} evaluations in "
        f"{res.wall_time:.1f} s"
    )
    click.echo(f"  gains: {res.out_dir / 'gains.json'}  (details: {meta})")

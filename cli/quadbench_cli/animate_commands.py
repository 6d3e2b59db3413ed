"""``quadbench animate``: a flight (or several laws' flights) as an MP4 or a GIF."""

from __future__ import annotations

import time
from pathlib import Path

import click

from pyquad.render.animation import (
    LAYOUTS,
    MAX_FRAMES,
    VIEWS,
    WIDTHS,
    AnimationSettings,
    check_animation_path,
)
from pyquad.render.animation_scene import FOLLOW_HALF_SPAN

from .engine_commands import _load as load_gains
from .errors import BadUsage, short
from .options import CTRL, flight_options, limit_option, seed_option, tuned_option


def _speed(text: str) -> float | str:
    if text == "auto":
        return text
    try:
        return float(text)
    except ValueError:
        raise click.BadParameter(
            f"{text!r} is not allowed; allowed: auto or a number from 0.0001 to 100",
            param_hint="--speed",
        ) from None


def _settings(fps: float, speed: str, view: str, layout: str, width: int) -> AnimationSettings:
    try:
        return AnimationSettings(fps, _speed(speed), view, layout, width).check()
    except ValueError as exc:
        field = str(exc).split(":")[0]
        raise click.BadParameter(str(exc).split(": ", 1)[1], param_hint=f"--{field}") from None


def _gains_files(controllers: tuple[str, ...], gains: tuple[Path, ...]) -> list[Path | None]:
    if gains and len(gains) != len(controllers):
        raise click.BadParameter(
            f"{len(gains)} given for {len(controllers)} --ctrl; allowed: none, or one gains "
            "file per --ctrl in the same order",
            param_hint="--gains",
        )
    return list(gains) if gains else [None] * len(controllers)


@click.command()
@click.option(
    "--ctrl",
    "controllers",
    type=CTRL,
    multiple=True,
    required=True,
    help="Controller (repeatable: several laws in one clip; a Python law as FILE.py:CLASS, "
    "a C++ plugin law as FILE.so:NAME). "
    "Required; no default.",
)
@click.option(
    "--gains",
    "gains_files",
    type=click.Path(path_type=Path, dir_okay=False),
    multiple=True,
    help="Gains JSON file, one per --ctrl in the same order. Default: the shipped example "
    "gains (or --tuned).",
)
@tuned_option
@flight_options
@seed_option("Disturbance and noise seed.")
@limit_option("Limit the rotors to W rad/s (not in the paper; docs/model.md).")
@click.option(
    "--out",
    "out_file",
    type=click.Path(path_type=Path),
    required=True,
    help="The clip: .mp4 (H.264) or .gif, chosen by the suffix. Required; no default.",
)
@click.option(
    "--view",
    type=click.Choice(VIEWS),
    default="follow",
    show_default=True,
    help=f"Camera: follow the vehicle (a {2 * FOLLOW_HALF_SPAN:g} m cube, vehicle to scale) "
    "or frame the whole path.",
)
@click.option(
    "--layout",
    type=click.Choice(LAYOUTS),
    default="overlay",
    show_default=True,
    help="Several laws: overlaid in one view, or side by side in a grid.",
)
@click.option(
    "--speed",
    default="auto",
    show_default=True,
    help="Simulated seconds per video second (0.25: four times slower); auto: 1, or slower "
    f"for a flight under 4 s so that the clip lasts at least 4 s. At most {MAX_FRAMES} "
    "frames in all.",
)
@click.option(
    "--fps", type=click.IntRange(1, 120), default=30, show_default=True, help="Frames per second."
)
@click.option(
    "--width",
    type=int,
    default=640,
    show_default=True,
    help=f"Frame width in pixels, a multiple of 16 from {WIDTHS[0]} to {WIDTHS[1]} "
    "(height 3/4 of it).",
)
def animate(
    controllers: tuple[str, ...],
    gains_files: tuple[Path, ...],
    tuned: bool,
    scenario: str,
    duration: float | None,
    seed: int,
    max_rotor_speed: float | None,
    out_file: Path,
    view: str,
    layout: str,
    speed: str,
    fps: int,
    width: int,
) -> None:
    """Animate flights: each law's vehicle, reference and trail in 3-D, from its recording.

    Several --ctrl are overlaid in their table colours (or side by side with --layout
    grid); a run that diverges stays on screen where it stopped, with its reason and time,
    until the longest run ends. Time, position error and T/W are on every frame.
    """
    settings = _settings(fps, speed, view, layout, width)
    try:
        check_animation_path(out_file)
    except ValueError as exc:
        raise BadUsage(short(str(exc))) from None
    files = _gains_files(controllers, gains_files)
    gains = [load_gains(c, f, tuned) for c, f in zip(controllers, files)]
    runs = _fly(controllers, gains, scenario, duration, seed, max_rotor_speed)
    from pyquad.render.animation import FlightAnimation, write_animation

    title = f"{scenario}" + (" (tuned gains)" if tuned else "")
    try:
        anim = FlightAnimation(runs, settings, title=title)
    except ValueError as exc:
        raise BadUsage(short(str(exc))) from None
    t0 = time.perf_counter()
    write_animation(anim, out_file)
    wall = time.perf_counter() - t0
    for r in runs:
        end = "" if r.status == "ok" else f" at t = {r.t_end:g} s ({r.reason})"
        click.echo(f"{r.controller:<5} {scenario}: {r.status}{end}")
    w, h = anim.size
    click.echo(
        f"{out_file}: {len(anim)} frames of {w}x{h} at {fps} fps, speed x{anim.speed:g}, "
        f"rendered in {wall:.1f} s"
    )


def _fly(
    controllers: tuple[str, ...],
    gains: list,
    scenario: str,
    duration: float | None,
    seed: int,
    max_rotor_speed: float | None,
) -> list:
    """Each law's recorded run (one simulation each; every frame is drawn from it)."""
    from pyquad.controllers import ControllerError
    from pyquad.engine import simulate

    runs = []
    for c, g in zip(controllers, gains):
        try:
            runs.append(
                simulate(c, g, scenario, duration, seed=seed, max_rotor_speed=max_rotor_speed)
            )
        except ControllerError:
            raise  # a law that failed while flying: a run failure (status 1)
        except ValueError as exc:
            raise click.UsageError(str(exc)) from exc
    return runs

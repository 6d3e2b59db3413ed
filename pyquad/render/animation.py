"""Flight animations drawn from recordings (``quadbench animate``, the report page's clips).

Every frame is drawn from a ``SimResult``'s recorded rows, never from a new simulation:
frame k shows simulated time ``k * speed / fps`` and each vehicle at the last recorded row
at or before it (``FlightAnimation.rows``). The vehicle is drawn as a body - four arms in
the "+" layout, four rotor discs, the thrust direction scaled by U1 / (m g) - rotated by
its recorded ZYX angles; the reference path is dashed and the flown trail solid, in the
law's table colour. A run that ends early (diverged, abandoned) stays where it stopped,
its reason and time on the frame, until the longest run ends.

MP4 goes through imageio-ffmpeg's writer (its wheel carries ffmpeg), GIF
through imageio's Pillow writer (no ffmpeg). matplotlib and imageio are imported when a
frame is drawn or a file written, not with this module.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..engine import CONTROLLERS, SimResult
from ..fileio import OutputPathError, check_output_dir
from .animation_scene import Scene

FORMATS = ("mp4", "gif")
VIEWS = ("follow", "path")
LAYOUTS = ("overlay", "grid")
#: A clip lasts at least this long (s) when its speed is "auto".
MIN_CLIP_SECONDS = 4.0
#: Frames of one clip at most (a GIF keeps every frame in memory until it is written).
MAX_FRAMES = 36_000
MAX_GIF_PIXELS = 2**30  # frames x width x height of one GIF
WIDTHS = (160, 1920)
#: Table colours (as pyquad.render.figures.COLORS, without importing matplotlib here).
COLORS = dict(
    zip(CONTROLLERS, ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown"))
)
_EXTRA_COLORS = ("tab:pink", "tab:gray", "tab:olive", "tab:cyan")


@dataclass(frozen=True)
class AnimationSettings:
    """How a clip is drawn: frames per second, speed (simulated s per video s; "auto"
    slows a flight shorter than MIN_CLIP_SECONDS down to at least that long), the camera
    (``follow`` the vehicle or frame the whole ``path``), the layout of several runs
    (``overlay`` in one view or side by side in a ``grid``) and the frame width in pixels
    (a multiple of 16; the height is 3/4 of it, rounded to 16)."""

    fps: float = 30.0
    speed: float | str = "auto"
    view: str = "follow"
    layout: str = "overlay"
    width: int = 640

    @property
    def height(self) -> int:
        return (self.width * 3 // 4 + 8) // 16 * 16

    def check(self) -> AnimationSettings:
        """Itself, or ValueError naming the bad field and what is allowed."""
        if not (isinstance(self.fps, (int, float)) and 1 <= self.fps <= 120):
            raise ValueError(f"fps: {self.fps!r} is not allowed; allowed: 1 to 120")
        if self.speed != "auto" and not (
            isinstance(self.speed, (int, float)) and 1e-4 <= self.speed <= 100
        ):
            raise ValueError(f"speed: {self.speed!r} is not allowed; allowed: 0.0001 to 100")
        if self.view not in VIEWS:
            raise ValueError(f"view: {self.view!r} is not allowed; allowed: {', '.join(VIEWS)}")
        if self.layout not in LAYOUTS:
            raise ValueError(f"layout: {self.layout!r} is not allowed; allowed: overlay, grid")
        w = self.width
        if not (isinstance(w, int) and WIDTHS[0] <= w <= WIDTHS[1] and w % 16 == 0):
            raise ValueError(
                f"width: {w!r} is not allowed; allowed: a multiple of 16 from {WIDTHS[0]} "
                f"to {WIDTHS[1]}"
            )
        return self


def auto_speed(t_end: float) -> float:
    """1, or the largest of 0.5, 0.25, 0.1, 0.05, ... that makes a flight of ``t_end``
    seconds last at least MIN_CLIP_SECONDS."""
    speed, steps = 1.0, (0.5, 0.5, 0.4)  # 1 -> 0.5 -> 0.25 -> 0.1 -> 0.05 -> ...
    i = 0
    while t_end / speed < MIN_CLIP_SECONDS and speed > 1e-4:
        speed *= steps[i % 3]
        i += 1
    return speed


def check_animation_path(path: Any, option: str = "--out") -> Path:
    """``path`` if a clip can be written there (.mp4 or .gif, not a directory, in a
    directory that exists or can be created and written); OutputPathError otherwise."""
    p = Path(path)
    suffix = p.suffix.lower().lstrip(".")
    if suffix not in FORMATS:
        what = f"suffix {p.suffix!r}" if p.suffix else "no suffix"
        raise OutputPathError(f"{option}: {p} has {what}; allowed: a file ending in .mp4 or .gif")
    if p.is_dir():
        raise OutputPathError(f"{option}: {p} is a directory; allowed: a file name")
    if p.exists() and not os.access(p, os.W_OK):
        raise OutputPathError(f"{option}: {p} cannot be written; allowed: a writable file")
    check_output_dir(p.parent if str(p.parent) else ".", option)
    return p


class FlightAnimation:
    """The frames of one clip of ``runs`` (recordings) with ``settings``; ``labels`` and
    ``colors`` default to the runs' controller names and their table colours."""

    def __init__(
        self,
        runs: Sequence[SimResult],
        settings: AnimationSettings = AnimationSettings(),
        *,
        labels: Sequence[str] | None = None,
        colors: Mapping[str, str] | None = None,
        title: str = "",
    ) -> None:
        if not runs:
            raise ValueError("runs: need at least one recorded run")
        empty = [r.controller for r in runs if len(r.t) == 0]
        if empty:
            raise ValueError(f"runs: {', '.join(empty)} recorded no step; nothing to draw")
        self.runs = tuple(runs)
        self.settings = settings.check()
        self.labels = tuple(labels or [r.controller for r in runs])
        given = dict(colors or {})
        spare = iter(_EXTRA_COLORS * 4)
        self.colors = tuple(given.get(lb) or COLORS.get(lb) or next(spare) for lb in self.labels)
        self.title = title
        self.t_end = max(float(r.t_end) for r in runs)
        s = settings.speed
        self.speed = auto_speed(self.t_end) if s == "auto" else float(s)
        n = max(1, math.ceil(self.t_end * settings.fps / self.speed - 1e-9))
        if n > MAX_FRAMES:
            raise ValueError(
                f"a {self.t_end:g} s flight at {settings.fps:g} fps and speed {self.speed:g} "
                f"takes {n} frames; allowed: at most {MAX_FRAMES} (raise --speed or lower --fps)"
            )
        self.times = np.arange(n) * (self.speed / settings.fps)
        #: rows[k, i]: the recorded row of run i that frame k shows.
        self.rows = np.stack(
            [np.clip(np.searchsorted(r.t, self.times, side="right") - 1, 0, len(r.t) - 1)
             for r in self.runs],
            axis=1,
        )  # fmt: skip
        self._fig: Any = None

    def __len__(self) -> int:
        return len(self.times)

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) of a frame in pixels."""
        return self.settings.width, self.settings.height

    def frames(self) -> Iterator[np.ndarray]:
        for k in range(len(self)):
            yield self.frame(k)

    def frame(self, k: int) -> np.ndarray:
        """Frame ``k`` as a (height, width, 3) uint8 array."""
        if self._fig is None:
            self._fig = Scene(self)
        return self._fig.draw(k)

    def drawn_centres(self) -> np.ndarray:
        """(runs x 3) the centre of each vehicle's arms as last drawn (for the tests)."""
        if self._fig is None:
            raise RuntimeError("no frame drawn yet")
        return self._fig.centres()

    def captions(self) -> list[str]:
        """Each run's line of text as last drawn (error and T/W, or how and when it ended)."""
        if self._fig is None:
            raise RuntimeError("no frame drawn yet")
        return self._fig.captions()


def write_animation(
    anim: FlightAnimation, path: Any, *, progress: Callable[[int], None] | None = None
) -> Path:
    """Write ``anim`` to ``path`` (.mp4: H.264 through imageio-ffmpeg; .gif: imageio's Pillow
    plugin), whole or not at all (a temporary file beside it, then a rename). Returns it."""
    p = check_animation_path(path)
    w, h = anim.size
    if p.suffix.lower() == ".gif" and len(anim) * w * h > MAX_GIF_PIXELS:
        raise ValueError(
            f"a GIF of {len(anim)} frames of {w}x{h} holds more than {MAX_GIF_PIXELS} pixels; "
            "allowed: fewer frames (raise --speed, lower --fps) or a smaller --width, or .mp4"
        )
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(f".{p.name}.{os.getpid()}.tmp")
    try:
        _write_frames(anim, tmp, p.suffix.lower(), progress)
        os.replace(tmp, p)
    finally:
        if tmp.exists():
            tmp.unlink()
    return p


def _write_frames(
    anim: FlightAnimation, tmp: Path, suffix: str, progress: Callable[[int], None] | None
) -> None:
    fps = anim.settings.fps
    if suffix == ".mp4":
        import imageio_ffmpeg

        writer = imageio_ffmpeg.write_frames(
            str(tmp),
            anim.size,
            fps=fps,
            codec="libx264",
            pix_fmt_out="yuv420p",
            macro_block_size=16,
            output_params=["-f", "mp4", "-movflags", "+faststart"],
            ffmpeg_log_level="error",
        )
        writer.send(None)  # start ffmpeg
        try:
            for k, frame in enumerate(anim.frames()):
                writer.send(np.ascontiguousarray(frame))
                if progress:
                    progress(k)
        finally:
            writer.close()
        return
    import imageio.v3 as iio

    with iio.imopen(tmp, "w", plugin="pillow", extension=".gif") as f:
        for k, frame in enumerate(anim.frames()):
            # Each frame quantised to 256 colours as it comes, so memory stays 1 byte a pixel.
            f.write(frame, is_batch=False, bits=8, duration=1000.0 / fps, loop=0)
            if progress:
                progress(k)


def animation_bytes(anim: FlightAnimation, suffix: str = ".mp4") -> bytes:
    """The clip as a file's bytes (for a page that embeds it)."""
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        return write_animation(anim, Path(d) / f"clip{suffix}").read_bytes()

"""Flight animations (``quadbench animate``, pyquad/render/animation.py): every frame drawn
from the recording, the files are valid MP4/GIF of the expected frame count and size (read
back with imageio), a run that ends early keeps its reason on screen, bad options refused
before anything runs. Tiny flights and frames keep it fast."""

from __future__ import annotations

import gc
import math

import imageio.v3 as iio
import imageio_ffmpeg
import numpy as np
import pytest
from click.testing import CliRunner
from quadbench_cli.main import cli

import pyquad
from pyquad.render.animation import (
    AnimationSettings,
    FlightAnimation,
    auto_speed,
    write_animation,
)
from pyquad.render.animation_scene import body_lines

SMALL = AnimationSettings(fps=10, speed=1.0, view="follow", width=160)


@pytest.fixture(scope="module")
def nominal() -> pyquad.SimResult:
    return pyquad.simulate("bsc", pyquad.example_gains("bsc"), "nominal", duration=0.7)


@pytest.fixture(scope="module")
def flip() -> pyquad.SimResult:
    res = pyquad.simulate("bsc", pyquad.tuned_gains("bsc"), "realistic")
    assert res.status == "diverged" and res.t_end < 1  # the tuned ideal-plant law flips
    return res


def _recorded_row(res: pyquad.SimResult, t: float) -> int:
    """The last recorded row at or before ``t`` (rows at k dt), computed independently."""
    dt = float(res.t[1] - res.t[0])
    return min(int(math.floor(t / dt + 1e-9)), len(res.t) - 1)


@pytest.mark.parametrize("view", ["follow", "path"])
def test_every_frame_draws_the_recorded_state_at_its_time(nominal, view):
    anim = FlightAnimation([nominal], AnimationSettings(fps=10, speed=0.5, view=view, width=160))
    assert len(anim) == 14  # 0.7 s at 10 fps, twice slower
    for k in range(len(anim)):
        frame = anim.frame(k)
        assert frame.shape == (128, 160, 3) and frame.dtype == np.uint8
        row = _recorded_row(nominal, k * 0.05)
        np.testing.assert_allclose(anim.drawn_centres()[0], nominal.state[row, :3], atol=1e-9)


def test_frames_change_as_the_vehicle_moves(nominal):
    anim = FlightAnimation([nominal], AnimationSettings(fps=10, speed=1, view="path", width=160))
    assert not np.array_equal(anim.frame(0), anim.frame(len(anim) - 1))


def test_the_body_is_rotated_by_the_recorded_angles():
    arms, rotors, thrust = body_lines(np.zeros(3), np.array([math.pi / 2, 0, 0]), 1.0, 1.0)
    # a roll of 90 degrees turns the body y arm to the world z axis and thrust to -y
    np.testing.assert_allclose(arms[3] - arms[4], [0, 0, 2], atol=1e-12)
    np.testing.assert_allclose(thrust[1] - thrust[0], [0, -1, 0], atol=1e-12)
    assert rotors.shape == (4 * 14, 3)


def test_a_diverged_run_stays_with_its_reason_until_the_longest_ends(nominal, flip):
    anim = FlightAnimation([flip, nominal], SMALL, labels=["flip", "ok"])
    assert len(anim) == 7  # the longer flight sets the length
    anim.frame(len(anim) - 1)
    np.testing.assert_allclose(anim.drawn_centres()[0], flip.state[-1, :3], atol=1e-9)
    caption = anim.captions()[0]
    assert f"diverged at {flip.t_end:.3f} s: {flip.reason}" in caption, caption
    assert "T/W" in anim.captions()[1]


def test_auto_speed_makes_a_short_flight_last_at_least_4_s(flip):
    assert auto_speed(20.0) == 1.0
    s = auto_speed(flip.t_end)
    assert flip.t_end / s >= 4.0 and flip.t_end / (s * 2.5) < 4.0, s


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
@pytest.mark.parametrize("layout", ["overlay", "grid"])
def test_mp4_reads_back_with_its_frame_count_size_and_duration(nominal, flip, tmp_path, layout):
    anim = FlightAnimation([nominal, flip], AnimationSettings(fps=10, speed=1, layout=layout,
                                                              width=160))  # fmt: skip
    out = write_animation(anim, tmp_path / "clip.mp4")
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    frames = [np.frombuffer(f, np.uint8) for f in reader]
    reader.close()
    del reader
    gc.collect()  # imageio-ffmpeg leaves an exited decoder's pipes to the collector
    assert meta["size"] == (160, 128) and meta["fps"] == 10
    assert len(frames) == len(anim) == 7 and frames[0].size == 160 * 128 * 3
    assert imageio_ffmpeg.count_frames_and_secs(str(out)) == (7, pytest.approx(0.7, abs=0.01))
    assert list(tmp_path.iterdir()) == [out]  # no temporary file left


def test_gif_reads_back_with_its_frame_count_and_size(nominal, tmp_path):
    anim = FlightAnimation([nominal], SMALL)
    out = write_animation(anim, tmp_path / "clip.gif")
    frames = iio.imread(out, index=None, plugin="pillow")
    assert frames.shape[:3] == (len(anim), 128, 160)
    # the drawn pixels survive the 256-colour palette: same image, up to quantisation
    assert np.abs(frames[3][..., :3].astype(int) - anim.frame(3).astype(int)).mean() < 8


def test_cli_writes_a_gif_of_two_laws(tmp_path):
    out = tmp_path / "two.gif"
    args = ["animate", "--ctrl", "bsc", "--ctrl", "geo", "--tuned", "--duration", "0.3"]
    args += ["--fps", "10", "--speed", "1", "--width", "160", "--layout", "grid", "--out", out]
    r = CliRunner().invoke(cli, [str(a) for a in args])
    assert r.exit_code == 0, r.output
    assert "3 frames of 160x128" in r.output
    assert iio.imread(out, index=None, plugin="pillow").shape[:3] == (3, 128, 160)


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--out", "{tmp}/x.avi"], ["--out", ".avi", ".mp4 or .gif"]),
        (["--out", "{tmp}/x"], ["--out", "no suffix"]),
        (["--out", "{tmp}/file/x.mp4"], ["--out", "is a file"]),
        (["--out", "{tmp}"], ["--out"]),
        (["--out", "{tmp}/x.gif", "--speed", "fast"], ["--speed", "'fast'", "auto"]),
        (["--out", "{tmp}/x.gif", "--speed", "0"], ["--speed", "0.0001 to 100"]),
        (["--out", "{tmp}/x.gif", "--width", "100"], ["--width", "multiple of 16"]),
        (["--out", "{tmp}/x.gif", "--fps", "0"], ["--fps"]),
        (["--out", "{tmp}/x.gif", "--view", "side"], ["--view", "follow"]),
        (["--out", "{tmp}/x.gif", "--gains", "a.json", "--gains", "b.json"], ["--gains"]),
    ],
)
def test_bad_options_are_refused_before_anything_runs(tmp_path, extra, words):
    (tmp_path / "file").write_text("")
    args = ["animate", "--ctrl", "bsc"] + [a.format(tmp=tmp_path) for a in extra]
    r = CliRunner().invoke(cli, args)
    assert r.exit_code == 2, r.output
    for w in words:
        assert w in r.output, (w, r.output)
    assert not list(tmp_path.glob("x*"))

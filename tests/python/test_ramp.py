"""trajectory.ramp (a smootherstep speed ramp from rest) and a circle's speed, through the
whole path: the file check, the engine's reference (against the closed form of the warped
path computed here) and the shipped files that use them."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from quadbench_cli.main import cli

import pyquad
from pyquad.scenarios import ScenarioError, builtin_scenarios, load_scenario, scenario_text

NEW = [
    "realistic-ramp", "realistic-figure8", "realistic-gusty", "realistic-light",
    "realistic-heavy", "realistic-circle-2", "realistic-circle-5", "realistic-lemniscate",
    "realistic-step", "realistic-hover-gusty", "realistic-tw25-ramp", "agile-circle-5",
    "agile-circle-6", "agile-circle-7", "agile-lemniscate",
]  # fmt: skip
GEO = pyquad.example_gains("geo")


def warp(t: np.ndarray, T: float) -> np.ndarray:
    """s(t) = T (2.5 tau^4 - 3 tau^5 + tau^6) up to T, t - T/2 after."""
    tau = np.minimum(t / T, 1.0)
    return np.where(t < T, T * (2.5 * tau**4 - 3 * tau**5 + tau**6), t - T / 2)


def write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def fly(scenario, **kw):
    return pyquad.simulate("geo", GEO, scenario, **kw)


CIRCLE = '[trajectory]\nkind = "circle"\nradius = 5.0\nheight = 1.0\n'


def test_the_ramped_circle_is_the_circle_at_the_warped_time(tmp_path):
    path = write(tmp_path, CIRCLE + "omega = 0.4\nramp = 3.0\n")
    res = fly(path, duration=6.0)
    s = warp(res.t, 3.0)
    expected = np.column_stack([5 * np.cos(0.4 * s), 5 * np.sin(0.4 * s), np.ones_like(s)])
    np.testing.assert_allclose(res.reference[:, :3], expected, rtol=0, atol=1e-12)
    # At rest at the start (the vehicle too), the circle's 2 m/s from 3 s on.
    speed = np.linalg.norm(np.diff(res.reference[:, :2], axis=0), axis=1) / np.diff(res.t)
    assert speed[0] < 1e-6 and res.state[0, 6:9].tolist() == [0.0, 0.0, 0.0]
    assert speed[3100:] == pytest.approx(2.0, abs=1e-5)
    assert np.all(np.diff(speed[:2990]) > 0)  # the speed rises without overshoot


def test_the_shipped_ramp_removes_the_spirals_start_mismatch():
    plain, ramped = fly("realistic", duration=4.0), fly("realistic-ramp", duration=4.0)
    for res in (plain, ramped):  # the vehicle starts at rest on the reference's start
        np.testing.assert_array_equal(res.state[0, :3], res.reference[0, :3])
        assert not res.state[0, 6:].any()
    v0 = [np.linalg.norm(r.reference[1, :3] - r.reference[0, :3]) / r.t[1] for r in (plain, ramped)]
    assert v0[0] == pytest.approx(math.hypot(5 * math.pi / 4, 1.0), rel=1e-3)  # 3.9 m/s round
    assert v0[1] < 1e-6
    # Eq. 67 at the warped time: the plain spiral 1.5 s late from 3 s on.
    s, w = warp(ramped.t, 3.0), math.pi / 4
    spiral = np.column_stack([5 * np.cos(w * s), 5 * np.sin(w * s), s])
    np.testing.assert_allclose(ramped.reference[:, :3], spiral, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "base",
    ["figure8", "realistic", CIRCLE + "omega = 0.5\n"],
    ids=["lemniscate", "spiral", "circle"],
)
def test_ramp_zero_flies_bit_for_bit_as_no_ramp_key(tmp_path, base):
    text = base if "\n" in base else scenario_text(base)
    assert "ramp" not in text
    without = write(tmp_path, text, "without.toml")
    with_zero = write(tmp_path, text.rstrip("\n") + "\nramp = 0.0\n", "zero.toml")
    a, b = fly(without), fly(with_zero)
    assert a.itse == b.itse and a.status == b.status
    np.testing.assert_array_equal(a.reference, b.reference)
    np.testing.assert_array_equal(a.state, b.state)
    np.testing.assert_array_equal(a.U, b.U)
    ramped = write(tmp_path, text.rstrip("\n") + "\nramp = 2.0\n", "ramped.toml")
    assert not np.array_equal(fly(ramped).reference, a.reference)  # the key is read


def test_speed_sets_omega_to_speed_over_radius(tmp_path):
    data = load_scenario(write(tmp_path, CIRCLE + "speed = 2.0\n")).data["trajectory"]
    assert data["omega"] == 2.0 / 5.0 and data["speed"] == 2.0
    by_speed = fly(write(tmp_path, CIRCLE + "speed = 2.0\nramp = 3.0\n", "v.toml"))
    by_omega = fly(write(tmp_path, CIRCLE + "omega = 0.4\nramp = 3.0\n", "w.toml"))
    np.testing.assert_array_equal(by_speed.reference, by_omega.reference)
    np.testing.assert_array_equal(by_speed.state, by_omega.state)
    # The omega a file gives is kept as written; speed is then None.
    given = load_scenario(write(tmp_path, CIRCLE + "omega = -0.3\n", "o.toml")).data
    assert (given["trajectory"]["omega"], given["trajectory"]["speed"]) == (-0.3, None)


def test_a_circle_with_neither_omega_nor_speed_keeps_its_old_rate(tmp_path):
    neither = load_scenario(write(tmp_path, CIRCLE)).data["trajectory"]
    assert neither["omega"] == 0.5 and neither["speed"] is None
    res = fly(write(tmp_path, CIRCLE, "n.toml"), duration=2.0)
    t = res.t
    np.testing.assert_allclose(res.reference[:, 0], 5.0 * np.cos(0.5 * t), atol=1e-12)
    np.testing.assert_allclose(res.reference[:, 1], 5.0 * np.sin(0.5 * t), atol=1e-12)


@pytest.mark.parametrize("v", [2, 5, 7])
def test_the_shipped_circles_fly_at_their_speed(v):
    name = f"agile-circle-{v}" if v == 7 else f"realistic-circle-{v}"
    traj = load_scenario(name).data["trajectory"]
    assert (traj["radius"], traj["speed"], traj["ramp"]) == (5.0, float(v), 3.0)
    assert traj["omega"] == pytest.approx(v / 5.0, rel=1e-15)
    res = fly(name, duration=5.0)
    speed = np.linalg.norm(np.diff(res.reference[:, :3], axis=0), axis=1) / np.diff(res.t)
    assert speed[0] < 1e-6
    assert speed[3100:] == pytest.approx(v, rel=1e-4)
    np.testing.assert_allclose(res.reference[0, :3], [5.0, 0.0, 1.0], atol=1e-15)


BAD = [
    (CIRCLE + "omega = 0.4\nspeed = 2.0\n", ["trajectory.omega", "trajectory.speed", "both"]),
    (CIRCLE + "speed = -2.0\n", ["trajectory.speed", "> 0", "m/s"]),
    (CIRCLE + "speed = 0.0\n", ["trajectory.speed", "> 0"]),
    (CIRCLE + "speed = nan\n", ["trajectory.speed", "> 0"]),
    (CIRCLE + "speed = inf\n", ["trajectory.speed", "> 0"]),
    (CIRCLE + 'speed = "fast"\n', ["trajectory.speed", "> 0"]),
    (CIRCLE.replace("5.0", "1e-300") + "speed = 1e300\n", ["trajectory.speed", "radius"]),
    (CIRCLE + "omega = 0.4\nramp = -1.0\n", ["trajectory.ramp", "0 <= ramp <= 3600", "(s)"]),
    (CIRCLE + "omega = 0.4\nramp = nan\n", ["trajectory.ramp", "0 <= ramp <= 3600"]),
    (CIRCLE + "omega = 0.4\nramp = 3600.5\n", ["trajectory.ramp", "0 <= ramp <= 3600"]),
    (CIRCLE + "omega = 0.4\nramp = true\n", ["trajectory.ramp", "0 <= ramp <= 3600"]),
    ('[trajectory]\nkind = "spiral"\nramp = -0.001\n', ["trajectory.ramp", "0 <= ramp"]),
    ('[trajectory]\nkind = "lemniscate"\nramp = "3"\n', ["trajectory.ramp", "0 <= ramp"]),
    ('[trajectory]\nkind = "hover"\nramp = 3.0\n', ["trajectory.ramp", "position, yaw"]),
    ('[trajectory]\nkind = "lemniscate"\nspeed = 2.0\n', ["trajectory.speed", "omega"]),
]


@pytest.mark.parametrize("text,words", BAD, ids=[w[0] + ":" + w[-1] for _, w in BAD])
def test_bad_ramps_and_speeds_are_refused_naming_the_key(tmp_path, text, words):
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    message = str(err.value)
    assert str(path) in message and "allowed" in message
    for word in words:
        assert word in message, (word, message)


@pytest.mark.parametrize("ramp", [0.0, 5e-324, 1e-3, 3600.0])
def test_any_ramp_from_0_to_3600_s_flies(tmp_path, ramp):
    path = write(tmp_path, f'[trajectory]\nkind = "lemniscate"\nramp = {ramp!r}\n')
    assert load_scenario(path).data["trajectory"]["ramp"] == ramp
    res = fly(path, duration=2.0)
    assert res.status == "ok" and np.isfinite(res.reference).all()


@pytest.mark.parametrize("name", NEW)
def test_every_new_scenario_loads_flies_and_is_documented(name):
    sc = load_scenario(name)
    assert sc.name == name and builtin_scenarios()[name]
    res = fly(name, duration=2.0)
    assert res.status in ("ok", "diverged") and np.isfinite(res.reference).all()
    doc = (Path(__file__).parents[2] / "docs" / "scenarios.md").read_text()
    assert f"| `{name}` |" in doc


def test_the_new_airframes_are_realistics():
    base = load_scenario("realistic").data
    for name in NEW:
        data = load_scenario(name).data
        expected_mass = {"realistic-light": 3.64, "realistic-heavy": 6.76}.get(name, 5.2)
        cap = 1009.0 if name == "realistic-tw25-ramp" else 1277.0
        drag = [0.5] * 3 if "gusty" in name else [0.0] * 3
        want = {**base["plant"], "mass": expected_mass, "max_rotor_speed": cap}
        assert data["plant"] == {**want, "linear_drag": drag}, name
        assert data["model"] == base["model"] and data["sensors"] == base["sensors"], name
    gust = load_scenario("gusty").data["disturbance"]
    assert load_scenario("realistic-gusty").data["disturbance"] == gust
    assert load_scenario("realistic-hover-gusty").data["disturbance"] == gust
    step = load_scenario("realistic-step").data
    assert step["run"]["duration"] == 10.0
    assert step["trajectory"]["steps"] == [{"t": 1.0, "position": [1.0, 0.0, 1.0], "yaw": 0.0}]


def test_quadbench_scenarios_lists_the_new_files():
    r = CliRunner().invoke(cli, ["scenarios"])
    assert r.exit_code == 0, r.output
    listed = {line.split()[0] for line in r.output.splitlines() if line.strip()}
    assert set(NEW) <= listed

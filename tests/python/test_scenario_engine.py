"""Scenario features as the engine flies them, against independent truths: the sensors'
delay, hold, noise and bias seen by a law; the paper disturbance drawn once per run
against an independent mt19937_64; trajectories against their formulas; the paper's two
scenarios from their files bit-identical to the engine's own definitions."""

from __future__ import annotations

import numpy as np
import pytest
from scenario_laws import Spy

import pyquad
from pyquad import _core
from pyquad.scenarios import load_scenario


def scenario(tmp_path, text: str, name: str = "s"):
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return load_scenario(path)


def fly_spy(sc, duration=1.0, seed=None):
    Spy.seen = []
    res = pyquad.simulate(Spy, Spy.defaults, sc, duration=duration, seed=seed)
    return res, np.array(Spy.seen)


@pytest.mark.parametrize("name", ["nominal", "robust"])
@pytest.mark.parametrize("ctrl", ["bsc", "ismc", "geo"])
def test_paper_scenarios_from_files_equal_the_engine_definitions(name, ctrl):
    g = pyquad.tuned_gains(ctrl)
    by_name = _core.simulate(ctrl, g, name, 20.0, 0.001, 3, None, None)
    from_file = _core.simulate(ctrl, g, dict(load_scenario(name).data), 20.0, 0.001, 3, None, None)
    assert by_name["itse"] == from_file["itse"]
    np.testing.assert_array_equal(by_name["state"], from_file["state"])


def test_delay_shifts_the_view_by_exactly_its_steps(tmp_path):
    sc = scenario(tmp_path, "[sensors]\ndelay = 0.007\n")
    res, seen = fly_spy(sc)
    d = 7
    np.testing.assert_array_equal(seen[d:], res.state[:-d])
    np.testing.assert_array_equal(seen[:d], np.repeat(res.state[:1], d, axis=0))


def test_sample_and_hold_at_the_sample_rate(tmp_path):
    sc = scenario(tmp_path, "[sensors]\nsample_rate = 200.0\n")  # every 5 steps
    res, seen = fly_spy(sc)
    for k in range(len(seen)):
        np.testing.assert_array_equal(seen[k], res.state[(k // 5) * 5])


POS, IMU = [0, 1, 2, 6, 7, 8], [3, 4, 5, 9, 10, 11]


def test_each_sensor_group_has_its_own_delay_and_rate(tmp_path):
    # Motion capture at 250 Hz, 5 ms late; the IMU at every step, 1 ms late.
    sc = scenario(
        tmp_path,
        "[sensors.position]\ndelay = 0.005\nsample_rate = 250.0\n[sensors.imu]\ndelay = 0.001\n",
    )
    res, seen = fly_spy(sc)
    for k in range(len(seen)):
        j = 0 if k < 5 + 4 else ((k - 5) // 4) * 4  # the latest position sample arrived
        np.testing.assert_array_equal(seen[k, POS], res.state[j, POS])
        np.testing.assert_array_equal(seen[k, IMU], res.state[max(k - 1, 0), IMU])


def test_a_group_takes_what_it_leaves_out_from_sensors(tmp_path):
    sc = scenario(
        tmp_path,
        "[sensors]\ndelay = 0.003\nsample_rate = 500.0\n"
        '[sensors.imu]\nsample_rate = "none"\nrate_bias = 0.25\n',
    )
    assert sc.data["sensors"]["position"] == {"delay": 0.003, "sample_rate": 500.0}
    assert sc.data["sensors"]["imu"] == {"delay": 0.003, "sample_rate": "none"}
    res, seen = fly_spy(sc)
    for k in range(len(seen)):
        j = 0 if k < 3 + 2 else ((k - 3) // 2) * 2
        np.testing.assert_array_equal(seen[k, POS], res.state[j, POS])
        i = max(k - 3, 0)
        np.testing.assert_array_equal(seen[k, [3, 4, 5]], res.state[i, [3, 4, 5]])
        np.testing.assert_allclose(seen[k, [9, 10, 11]], res.state[i, [9, 10, 11]] + 0.25)
    one = scenario(tmp_path, "[sensors]\ndelay = 0.003\nsample_rate = 500.0\n", "one")
    assert one.data["sensors"]["imu"] == one.data["sensors"]["position"]  # both alike


@pytest.mark.parametrize(
    "text, words",
    [
        ("[sensors]\nrate_noise = 0.1\n[sensors.imu]\nrate_noise = 0.2\n", "both given"),
        ("[sensors.imu]\nposition_noise = 0.1\n", "unknown key sensors.imu.position_noise"),
        ("[sensors.position]\ndelay = 0.0015\n", "sensors.position.delay"),
        ("[sensors.imu]\nsample_rate = 300.0\n", "sensors.imu.sample_rate"),
        ("[sensors.imu]\ndelay = -1\n", "sensors.imu.delay"),
    ],
)
def test_bad_sensor_groups_are_refused_naming_the_key(tmp_path, text, words):
    with pytest.raises(ValueError, match=words):
        scenario(tmp_path, text)


def test_groups_fly_alike_in_both_engines(tmp_path):
    sc = scenario(
        tmp_path,
        "[sensors]\nposition_noise = 0.001\nrate_noise = 0.01\n"
        "[sensors.position]\ndelay = 0.004\nsample_rate = 125.0\n"
        "[sensors.imu]\ndelay = 0.001\nsample_rate = 500.0\n",
    )
    g = np.tile(pyquad.example_gains("bsc"), (3, 1))
    a = pyquad.evaluate("bsc", g, sc, duration=2.0, engine="scalar")
    b = pyquad.evaluate("bsc", g, sc, duration=2.0, engine="batched")
    np.testing.assert_array_equal(a.itse, b.itse)
    same_timing = pyquad.evaluate(
        "bsc",
        g[:1],
        scenario(tmp_path, "[sensors]\nposition_noise = 0.001\nrate_noise = 0.01\n", "plain"),
        duration=2.0,
    )
    assert same_timing.itse[0] != a.itse[0]


def test_noise_and_bias_have_their_statistics_and_follow_the_seed(tmp_path):
    sc = scenario(
        tmp_path,
        "[sensors]\nposition_noise = 0.01\nrate_noise = [0.0, 0.05, 0.0]\n"
        "velocity_bias = [0.0, 0.0, 0.2]\n",
    )
    res, seen = fly_spy(sc, duration=5.0)
    err = seen - res.state
    n = len(err)
    for i in (0, 1, 2):  # position: std 0.01, mean 0
        assert abs(err[:, i].mean()) < 5 * 0.01 / np.sqrt(n)
        assert err[:, i].std() == pytest.approx(0.01, rel=5 / np.sqrt(2 * n))
    assert err[:, 10].std() == pytest.approx(0.05, rel=5 / np.sqrt(2 * n))
    np.testing.assert_allclose(err[:, 8], 0.2, atol=1e-12)  # bias only, no noise
    np.testing.assert_array_equal(err[:, [3, 4, 5, 6, 7, 9, 11]], 0.0)
    again = fly_spy(sc, duration=5.0)[1]
    other = fly_spy(sc, duration=5.0, seed=1)[1]
    np.testing.assert_array_equal(seen, again)
    assert not np.array_equal(seen, other)


class MT19937_64:
    """The 64-bit Mersenne Twister (Matsumoto and Nishimura), written out from its
    definition; std::mt19937_64 is fixed to it by the C++ standard."""

    def __init__(self, seed: int) -> None:
        self.mt = [seed & (2**64 - 1)]
        for i in range(1, 312):
            prev = self.mt[-1]
            self.mt.append((6364136223846793005 * (prev ^ (prev >> 62)) + i) & (2**64 - 1))
        self.i = 312

    def next(self) -> int:
        if self.i >= 312:
            for k in range(312):
                x = (self.mt[k] & ~((1 << 31) - 1) & (2**64 - 1)) | (
                    self.mt[(k + 1) % 312] & ((1 << 31) - 1)
                )
                xa = x >> 1
                if x & 1:
                    xa ^= 0xB5026F5AA96619E9
                self.mt[k] = self.mt[(k + 156) % 312] ^ xa
            self.i = 0
        y = self.mt[self.i]
        self.i += 1
        y ^= (y >> 29) & 0x5555555555555555
        y ^= (y << 17) & 0x71D67FFFEDA60000
        y ^= (y << 37) & 0xFFF7EEE000000000
        y ^= y >> 43
        return y & (2**64 - 1)


def test_mt19937_64_transcription_matches_the_standard():
    # The C++ standard's check: the 10000th output of a default-seeded (5489) engine.
    g = MT19937_64(5489)
    for _ in range(9999):
        g.next()
    assert g.next() == 9981545732273789042


def test_paper_disturbance_drawn_once_equals_an_independent_computation(tmp_path):
    sc = scenario(
        tmp_path,
        '[plant]\nmass = 6.24\n[[disturbance]]\nkind = "paper"\namplitude = 2.0\n'
        'frequency = 5.0\ndraw = "once"\n',
    )
    seed, n = 11, 2000
    res = pyquad.simulate("bsc", pyquad.tuned_gains("bsc"), sc, duration=n * 1e-3, seed=seed)
    g = MT19937_64(seed)
    r = np.array([(g.next() >> 11) * 2.0**-53 for _ in range(3)])
    t = np.arange(n) * 1e-3
    dist = 2.0 * np.sin(5.0 * t)[:, None] * r[None, :]
    states = pyquad.integrate_plant(res.state[0], res.U, mass=6.24, disturbance=dist)
    np.testing.assert_allclose(states[:n], res.state, rtol=1e-12, atol=1e-12)


def test_figure8_reference_is_the_lemniscate():
    res = pyquad.simulate("geo", pyquad.example_gains("geo"), "figure8", duration=2.0)
    t = res.t
    np.testing.assert_allclose(res.reference[:, 0], 3.0 * np.sin(0.4 * t), atol=1e-14)
    np.testing.assert_allclose(res.reference[:, 1], 1.5 * np.sin(0.8 * t), atol=1e-14)
    np.testing.assert_allclose(res.reference[:, 2], 1.0)
    np.testing.assert_allclose(res.state[0], [0, 0, 1] + [0] * 9)  # at rest at its start


KINDS = {
    "hover": '[trajectory]\nkind = "hover"\nposition = [1.0, -1.0, 2.0]\nyaw = 0.3\n',
    "circle": '[trajectory]\nkind = "circle"\nradius = 2.0\nomega = 0.5\nheight = 1.5\n',
    "step": '[trajectory]\nkind = "step"\nstart = [0, 0, 1]\n'
    "steps = [{t = 0.5, position = [0.2, 0, 1]}]\n",
    "waypoints": '[trajectory]\nkind = "waypoints"\n'
    "points = [[0, 0, 0, 1, 0], [2, 1, 0, 1.5, 0.2], [4, 1, 1, 1, 0]]\n",
    "impulse": '[[disturbance]]\nkind = "impulse"\nforce = [5.0, 0, 0]\nstart = 0.2\n'
    "duration = 0.1\n",
    "force": '[[disturbance]]\nkind = "force"\nforce = [0, 2.0, 0]\n',
    "shared": '[[disturbance]]\nkind = "paper"\ndraw = "shared-step"\n',
    "initial": "[initial]\nstate = [4.9, 0.1, 0, 0, 0, 0.05, 0, 0, 0, 0, 0, 0]\n",
    "plant": "[plant]\nJxx = 0.004\nJr = 0.0\nkt = 3.0e-5\n",
    "lag": "[plant]\nmotor_time_constant = 0.01\n",
}


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_every_kind_flies_through_the_engine(tmp_path, kind):
    sc = scenario(tmp_path, KINDS[kind], kind)
    g = pyquad.example_gains("geo")
    res = pyquad.simulate("geo", g, sc, duration=1.0)
    ev = pyquad.evaluate("geo", g[None, :], sc, duration=1.0, engine="scalar")
    fast = pyquad.evaluate("geo", g[None, :], sc, duration=1.0, engine="batched")
    assert res.status == "ok" and np.isfinite(res.itse)
    assert ev.itse[0] == res.itse  # evaluate flies the same run
    assert fast.itse[0] == pytest.approx(res.itse, rel=1e-9)  # and so does the SIMD engine
    assert fast.status[0] == "ok"
    plain = pyquad.simulate("geo", g, "nominal", duration=1.0)
    assert res.itse != plain.itse  # the feature did something


def test_the_hover_starts_at_rest_at_its_set_point(tmp_path):
    sc = scenario(tmp_path, KINDS["hover"])
    res = pyquad.simulate("bsc", pyquad.example_gains("bsc"), sc, duration=0.5)
    np.testing.assert_allclose(res.state[0], [1, -1, 2, 0, 0, 0.3] + [0] * 6)


def test_corner_in_hz_equals_two_pi_times_the_corner_in_rad_s(tmp_path):
    hz = scenario(tmp_path, '[readings]\ncorner_unit = "Hz"\n', "hz")
    g = pyquad.example_gains("bsc").copy()
    spec = pyquad.param_spec("bsc")
    corners = np.array([n.endswith(".N") for n in spec.names])
    g[corners] = 12.0  # 12 Hz = 75.4 rad/s, inside Table 2's 10..100
    in_rad = g.copy()
    in_rad[corners] = 2 * np.pi * 12.0
    a = pyquad.simulate("bsc", g, hz, duration=2.0)
    b = pyquad.simulate("bsc", in_rad, "nominal", duration=2.0)
    np.testing.assert_allclose(a.state, b.state, rtol=1e-12, atol=1e-12)


def test_exact_position_rates_use_the_measured_velocity(tmp_path):
    # At the set point but moving at 0.5 m/s in x: BSC's u_x = e + a1 de + a2 (de + a1 e)
    # is (a1 + a2) de with e = 0, and de is -0.5 exactly under the "exact" reading, 0 under
    # the filter (at rest on its first sample); the commanded pitch is atan(u_x / g).
    text = (
        '[trajectory]\nkind = "hover"\nposition = [0, 0, 1]\n'
        "[initial]\nstate = [0, 0, 1, 0, 0, 0, 0.5, 0, 0, 0, 0, 0]\n"
    )
    exact = scenario(tmp_path, text + '[readings]\nposition_derivative = "exact"\n', "e")
    filtered = scenario(tmp_path, text, "f")
    g = pyquad.example_gains("bsc")
    spec = pyquad.param_spec("bsc")
    a1, a2 = g[spec.names.index("x.a1")], g[spec.names.index("x.a2")]
    a = pyquad.simulate("bsc", g, exact, duration=0.01)
    b = pyquad.simulate("bsc", g, filtered, duration=0.01)
    assert a.command[0, 1] == pytest.approx(np.arctan((a1 + a2) * -0.5 / 9.81), rel=1e-12)
    assert b.command[0, 1] == 0.0

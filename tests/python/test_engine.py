"""The Python API of the engine: physics against scipy, batch == single, outputs."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from plant_reference import rhs, rotor_wr
from scipy.integrate import solve_ivp

import pyquad


def _held_solve_ivp(s0, U, dt, mass, dist):
    """Integrate step by step with each row of U held, to tight tolerances."""
    s = np.asarray(s0, float)
    out = [s]
    for k in range(len(U)):
        wr = rotor_wr(U[k])
        d = dist[k] if dist is not None else np.zeros(3)
        sol = solve_ivp(
            lambda _t, y, u=U[k], wr=wr, d=d: rhs(y, u, wr, mass, d),
            (0.0, dt),
            s,
            method="DOP853",
            rtol=1e-12,
            atol=1e-13,
        )
        s = sol.y[:, -1]
        out.append(s)
    return np.array(out)


@pytest.mark.parametrize("scenario", ["nominal", "robust"])
def test_integrate_plant_agrees_with_solve_ivp(scenario):
    # Inputs from a real closed-loop run excite every coupling term; its first steps
    # command roll accelerations of several thousand rad/s^2.
    res = pyquad.simulate("bsc", pyquad.example_gains("bsc"), scenario, duration=0.3)
    U = res.U
    rng = np.random.default_rng(3)
    dist = rng.uniform(-2, 2, size=(len(U), 3)) if scenario == "robust" else None
    mass = 6.24 if scenario == "robust" else 5.2
    s0 = res.state[0]
    truth = _held_solve_ivp(s0, U, 1e-3, mass, dist)
    # At the engine's step, RK4's own truncation error is all that separates the two ...
    ours = pyquad.integrate_plant(s0, U, dt=1e-3, mass=mass, disturbance=dist)
    assert ours.shape == (len(U) + 1, 12)
    err = np.abs(ours - truth).max()
    assert err < 1e-6
    # ... and it falls 16x per halving of the step: with each input held over 8 substeps
    # the engine matches the tight-tolerance solution to 1e-10.
    sub = 8
    fine = pyquad.integrate_plant(
        s0,
        np.repeat(U, sub, axis=0),
        dt=1e-3 / sub,
        mass=mass,
        disturbance=None if dist is None else np.repeat(dist, sub, axis=0),
    )[::sub]
    assert_allclose(fine, truth, rtol=1e-10, atol=1e-10)
    half = pyquad.integrate_plant(
        s0,
        np.repeat(U, 2, axis=0),
        dt=5e-4,
        mass=mass,
        disturbance=None if dist is None else np.repeat(dist, 2, axis=0),
    )[::2]
    ratio = err / np.abs(half - truth).max()
    assert 12 < ratio < 20


def test_simulate_state_is_the_plant_driven_by_its_recorded_inputs():
    res = pyquad.simulate("smc", pyquad.example_gains("smc"), duration=0.5)
    replay = pyquad.integrate_plant(res.state[0], res.U)
    assert_allclose(replay[:-1], res.state, rtol=0, atol=1e-12)


def test_recorded_errors_and_itse_follow_eq_68():
    res = pyquad.simulate("ibsc", pyquad.example_gains("ibsc"), duration=2.0)
    assert_allclose(res.errors[:, :3], res.reference[:, :3] - res.state[:, :3], atol=1e-15)
    assert_allclose(res.errors[:, 3:5], res.command - res.state[:, 3:5], atol=1e-15)
    itse = np.sum(res.t * np.sum(res.errors**2, axis=1) * 1e-3)
    assert res.itse == pytest.approx(itse, rel=1e-12)
    assert res.t[0] == 0.0 and res.t[-1] == pytest.approx(2.0 - 1e-3)


def test_spiral_reference_is_eq_67():
    res = pyquad.simulate("bsc", pyquad.example_gains("bsc"), duration=1.0)
    w = 0.25 * np.pi
    assert_allclose(res.reference[:, 0], 5 * np.cos(w * res.t), atol=1e-12)
    assert_allclose(res.reference[:, 1], 5 * np.sin(w * res.t), atol=1e-12)
    assert_allclose(res.reference[:, 2], res.t, atol=1e-12)
    assert_array_equal(res.reference[:, 3], 0.0)
    assert_array_equal(res.state[0], [5, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0])


def test_evaluate_equals_one_by_one_simulate():
    """The scalar engine's evaluate is simulate, bit for bit (the batched engine is held
    to it in test_batched.py)."""
    ctrl = "ismc"
    spec = pyquad.param_spec(ctrl)
    rng = np.random.default_rng(0)
    base = pyquad.example_gains(ctrl)
    batch = [base]
    for _ in range(5):  # perturbations, some of them unstable
        g = base * rng.uniform(0.3, 3.0, size=base.size)
        batch.append(np.clip(g, spec.lower, spec.upper))
    batch.append(rng.uniform(spec.lower, spec.upper))
    batch = np.array(batch)
    thresholds = np.full(len(batch), np.inf)
    thresholds[1] = 1e-3
    for scenario in ("nominal", "robust"):
        ev = pyquad.evaluate(
            ctrl, batch, scenario, duration=3.0, seed=4, thresholds=thresholds, engine="scalar"
        )
        for i, g in enumerate(batch):
            th = None if np.isinf(thresholds[i]) else thresholds[i]
            one = pyquad.simulate(ctrl, g, scenario, duration=3.0, seed=4, itse_threshold=th)
            assert ev.itse[i] == one.itse
            assert ev.status[i] == one.status
            assert ev.t_end[i] == one.t_end
            assert ev.cost[i] == one.cost
            assert ev.steps[i] == len(one.t)
        assert ev.status[1] == "abandoned"


def test_statuses_and_costs():
    ctrl = "bsc"
    spec = pyquad.param_spec(ctrl)
    good = pyquad.example_gains(ctrl)
    bad = good.copy()
    for i, n in enumerate(spec.names):
        if n.startswith(("phi.", "theta.")):
            bad[i] = 10.0 if n.endswith(".N") else spec.upper[i]
    ev = pyquad.evaluate(ctrl, [good, bad, good], thresholds=[np.inf, np.inf, 1e-4])
    assert list(ev.status) == ["ok", "diverged", "abandoned"]
    bound = pyquad.stable_itse_bound(20.0)
    assert ev.cost[0] == ev.itse[0] < bound
    assert bound < ev.cost[1] < 2 * bound
    assert np.isfinite(ev.itse).all()
    assert ev.itse[2] > 1e-4 and ev.itse[2] <= ev.itse[0]
    assert ev.steps[1] < 20000 and ev.steps[2] < 20000
    res = pyquad.simulate(ctrl, bad)
    assert res.status == "diverged" and "pi/2" in res.reason and res.t_end < 20
    assert np.isfinite(res.state).all()


def test_gains_mapping_equals_sequence():
    ctrl = "pid"
    g = pyquad.example_gains(ctrl)
    mapping = pyquad.gains_dict(ctrl, g)
    a = pyquad.simulate(ctrl, g, duration=1.0)
    b = pyquad.simulate(ctrl, dict(reversed(list(mapping.items()))), duration=1.0)
    assert a.itse == b.itse
    assert_array_equal(a.state, b.state)


def test_seed_repeats_and_changes_robust_runs():
    g = pyquad.example_gains("smc")
    a = pyquad.evaluate("smc", [g, g], "robust", duration=2.0, seed=7).itse
    b = pyquad.evaluate("smc", [g], "robust", duration=2.0, seed=7).itse
    c = pyquad.evaluate("smc", [g], "robust", duration=2.0, seed=8).itse
    assert a[0] == a[1] == b[0]
    assert c[0] != b[0]
    # The nominal scenario has no disturbance: the seed does not matter there.
    n1 = pyquad.evaluate("smc", [g], duration=2.0, seed=1).itse
    n2 = pyquad.evaluate("smc", [g], duration=2.0, seed=2).itse
    assert n1[0] == n2[0]


def test_rotor_speed_limit_clips_rotors():
    g = pyquad.example_gains("bsc")
    free = pyquad.simulate("bsc", g, duration=2.0)
    capped = pyquad.simulate("bsc", g, duration=2.0, max_rotor_speed=700.0)
    assert free.rotor_speeds.max() > 700.0
    assert capped.rotor_speeds.max() <= 700.0 + 1e-9
    assert capped.itse != free.itse


def test_param_spec_matches_table_2(random_cases):
    counts = {"pid": 24, "bsc": 18, "ibsc": 24, "smc": 30, "ismc": 36}
    for ctrl, n in counts.items():
        spec = pyquad.param_spec(ctrl)
        assert len(spec) == n == len(spec.lower) == len(spec.upper)
        for name, lo, hi in zip(spec.names, spec.lower, spec.upper):
            sym = name.split(".")[1]
            expected = {"N": (10, 100), "v": (0.001, 100)}.get(
                sym, (-10, 100) if ctrl == "pid" else (0, 100)
            )
            assert (lo, hi) == expected, name
    # Random in-bounds gain sets never produce NaN: the run ends ok, diverged or abandoned.
    rng = np.random.default_rng(1)
    for ctrl in counts:
        spec = pyquad.param_spec(ctrl)
        batch = rng.uniform(spec.lower, spec.upper, size=(random_cases, len(spec)))
        ev = pyquad.evaluate(ctrl, batch, duration=2.0)
        assert np.isfinite(ev.itse).all() and np.isfinite(ev.cost).all()
        assert set(ev.status) <= {"ok", "diverged"}


def test_evaluate_releases_the_gil():
    # While one thread is inside a long evaluate(), another keeps running Python: the
    # longest pause it sees is far shorter than the call (with the GIL held it would
    # be stopped for the whole call).
    import sys
    import threading
    import time

    g = pyquad.example_gains("bsc")
    batch = np.repeat(g[None, :], 600, axis=0)  # about 0.5 s in the batched engine
    done = threading.Event()
    span = {}

    def work():
        t0 = time.perf_counter()
        pyquad.evaluate("bsc", batch)
        span["call"] = time.perf_counter() - t0
        done.set()

    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-4)
    try:
        worker = threading.Thread(target=work)
        last = time.perf_counter()
        worker.start()
        gap = 0.0
        while not done.is_set():
            now = time.perf_counter()
            gap = max(gap, now - last)
            last = now
        worker.join()
    finally:
        sys.setswitchinterval(old)
    assert span["call"] > 0.1
    assert gap < 0.5 * span["call"], (gap, span["call"])


@pytest.mark.parametrize(
    "ctrl,scenario", [("bsc", "nominal"), ("ismc", "robust"), ("geo", "realistic")]
)
def test_effort_summaries_equal_the_recording(ctrl, scenario):
    # The engine's running effort against the same measures computed from the recorded
    # U and rotor speeds (NumPy): peak thrust and rotor speed, RMS of U1 minus the
    # plant's hover thrust, and the rotors' work km sum(w^3) dt.
    from pyquad.scenarios import load_scenario

    g = pyquad.tuned_gains(ctrl)
    res = pyquad.simulate(ctrl, g, scenario, duration=5.0)
    ev = pyquad.evaluate(ctrl, g[None, :], scenario, duration=5.0)
    mass = load_scenario(scenario).data["plant"]["mass"]
    want = {
        "peak_thrust": res.U[:, 0].max(),
        "peak_rotor_speed": res.rotor_speeds.max(),
        "thrust_rms_deviation": np.sqrt(np.mean((res.U[:, 0] - mass * 9.81) ** 2)),
        "rotor_energy": np.sum(pyquad.PARAMS["km"] * (res.rotor_speeds**3).sum(axis=1)) * 1e-3,
    }
    for name in pyquad.engine.EFFORTS:
        assert res.effort[name] == pytest.approx(want[name], rel=1e-9), name
        assert ev.effort[name][0] == pytest.approx(want[name], rel=1e-9), name

"""geo, the geometric tracking law on SE(3) beyond the paper (docs/model.md)."""

from __future__ import annotations

import numpy as np
import pytest
from geo_reference import fly
from numpy.testing import assert_allclose

import pyquad

P = pyquad.PARAMS


def test_registry_lists_geo_beyond_the_paper():
    assert pyquad.CONTROLLERS[:6] == ("pid", "bsc", "ibsc", "smc", "ismc", "geo")
    assert pyquad.PAPER_CONTROLLERS == ("pid", "bsc", "ibsc", "smc", "ismc")
    # the baselines follow geo, every one beyond the paper
    assert {"cascade", "indi", "lqr"} <= set(pyquad.CONTROLLERS[6:])
    assert all(pyquad.beyond_paper(c) for c in pyquad.CONTROLLERS[5:])


def test_spec_names_bounds_and_symbols():
    spec = pyquad.param_spec("geo")
    pos = [f"{a}.{s}" for a in "xyz" for s in ("kx", "kv")]
    att = [f"{a}.{s}" for a in ("phi", "theta") for s in ("kR", "kOmega", "N")]
    assert spec.names == tuple(pos + att + ["psi.kR", "psi.kOmega"])
    hi = {"kx": 1e4, "kv": 200.0, "kR": 1e4, "kOmega": 200.0, "N": 100.0}
    for n, lo, up in zip(spec.names, spec.lower, spec.upper):
        sym = n.split(".")[1]
        assert lo == (10.0 if sym == "N" else 0.0) and up == hi[sym], n
    assert spec.symbols == ("kx", "kv", "kR", "kOmega", "N")
    assert spec.axis_symbols["y"] == ("kx", "kv") and spec.axis_symbols["theta"][-1] == "N"
    assert not spec.uniform
    assert "x, y, z: kx, kv; phi, theta: kR, kOmega, N; psi: kR, kOmega" in repr(spec)


@pytest.mark.parametrize("gains", ["example", "tuned"])
@pytest.mark.parametrize("scenario", ["nominal", "robust"])
def test_shipped_gains_fly_the_spiral(gains, scenario):
    g = pyquad.example_gains("geo") if gains == "example" else pyquad.tuned_gains("geo")
    res = pyquad.simulate("geo", g, scenario, seed=0)
    assert res.status == "ok", res.reason
    assert res.t_end == 20.0
    # After the initial transient (the spiral starts at 3.9 m/s, the vehicle at rest).
    late = np.linalg.norm(res.errors[10000:, :3], axis=1).max()
    assert late < (0.01 if scenario == "nominal" else 0.3)


def test_tuned_gains_reproduce_their_recorded_itse():
    import json
    from importlib import resources

    doc = json.loads((resources.files("pyquad") / "data/tuned_gains/geo.json").read_text())
    res = pyquad.simulate("geo", pyquad.tuned_gains("geo"))
    assert res.itse == pytest.approx(doc["itse"], rel=1e-12)


def _rotation(phi, theta, psi):
    cf, sf, ct, st, cp, sp = (f(a) for a in (phi, theta, psi) for f in (np.cos, np.sin))
    rz = np.array([[cp, -sp, 0], [sp, cp, 0], [0, 0, 1]])
    ry = np.array([[ct, 0, st], [0, 1, 0], [-st, 0, ct]])
    rx = np.array([[1, 0, 0], [0, cf, -sf], [0, sf, cf]])
    return rz @ ry @ rx


def test_first_step_is_the_documented_law():
    # At t = 0 the filters are at rest (Omega_d = dOmega_d = 0), so U follows from
    # s(0) and the spiral's sample alone: the law of docs/model.md, in NumPy.
    g = pyquad.example_gains("geo")
    kx, kv = g[0:6:2], g[1:6:2]
    kR, kOm = g[[6, 9, 12]], g[[7, 10, 13]]
    w = 0.25 * np.pi
    p, v = np.array([5.0, 0, 0]), np.zeros(3)
    pd, vd, ad = np.array([5.0, 0, 0]), np.array([0, 5 * w, 1.0]), np.array([-5 * w * w, 0, 0])
    a = -kx * (p - pd) - kv * (v - vd) + np.array([0, 0, P["g"]]) + ad
    a[2] = max(a[2], 0.981)
    a_xy = np.hypot(a[0], a[1])
    assert np.arctan2(a_xy, a[2]) > np.pi / 4  # the initial velocity error: tilt-limited
    a[:2] *= a[2] * np.tan(np.pi / 4) / a_xy
    b3 = a / np.linalg.norm(a)
    R = _rotation(0.0, 0.0, 0.0)
    u1 = P["m"] * a @ R[:, 2]
    phi_c = np.arctan2(-b3[1], np.hypot(b3[0], b3[2]))  # psi_d = 0: Rz(-psi_d) b3 = b3
    theta_c = np.arctan2(b3[0], b3[2])
    Rd = _rotation(phi_c, theta_c, 0.0)
    assert_allclose(Rd[:, 2], b3, atol=1e-15)
    E = Rd.T @ R - R.T @ Rd
    e_R = 0.5 * np.array([E[2, 1], E[0, 2], E[1, 0]])
    J = np.array([P["Jxx"], P["Jyy"], P["Jzz"]])
    M = J * (-kR * e_R - kOm * np.zeros(3))
    res = pyquad.simulate("geo", g, duration=0.002)
    assert_allclose(res.U[0], [u1, *M], rtol=1e-12, atol=1e-15)
    assert_allclose(res.command[0], [phi_c, theta_c], atol=1e-15)
    assert_allclose(res.errors[0, 3:5], [phi_c, theta_c], atol=1e-15)


def test_evaluate_equals_simulate():
    spec = pyquad.param_spec("geo")
    rng = np.random.default_rng(3)
    batch = np.array([pyquad.example_gains("geo"), rng.uniform(spec.lower, spec.upper)])
    for engine in ("scalar", "batched"):  # bit for bit; to 1e-9 (tests/python/test_batched.py)
        ev = pyquad.evaluate("geo", batch, "robust", duration=2.0, seed=1, engine=engine)
        for i, g in enumerate(batch):
            one = pyquad.simulate("geo", g, "robust", duration=2.0, seed=1)
            assert (ev.status[i], ev.t_end[i]) == (one.status, one.t_end)
            assert ev.itse[i] == pytest.approx(one.itse, rel=0 if engine == "scalar" else 1e-9)


@pytest.mark.parametrize("which", ["example", "tuned", "stiff"])
def test_a_run_matches_an_independent_numpy_transcription(which):
    # tests/python/geo_reference.py: the law of docs/model.md and the plant of SPEC.md
    # in plain NumPy with a textbook RK4, sharing no code with the engine.
    gains = {
        "example": lambda: pyquad.example_gains("geo"),
        "tuned": lambda: pyquad.tuned_gains("geo"),
        "stiff": lambda: np.array([30, 9, 20, 7, 60, 12, 3000, 110, 90, 2500, 100, 70, 500, 45.0]),
    }[which]()
    states, inputs, itse = fly(gains, duration=2.0)
    res = pyquad.simulate("geo", gains, duration=2.0)
    assert res.status == "ok"
    assert_allclose(res.state, states, rtol=1e-9, atol=1e-9)
    assert_allclose(res.U, inputs, rtol=1e-8, atol=1e-8)
    assert res.itse == pytest.approx(itse, rel=1e-9)


def test_the_transcription_comparison_can_fail():
    gains = pyquad.example_gains("geo")
    other = gains.copy()
    other[6] *= 1.1  # phi.kR
    states, _, _ = fly(other, duration=2.0)
    res = pyquad.simulate("geo", gains, duration=2.0)
    assert np.max(np.abs(res.state - states)) > 1e-6

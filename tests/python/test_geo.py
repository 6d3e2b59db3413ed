"""geo, the geometric tracking law on SE(3) beyond the paper (docs/model.md)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import pyquad

P = pyquad.PARAMS


def test_registry_lists_geo_beyond_the_paper():
    assert pyquad.CONTROLLERS == ("pid", "bsc", "ibsc", "smc", "ismc", "geo")
    assert pyquad.PAPER_CONTROLLERS == ("pid", "bsc", "ibsc", "smc", "ismc")


def test_spec_names_bounds_and_symbols():
    spec = pyquad.param_spec("geo")
    pos = [f"{a}.{s}" for a in "xyz" for s in ("kx", "kv")]
    att = [f"{a}.{s}" for a in ("phi", "theta", "psi") for s in ("kR", "kOmega", "N")]
    assert spec.names == tuple(pos + att)
    hi = {"kx": 1e4, "kv": 200.0, "kR": 1e4, "kOmega": 200.0, "N": 100.0}
    for n, lo, up in zip(spec.names, spec.lower, spec.upper):
        sym = n.split(".")[1]
        assert lo == (10.0 if sym == "N" else 0.0) and up == hi[sym], n
    assert spec.symbols == ("kx", "kv", "kR", "kOmega", "N")
    assert spec.axis_symbols["y"] == ("kx", "kv") and spec.axis_symbols["theta"][-1] == "N"
    assert not spec.uniform
    assert "x, y, z: kx, kv; phi, theta, psi: kR, kOmega, N" in repr(spec)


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
    kR, kOm = g[6::3], g[7::3]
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
    b2 = np.cross(b3, [1.0, 0, 0])
    b2 /= np.linalg.norm(b2)
    Rd = np.column_stack([np.cross(b2, b3), b2, b3])
    E = Rd.T @ R - R.T @ Rd
    e_R = 0.5 * np.array([E[2, 1], E[0, 2], E[1, 0]])
    J = np.array([P["Jxx"], P["Jyy"], P["Jzz"]])
    M = J * (-kR * e_R - kOm * np.zeros(3))
    res = pyquad.simulate("geo", g, duration=0.002)
    assert_allclose(res.U[0], [u1, *M], rtol=1e-12, atol=1e-15)
    phi_c = np.arctan2(Rd[2, 1], Rd[2, 2])
    theta_c = -np.arcsin(np.clip(Rd[2, 0], -1, 1))
    assert_allclose(res.command[0], [phi_c, theta_c], atol=1e-15)
    assert_allclose(res.errors[0, 3:5], [phi_c, theta_c], atol=1e-15)


def test_evaluate_equals_simulate():
    spec = pyquad.param_spec("geo")
    rng = np.random.default_rng(3)
    batch = np.array([pyquad.example_gains("geo"), rng.uniform(spec.lower, spec.upper)])
    ev = pyquad.evaluate("geo", batch, "robust", duration=2.0, seed=1)
    for i, g in enumerate(batch):
        one = pyquad.simulate("geo", g, "robust", duration=2.0, seed=1)
        assert (ev.itse[i], ev.status[i], ev.t_end[i]) == (one.itse, one.status, one.t_end)


class _Tustin:
    """docs/model.md's filtered differentiator N s / (s + N), started at rest."""

    def __init__(self, n, dt):
        self.c1, self.c2 = 2 * n / (2 + n * dt), (2 - n * dt) / (2 + n * dt)
        self.u = self.y = None

    def __call__(self, u):
        self.y = 0.0 if self.u is None else self.c1 * (u - self.u) + self.c2 * self.y
        self.u = u
        return self.y


def _geo_step(g, s, ref, wr_prev, filters):
    """One control step of docs/model.md's geo, written from the text."""
    kx, kv, kR, kOm = g[0:6:2], g[1:6:2], g[6::3], g[7::3]
    pos, vel, acc, psi_d = ref
    a = -kx * (s[:3] - pos) - kv * (s[6:9] - vel) + np.array([0, 0, P["g"]]) + acc
    a[2] = max(a[2], 0.981)
    a_xy = np.hypot(a[0], a[1])
    if np.arctan2(a_xy, a[2]) > np.pi / 4:
        a[:2] *= a[2] * np.tan(np.pi / 4) / a_xy
    b3 = a / np.linalg.norm(a)
    R = _rotation(*s[3:6])
    u1 = P["m"] * a @ R[:, 2]
    b2 = np.cross(b3, [np.cos(psi_d), np.sin(psi_d), 0.0])
    b2 /= np.linalg.norm(b2)
    Rd = np.column_stack([np.cross(b2, b3), b2, b3])
    eta = [
        np.arctan2(Rd[2, 1], Rd[2, 2]),
        -np.arcsin(np.clip(Rd[2, 0], -1, 1)),
        np.arctan2(Rd[1, 0], Rd[0, 0]),
    ]
    om_d = np.array([f(e) for f, e in zip(filters[0], eta)])
    dom_d = np.array([f(w) for f, w in zip(filters[1], om_d)])
    om = s[9:12]
    E = Rd.T @ R - R.T @ Rd
    e_R = 0.5 * np.array([E[2, 1], E[0, 2], E[1, 0]])
    RtRd = R.T @ Rd
    e_om = om - RtRd @ om_d
    J = np.array([P["Jxx"], P["Jyy"], P["Jzz"]])
    M = J * (-kR * e_R - kOm * e_om - np.cross(om, RtRd @ om_d) + RtRd @ dom_d)
    M += np.cross(om, J * om) + P["Jr"] * wr_prev * np.array([s[10], -s[9], 0.0])
    return np.array([u1, *M]), eta[:2]


def test_a_short_run_matches_the_documented_law_in_numpy():
    # The engine's run against this file's NumPy reading of docs/model.md, flown
    # with integrate_plant step by step; rounding is all that separates them.
    g = pyquad.tuned_gains("geo")  # stiff gains: every term of the law matters
    n, dt = 300, 1e-3
    res = pyquad.simulate("geo", g, duration=n * dt)
    filters = [[_Tustin(N, dt) for N in g[8::3]] for _ in range(2)]
    w = 0.25 * np.pi
    s, wr_prev = res.state[0].copy(), 0.0
    for k in range(n):
        t = k * dt
        ref = (
            np.array([5 * np.cos(w * t), 5 * np.sin(w * t), t]),
            np.array([-5 * w * np.sin(w * t), 5 * w * np.cos(w * t), 1.0]),
            np.array([-5 * w * w * np.cos(w * t), -5 * w * w * np.sin(w * t), 0.0]),
            0.0,
        )
        U, cmd = _geo_step(g, s, ref, wr_prev, filters)
        assert_allclose(res.state[k], s, rtol=1e-9, atol=1e-10, err_msg=f"t = {t}")
        assert_allclose(res.U[k], U, rtol=1e-8, atol=1e-9, err_msg=f"t = {t}")
        assert_allclose(res.command[k], cmd, atol=1e-10)
        w2 = pyquad._core.rotor_speeds_squared(U)
        rotor = np.sqrt(np.maximum(w2, 0.0))
        wr_prev = -rotor[0] + rotor[1] - rotor[2] + rotor[3]
        s = pyquad.integrate_plant(s, U[None, :], dt=dt)[1]

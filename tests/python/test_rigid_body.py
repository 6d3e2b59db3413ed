"""The rigid-body plant (docs/model.md, "The rigid-body plant") against independent truths:
RotorPy's Multirotor open loop, the conservation laws of a tumbling body, the rotors'
gyroscopic moment by hand, and the exact Euler-angle rates a law is shown."""

from __future__ import annotations

import numpy as np
import pytest

import pyquad
from pyquad import _core

M, JXX, JYY, JZZ, ARM, KT, KM = 5.2, 3.8e-3, 3.8e-3, 7.1e-3, 0.32, 3.13e-5, 7.5e-7
HOVER = np.sqrt(M * 9.81 / (4 * KT))
J = np.array([JXX, JYY, JZZ])


def quat_matrix(q: np.ndarray) -> np.ndarray:
    """Body-to-world rotation of (w, x, y, z), written out independently of the engine."""
    w, x, y, z = q
    return np.array(
        [
            [w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z],
        ]
    )


def rotorpy_run(w: np.ndarray, s0: np.ndarray, dt: float) -> np.ndarray:
    """RotorPy's Multirotor flown open loop with rotor speeds w (n x 4) held per step:
    aerodynamics, wind and motor lag off (the speeds are set to the command each step).
    Returns n x 13 states [x, v, q (w first), body rates] after each step."""
    rotorpy = pytest.importorskip("rotorpy.vehicles.multirotor")
    # The paper's "+" vehicle in RotorPy's terms: rotor 1 on +x, 2 on -y, 3 on -x, 4 on +y
    # (U2 = l kt (w4^2 - w2^2), U3 = l kt (w3^2 - w1^2)); RotorPy's rotor_directions is the
    # sign of each rotor's yaw moment on the body: U4 = km (w2^2 + w4^2 - w1^2 - w3^2).
    params = {
        "mass": M, "Ixx": JXX, "Iyy": JYY, "Izz": JZZ, "Ixy": 0.0, "Ixz": 0.0, "Iyz": 0.0,
        "num_rotors": 4, "rI": np.zeros(3),
        "rotor_pos": {"r1": np.array([ARM, 0, 0]), "r2": np.array([0, -ARM, 0]),
                      "r3": np.array([-ARM, 0, 0]), "r4": np.array([0, ARM, 0])},
        "rotor_directions": np.array([-1, 1, -1, 1]),
        "k_eta": KT, "k_m": KM, "tau_m": 0.01, "rotor_speed_min": 0.0, "rotor_speed_max": 1e5,
    }  # fmt: skip
    kwargs = {"method": "DOP853", "rtol": 1e-13, "atol": 1e-13}
    vehicle = rotorpy.Multirotor(params, aero=False, integrator_kwargs=kwargs)
    r0 = _core.integrate_rigid_body(s0, w[:0], dt, M, 0.0)[0]
    st = {"x": r0[0:3], "v": r0[3:6], "q": np.r_[r0[7:10], r0[6]], "w": r0[10:13],
          "wind": np.zeros(3), "rotor_speeds": w[0]}  # fmt: skip
    out = []
    for k in range(len(w)):
        st["rotor_speeds"] = w[k].copy()
        st = vehicle.step(st, {"cmd_motor_speeds": w[k]}, dt)
        out.append(np.r_[st["x"], st["v"], st["q"][3], st["q"][:3], st["w"]])
    return np.array(out)


def attitude_gap(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """The largest element of R(qa) - R(qb), row by row: for small gaps, the rotation angle
    between the attitudes to first order (rad), without arccos's loss of precision near 1."""
    return np.array([np.abs(quat_matrix(a) - quat_matrix(b)).max() for a, b in zip(qa, qb)])


def tilt_deg(q: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(np.clip(1 - 2 * (q[:, 1] ** 2 + q[:, 2] ** 2), -1, 1)))


def manoeuvre(kind: str, n: int = 200, dt: float = 0.01) -> np.ndarray:
    """Rotor speeds held for ``dt`` each, over n steps (2 s), per kind of manoeuvre."""
    t = np.arange(n) * dt
    w = np.full((n, 4), HOVER)
    if kind == "roll":  # rotors 2 and 4: roll only
        w[:, 3] += 0.55 * np.cos(3 * t)
        w[:, 1] -= 0.55 * np.cos(3 * t)
    elif kind == "pitch":
        w[:, 2] += 0.25 * np.cos(2 * t)
        w[:, 0] -= 0.25 * np.cos(2 * t)
    elif kind == "yaw":
        w[:, [1, 3]] += 30.0
        w[:, [0, 2]] -= 30.0
    elif kind == "mixed":
        w[:, 0] += 1.0 * np.cos(3 * t) + 20.0  # and a yaw rate
        w[:, 2] += 20.0
        w[:, 3] += 0.8 * np.cos(2 * t)
        w[:, 1] -= 0.6 * np.cos(5 * t)
    return w


@pytest.mark.parametrize("kind", ["hover", "roll", "pitch", "yaw", "mixed"])
def test_open_loop_agrees_with_rotorpy(kind):
    w = manoeuvre(kind)  # held for 10 ms each: RotorPy's adaptive DOP853 between changes
    s0 = np.zeros(12)
    s0[:3] = [1.0, -2.0, 3.0]
    s0[5] = 0.3
    theirs = rotorpy_run(w, s0, 0.01)
    # Our RK4 at 0.25 ms (its error, ~dt^4, well under 1e-9 m), compared every 10 ms.
    fine = _core.integrate_rigid_body(s0, np.repeat(w, 40, axis=0), 2.5e-4, M, 0.0)
    ours = fine[40::40, :13]  # RotorPy has no rotor inertia: Jr = 0
    assert np.abs(ours[:, :3] - theirs[:, :3]).max() < 1e-9
    assert attitude_gap(ours[:, 6:10], theirs[:, 6:10]).max() < 1e-9
    assert np.abs(ours[:, 10:13] - theirs[:, 10:13]).max() < 1e-9
    peak = tilt_deg(ours[:, 6:10]).max()
    assert peak <= 60.0
    if kind in ("roll", "pitch", "mixed"):
        assert peak > 20.0  # a real manoeuvre, not a hover in disguise


def test_a_tumbling_body_keeps_its_energy_and_momentum():
    s0 = np.zeros(12)
    s0[3:6] = [0.2, -0.4, 1.0]
    s0[9:12] = [3.0, -5.0, 2.0]  # Euler rates; the engine turns them into body rates
    r = _core.integrate_rigid_body(s0, np.zeros((10_000, 4)), 1e-3, M, 6e-5)
    q, om = r[:, 6:10], r[:, 10:13]
    energy = 0.5 * np.sum(J * om**2, axis=1)
    momentum = np.array([quat_matrix(qk) @ (J * wk) for qk, wk in zip(q, om)])  # world frame
    assert np.abs(energy / energy[0] - 1).max() < 1e-10
    assert np.abs(momentum - momentum[0]).max() / np.linalg.norm(momentum[0]) < 1e-10
    assert np.abs(np.linalg.norm(q, axis=1) - 1).max() < 1e-14
    assert np.abs(om[-1] - om[0]).max() > 0.1  # it does tumble (an asymmetric body)


def test_the_gyroscopic_moment_of_one_spinning_rotor_by_hand():
    # Rotor 1 alone at w, spinning about +z (its yaw moment on the body is -km w^2), the
    # body rolling at p: the rotor's momentum h = Jr w e3 gives the body -omega x h.
    w, p, jr = 500.0, 2.0, 6e-5
    s0 = np.zeros(12)
    s0[9] = p
    dt = 1e-9  # a forward difference: omega' at the start to O(dt)
    r = _core.integrate_rigid_body(s0, np.array([[w, 0.0, 0.0, 0.0]]), dt, M, jr)
    om_dot = (r[1, 10:13] - r[0, 10:13]) / dt
    h = np.array([0.0, 0.0, jr * w])
    torque = np.array([0.0, -ARM * KT * w**2, -KM * w**2])  # rotor 1 on +x
    expected = (torque - np.cross([p, 0.0, 0.0], J * [p, 0.0, 0.0] + h)) / J
    np.testing.assert_allclose(om_dot, expected, rtol=1e-5, atol=1e-5)
    assert om_dot[1] > -ARM * KT * w**2 / JYY  # the gyroscopic part pitches nose-up here
    no_rotor = _core.integrate_rigid_body(s0, np.array([[w, 0.0, 0.0, 0.0]]), dt, M, 0.0)
    gyro = om_dot[1] - (no_rotor[1, 11] - no_rotor[0, 11]) / dt
    np.testing.assert_allclose(gyro, p * jr * w / JYY, rtol=1e-5)


RIGID = {"description": "the paper's vehicle, rigid body", "plant": {"model": "rigid_body"}}


@pytest.fixture(scope="module")
def rigid_file(tmp_path_factory):
    import tomli_w

    path = tmp_path_factory.mktemp("rigid") / "rigid.toml"
    path.write_bytes(tomli_w.dumps(RIGID).encode())
    return str(path)


@pytest.mark.parametrize("ctrl", pyquad.CONTROLLERS)
def test_every_law_flies_the_rigid_body_and_sees_exact_euler_rates(ctrl, rigid_file):
    res = pyquad.simulate(ctrl, pyquad.example_gains(ctrl), rigid_file, duration=5.0)
    assert res.status == "ok", res.reason
    paper = pyquad.simulate(ctrl, pyquad.example_gains(ctrl), duration=5.0)
    assert res.itse != paper.itse  # another plant
    s, dt = res.state, 1e-3
    rates = np.gradient(s[:, 3:6], dt, axis=0)  # the angles' own rates, numerically
    calm = slice(1000, -2)  # after the first second's transient, where O(dt^2) is small
    assert np.abs(rates[calm] - s[calm, 9:12]).max() < 1e-4
    one = pyquad.evaluate(ctrl, pyquad.example_gains(ctrl)[None, :], rigid_file, duration=5.0)
    assert one.itse[0] == res.itse  # evaluate and simulate: the same scalar engine


def test_the_batched_engine_flies_the_rigid_body_as_the_scalar_one(rigid_file):
    """(test_rigid_batched.py holds the thorough comparison.)"""
    g = np.tile(pyquad.example_gains("bsc"), (3, 1))
    auto = pyquad.evaluate("bsc", g, rigid_file, duration=2.0)
    scalar = pyquad.evaluate("bsc", g, rigid_file, duration=2.0, engine="scalar")
    batched = pyquad.evaluate("bsc", g, rigid_file, duration=2.0, engine="batched")
    np.testing.assert_array_equal(auto.itse, scalar.itse)
    np.testing.assert_array_equal(batched.itse, scalar.itse)


def test_rotor_thrust_is_never_negative_on_the_rigid_body(rigid_file):
    res = pyquad.simulate("bsc", pyquad.tuned_gains("bsc"), rigid_file, duration=1.0)
    assert res.U[:, 0].min() >= 0.0
    w2 = np.asarray(_core.rotor_speeds_squared(res.U))
    assert w2.min() > -1e-6 * np.abs(w2).max()  # U is what non-negative rotors give


AIRFRAME = {
    "description": "the realistic airframe, T/W 4, ideal rotors and sensors",
    "plant": {
        "model": "rigid_body",
        "Jxx": 0.0682,
        "Jyy": 0.0682,
        "Jzz": 0.129,
        "Jr": 0.0,
        "max_rotor_speed": 1277.0,
    },
    "model": {"Jxx": 0.0682, "Jyy": 0.0682, "Jzz": 0.129, "Jr": 0.0},
}


def test_geo_flies_the_rigid_body_on_body_rates(tmp_path):
    """On a rigid body the geometric law converts the state's Euler rates to body rates
    (and its desired rates likewise); read as body rates, as on Eq. 1's plant, they
    made it flip at 0.8 s on this airframe."""
    import tomli_w

    path = tmp_path / "airframe.toml"
    path.write_bytes(tomli_w.dumps(AIRFRAME).encode())
    res = pyquad.simulate("geo", pyquad.example_gains("geo"), str(path))
    assert res.status == "ok", res.reason
    assert np.degrees(np.abs(res.state[:, 3:5])).max() < 75.0

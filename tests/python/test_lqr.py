"""lqr, the error-state LQR beyond the paper (docs/model.md): its Riccati solution and gain
against SciPy's, on the design the engine flies (pyquad._core.lqr_design)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

import pyquad
from pyquad import _core

SPEC = pyquad.param_spec("lqr")


def relative(a: np.ndarray, b: np.ndarray) -> float:
    """Largest difference over the largest entry (max norms)."""
    return float(np.abs(a - b).max() / np.abs(b).max())


def scipy_design(d: dict) -> tuple[np.ndarray, np.ndarray]:
    A, B, Q, R = d["A"], d["B"], d["Q"], d["R"]
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    return P, K


def random_weights(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(np.asarray(SPEC.lower), np.asarray(SPEC.upper))


def test_design_shapes_and_weights():
    g = pyquad.example_gains("lqr")
    d = _core.lqr_design(g, 0.001)
    assert d["A"].shape == (12, 12) and d["B"].shape == (12, 4)
    assert d["K"].shape == (4, 12) and d["P"].shape == (12, 12)
    q = dict(zip(SPEC.names, g))
    groups = ["pos_xy"] * 2 + ["pos_z", "att_rp", "att_rp", "att_yaw"]
    groups += ["vel_xy"] * 2 + ["vel_z", "rate_rp", "rate_rp", "rate_yaw"]
    assert np.array_equal(np.diag(d["Q"]), [10.0 ** q[f"log10_Q.{s}"] for s in groups])
    inputs = ["thrust", "torque_rp", "torque_rp", "torque_yaw"]
    assert np.array_equal(np.diag(d["R"]), [10.0 ** q[f"log10_R.{s}"] for s in inputs])
    assert d["spectral_radius"] < 1.0


def test_design_refuses_bad_gains_and_steps():
    g = pyquad.example_gains("lqr")
    with pytest.raises(ValueError, match="log10_Q.pos_xy"):
        _core.lqr_design(np.r_[7.0, g[1:]], 0.001)
    with pytest.raises(ValueError, match="takes 11 parameters"):
        _core.lqr_design(g[:-1], 0.001)
    with pytest.raises(ValueError, match="must be positive"):
        _core.lqr_design(g, 0.0)


@pytest.mark.parametrize("dt", [0.001, 0.002, 0.01])
def test_example_design_matches_scipy(dt):
    d = _core.lqr_design(pyquad.example_gains("lqr"), dt)
    P, K = scipy_design(d)
    assert relative(d["P"], P) < 1e-9
    assert relative(d["K"], K) < 1e-9


def newton_step(d: dict, P: np.ndarray) -> np.ndarray:
    """P + X, X = Acl^T X Acl + F(P): one Newton step on the DARE, by SciPy's Stein solver."""
    A, B, Q, R = d["A"], d["B"], d["Q"], d["R"]
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    F = A.T @ P @ A - (B.T @ P @ A).T @ K + Q - P
    X = scipy.linalg.solve_discrete_lyapunov((A - B @ K).T, F)
    return P + 0.5 * (X + X.T)


# Over the whole box SciPy's Schur method is the less accurate of the two: where the closed
# loop decays slowly at 1 ms (spectral radius 1 - 1e-5 or closer) it is off by up to 2e-5
# against a 50-digit solution, the doubling by 1e-12. So the reference for random weights is
# SciPy's solution after one Newton step (which squares its error), and what separates the
# engine's solution from SciPy's own is that step: SciPy's error, not the engine's.
@pytest.mark.parametrize("seed", range(12))
def test_random_designs_match_scipy(seed):
    g = random_weights(seed)
    d = _core.lqr_design(g, 0.001)
    P0, _ = scipy_design(d)
    P = newton_step(d, P0)
    A, B, R = d["A"], d["B"], d["R"]
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    assert relative(d["P"], P) < 1e-9, g
    assert relative(d["K"], K) < 1e-9, g
    assert abs(relative(d["P"], P0) - relative(P, P0)) < 1e-9, g

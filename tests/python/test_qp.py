"""The mpc's QP solver (cpp/control/qp.hpp, ``_core.qp_solve``) against OSQP.

Instances of the mpc's own structure - the condensed QP of the forward subsystem (position,
velocity, pitch, pitch rate; input U3) over N = 10 steps of 0.01 s with the DARE's terminal
cost, a box on the inputs and the tilt limit on the predicted pitch - and random SPD ones
with a box and general rows, each with active and inactive constraints. OSQP solves them
to 1e-12 (polished); ours runs its documented 50 iterations from a cold start (its worst
case: in flight it is warm-started) and then many.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

from pyquad import _core

osqp = pytest.importorskip("osqp")

G, JYY = 9.81, 3.8e-3  # the nominal model (Table 1)
EXAMPLE = {"pos": 2.0, "vel": 0.0, "att": 2.0, "rate": 0.0, "torque": 2.0}  # lqr's example
ITERATIONS, RHO, SIGMA, ALPHA = 50, 0.4, 1e-6, 1.6  # qp::Settings(), the documented ones


def forward_qp(log10w: dict[str, float], N: int = 10, h: float = 0.01):
    """H, F (f = F x0), the prediction of the pitch (theta = Phi_th x0 + G_th u)."""
    Ac = np.zeros((4, 4))
    Ac[0, 1], Ac[1, 2], Ac[2, 3] = 1.0, G, 1.0
    Bc = np.array([[0.0], [0.0], [0.0], [1.0 / JYY]])
    M = np.zeros((5, 5))
    M[:4, :4], M[:4, 4:] = Ac, Bc
    E = sla.expm(M * h)
    A, B = E[:4, :4], E[:4, 4:]
    Q = np.diag([10 ** log10w[k] for k in ("pos", "vel", "att", "rate")])
    R = np.array([[10 ** log10w["torque"]]])
    P = sla.solve_discrete_are(A, B, Q, R)
    powers = [np.linalg.matrix_power(A, k) for k in range(N + 1)]
    Phi = np.vstack([powers[k] for k in range(1, N + 1)])
    Gam = np.zeros((4 * N, N))
    for k in range(1, N + 1):
        for j in range(k):
            Gam[4 * (k - 1) : 4 * k, j] = (powers[k - 1 - j] @ B)[:, 0]
    Qb = sla.block_diag(*([Q] * (N - 1) + [P]))
    H = 2.0 * (Gam.T @ Qb @ Gam + np.kron(np.eye(N), R))
    F = 2.0 * Gam.T @ Qb @ Phi
    return 0.5 * (H + H.T), F, Phi[2::4], Gam[2::4]


def mpc_instance(rng: np.random.Generator):
    """A forward-subsystem QP near the example weights, feasible, box and tilt rows."""
    w = {k: v + rng.uniform(-1.0, 1.0) for k, v in EXAMPLE.items()}
    H, F, Phi_th, G_th = forward_qp(w)
    N = H.shape[0]
    while True:
        x0 = rng.normal(size=4) * np.array([2.0, 2.0, 0.2, 2.0])
        umax, tilt, theta_ff = rng.uniform(2.0, 20.0), rng.uniform(0.3, 0.8), rng.uniform(-0.3, 0.3)
        c = Phi_th @ x0
        A = np.vstack([np.eye(N), G_th])
        lo = np.r_[-umax * np.ones(N), -tilt - theta_ff - c]
        hi = np.r_[umax * np.ones(N), tilt - theta_ff - c]
        ref = reference(H, F @ x0, A, lo, hi)
        if ref is not None:
            return H, F @ x0, A, lo, hi, ref


def spd_instance(rng: np.random.Generator):
    """Random SPD H (n in 10..40, condition <= ~1e3), box and n / 2 general rows."""
    n = int(rng.integers(10, 41))
    Qm, _ = np.linalg.qr(rng.normal(size=(n, n)))
    H = Qm @ np.diag(np.logspace(0, rng.uniform(1, 3), n)) @ Qm.T
    H = 0.5 * (H + H.T)
    f = rng.normal(size=n) * 10.0
    Gm = rng.normal(size=(n // 2, n))
    A = np.vstack([np.eye(n), Gm])
    lo = np.r_[-rng.uniform(0.1, 1.0, n), -rng.uniform(0.1, 2.0, n // 2)]
    hi = np.r_[rng.uniform(0.1, 1.0, n), rng.uniform(0.1, 2.0, n // 2)]
    lo[rng.random(lo.size) < 0.2] = -np.inf  # some rows one-sided
    hi[rng.random(hi.size) < 0.2] = np.inf
    return H, f, A, lo, hi, reference(H, f, A, lo, hi)


def reference(H, f, A, lo, hi):
    """OSQP's solution to 1e-12 (polished), None for an infeasible instance."""
    m = osqp.OSQP()
    m.setup(
        sp.csc_matrix(np.triu(H)), f, sp.csc_matrix(A), lo, hi,
        eps_abs=1e-12, eps_rel=1e-12, max_iter=200000, polishing=True, verbose=False,
    )  # fmt: skip
    r = m.solve(raise_error=False)
    return r.x if r.info.status == "solved" else None


def objective(H, f, u):
    return 0.5 * u @ H @ u + f @ u


def violation(A, lo, hi, u):
    Au = A @ u
    return float(max(0.0, np.max(Au - hi), np.max(lo - Au)))


def errors(instance, iterations):
    """Constraint violation relative to 1 + the largest finite side, objective gap relative to
    1 + |J*|, and the largest solution error relative to 1 + |u*|."""
    H, f, A, lo, hi, ref = instance
    u, y = _core.qp_solve(H, f, A, lo, hi, iterations, RHO, SIGMA, ALPHA)
    assert u.shape == (H.shape[0],) and y.shape == (A.shape[0],)
    J, Jref = objective(H, f, u), objective(H, f, ref)
    sides = np.r_[lo, hi]
    scale = 1.0 + np.max(np.abs(sides[np.isfinite(sides)]))
    return (
        violation(A, lo, hi, u) / scale,
        abs(J - Jref) / (1.0 + abs(Jref)),
        np.max(np.abs(u - ref)) / (1.0 + np.max(np.abs(ref))),
    )


def active(A, lo, hi, u, tol=1e-7):
    Au = A @ u
    return int(np.sum((Au - lo < tol) | (hi - Au < tol)))


@pytest.fixture(scope="module")
def instances():
    rng = np.random.default_rng(20240611)
    return {
        "mpc": [mpc_instance(rng) for _ in range(100)],
        "spd": [spd_instance(rng) for _ in range(60)],
    }


def test_the_instances_have_active_and_inactive_constraints(instances):
    for kind, cases in instances.items():
        n_active = [active(A, lo, hi, ref) for _, _, A, lo, hi, ref in cases]
        assert any(k > 0 for k in n_active), kind
        if kind == "mpc":  # some with none: the unconstrained check's exact case
            assert any(k == 0 for k in n_active)
        assert all(k < A.shape[0] for k, (_, _, A, *_) in zip(n_active, cases))


def test_defaults_are_the_documented_settings(instances):
    H, f, A, lo, hi, _ = instances["spd"][0]
    u, y = _core.qp_solve(H, f, A, lo, hi)
    u2, y2 = _core.qp_solve(H, f, A, lo, hi, ITERATIONS, RHO, SIGMA, ALPHA)
    assert np.array_equal(u, u2) and np.array_equal(y, y2)


# Measured at 50 cold-started iterations (docs/model.md, "mpc"): the mpc's instances reach a
# violation <= 2e-4 and an objective gap <= 8e-4 (95 % of them <= 3e-5 and 1e-4); the random
# SPD ones, harder (up to 40 variables, condition 1e3, a third of the rows active), <= 1.5e-2
# and 1.4e-2 (median 2e-5 and 6e-6). The bounds below leave a factor of about 2.
@pytest.mark.parametrize(
    ("kind", "viol_max", "viol_p95", "gap_max", "gap_p95"),
    [("mpc", 5e-4, 1e-4, 2e-3, 3e-4), ("spd", 3e-2, 1.5e-2, 3e-2, 6e-3)],
)
def test_accuracy_at_the_documented_iteration_count(
    instances, kind, viol_max, viol_p95, gap_max, gap_p95
):
    e = np.array([errors(c, ITERATIONS) for c in instances[kind]])
    viol, gap = e[:, 0], e[:, 1]
    assert viol.max() <= viol_max and np.percentile(viol, 95) <= viol_p95
    assert gap.max() <= gap_max and np.percentile(gap, 95) <= gap_p95


@pytest.mark.parametrize("kind", ["mpc", "spd"])
def test_converges_to_osqps_solution_with_many_iterations(instances, kind):
    for c in instances[kind]:
        viol, gap, err = errors(c, 2000)
        assert err <= 1e-6 and viol <= 1e-8 and gap <= 1e-8


def test_unconstrained_instance_is_exact_and_duals_match_osqp(instances):
    H, F, _, _ = forward_qp(EXAMPLE)
    f = F @ np.array([0.1, -0.2, 0.01, 0.1])
    n = H.shape[0]
    A = np.eye(n)
    u, y = _core.qp_solve(H, f, A, -np.full(n, 1e3), np.full(n, 1e3))
    np.testing.assert_allclose(u, -np.linalg.solve(H, f), rtol=1e-12, atol=1e-14)
    assert np.all(y == 0.0)
    # An active instance: the duals as OSQP's (sign included), converged.
    H, f, A, lo, hi, ref = next(c for c in instances["mpc"] if active(*c[2:5], c[5]) > 0)
    m = osqp.OSQP()
    m.setup(
        sp.csc_matrix(np.triu(H)), f, sp.csc_matrix(A), lo, hi,
        eps_abs=1e-12, eps_rel=1e-12, max_iter=200000, polishing=True, verbose=False,
    )  # fmt: skip
    r = m.solve(raise_error=False)
    _, y = _core.qp_solve(H, f, A, lo, hi, 5000, RHO, SIGMA, ALPHA)
    np.testing.assert_allclose(y, r.y, atol=1e-6 * (1.0 + np.max(np.abs(r.y))))


def test_bad_problems_raise():
    I3 = np.eye(3)
    z = np.zeros(3)
    with pytest.raises(ValueError, match="positive definite"):
        _core.qp_solve(-I3, z, I3, z - 1, z + 1)
    with pytest.raises(ValueError, match="f"):
        _core.qp_solve(I3, np.zeros(2), I3, z - 1, z + 1)
    with pytest.raises(ValueError, match="alpha"):
        _core.qp_solve(I3, z, I3, z - 1, z + 1, 50, 0.4, 1e-6, 2.5)

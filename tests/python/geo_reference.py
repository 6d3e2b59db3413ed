"""An independent NumPy transcription of the geometric SE(3) law of docs/model.md
(Lee, Leok and McClamroch 2010) flying the plant of SPEC.md, for checking the engine.

Written from the law's text, not from the C++: plain numpy, one control step at a time,
the plant integrated by textbook RK4 with the input held over the step.
"""

from __future__ import annotations

import numpy as np
from plant_reference import JR, JXX, JYY, JZZ, KM, KT, G, L, M, rhs

J = np.diag([JXX, JYY, JZZ])
TILT_LIMIT = np.pi / 4
THRUST_FLOOR = 0.981


def euler_matrix(phi: float, theta: float, psi: float) -> np.ndarray:
    """R = Rz(psi) Ry(theta) Rx(phi)."""
    cf, sf, ct, st, cp, sp = (
        np.cos(phi),
        np.sin(phi),
        np.cos(theta),
        np.sin(theta),
        np.cos(psi),
        np.sin(psi),
    )
    rz = np.array([[cp, -sp, 0.0], [sp, cp, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[ct, 0.0, st], [0.0, 1.0, 0.0], [-st, 0.0, ct]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cf, -sf], [0.0, sf, cf]])
    return rz @ ry @ rx


def hat(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def vee(m: np.ndarray) -> np.ndarray:
    return np.array([m[2, 1], m[0, 2], m[1, 0]])


class Differentiator:
    """N s / (s + N) by Tustin, started at rest on its first sample."""

    def __init__(self, corner: float, dt: float) -> None:
        self.c1 = 2.0 * corner / (2.0 + corner * dt)
        self.c2 = (2.0 - corner * dt) / (2.0 + corner * dt)
        self.u = None
        self.y = 0.0

    def __call__(self, u: float) -> float:
        if self.u is not None:
            self.y = self.c1 * (u - self.u) + self.c2 * self.y
        self.u = u
        return self.y


def spiral(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    w = 0.25 * np.pi
    pos = np.array([5 * np.cos(w * t), 5 * np.sin(w * t), t])
    vel = np.array([-5 * w * np.sin(w * t), 5 * w * np.cos(w * t), 1.0])
    acc = np.array([-5 * w * w * np.cos(w * t), -5 * w * w * np.sin(w * t), 0.0])
    return pos, vel, acc


def rotor_wr(U: np.ndarray) -> float:
    mix = np.array(
        [
            [KT, KT, KT, KT],
            [0.0, -L * KT, 0.0, L * KT],
            [-L * KT, 0.0, L * KT, 0.0],
            [-KM, KM, -KM, KM],
        ]
    )
    w = np.sqrt(np.clip(np.linalg.solve(mix, U), 0.0, None))
    return -w[0] + w[1] - w[2] + w[3]


class GeometricLaw:
    """The per-run state and one step of the law, gains in the engine's order:
    x.kx, x.kv, y.kx, y.kv, z.kx, z.kv, (kR, kOmega, N) for phi and theta, (kR, kOmega) for psi."""

    def __init__(self, gains: np.ndarray, dt: float) -> None:
        g = np.asarray(gains, dtype=float)
        self.kx = g[[0, 2, 4]]
        self.kv = g[[1, 3, 5]]
        self.kR = g[[6, 9, 12]]
        self.kW = g[[7, 10, 13]]
        corners = g[[8, 11]]
        self.d1 = [Differentiator(n, dt) for n in corners]
        self.d2 = [Differentiator(n, dt) for n in corners]

    def step(self, s, pos_d, vel_d, acc_d, psi_d, wr_prev, dpsi_d=0.0, ddpsi_d=0.0):
        a = -self.kx * (s[0:3] - pos_d) - self.kv * (s[6:9] - vel_d) + np.array([0, 0, G]) + acc_d
        a[2] = max(a[2], THRUST_FLOOR)
        horizontal = np.hypot(a[0], a[1])
        if np.arctan2(horizontal, a[2]) > TILT_LIMIT:
            a[:2] *= a[2] * np.tan(TILT_LIMIT) / horizontal
        R = euler_matrix(s[3], s[4], s[5])
        u1 = M * a @ R[:, 2]

        b3 = a / np.linalg.norm(a)
        # The attitude with yaw psi_d whose thrust axis is b3: Rz(-psi_d) b3 = Ry Rx e3.
        h = euler_matrix(0.0, 0.0, -psi_d) @ b3
        phi_c = np.arctan2(-h[1], np.hypot(h[0], h[2]))
        theta_c = np.arctan2(h[0], h[2])
        Rd = euler_matrix(phi_c, theta_c, psi_d)
        eta = np.array([phi_c, theta_c, psi_d])
        w_d = np.array([self.d1[0](phi_c), self.d1[1](theta_c), dpsi_d])
        dw_d = np.array([self.d2[0](w_d[0]), self.d2[1](w_d[1]), ddpsi_d])

        w = s[9:12]
        e_R = 0.5 * vee(Rd.T @ R - R.T @ Rd)
        e_W = w - R.T @ Rd @ w_d
        M_ = J @ (-self.kR * e_R - self.kW * e_W - hat(w) @ R.T @ Rd @ w_d + R.T @ Rd @ dw_d)
        M_ += np.cross(w, J @ w)
        M_ += np.array([JR * wr_prev * s[10], -JR * wr_prev * s[9], 0.0])
        return np.array([u1, *M_]), eta


def rk4(s: np.ndarray, U: np.ndarray, wr: float, dt: float) -> np.ndarray:
    """Textbook RK4 over one step with U and Wr held (nominal mass, no disturbance)."""
    zero = np.zeros(3)
    k1 = rhs(s, U, wr, M, zero)
    k2 = rhs(s + 0.5 * dt * k1, U, wr, M, zero)
    k3 = rhs(s + 0.5 * dt * k2, U, wr, M, zero)
    k4 = rhs(s + dt * k3, U, wr, M, zero)
    return s + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


def fly(gains, duration: float = 2.0, dt: float = 1e-3):
    """Nominal spiral from s0 = [5, 0, ..., 0]: (states n x 12, inputs n x 4, itse)."""
    law = GeometricLaw(gains, dt)
    s = np.zeros(12)
    s[0] = 5.0
    wr_prev = 0.0
    itse = 0.0
    states, inputs = [], []
    for k in range(int(round(duration / dt))):
        t = k * dt
        pos_d, vel_d, acc_d = spiral(t)
        U, eta = law.step(s, pos_d, vel_d, acc_d, 0.0, wr_prev)
        e = np.concatenate([pos_d - s[0:3], eta - s[3:6]])
        itse += t * float(e @ e) * dt
        states.append(s.copy())
        inputs.append(U)
        wr = rotor_wr(U)
        wr_prev = wr
        s = rk4(s, U, wr, dt)
    return np.array(states), np.array(inputs), itse

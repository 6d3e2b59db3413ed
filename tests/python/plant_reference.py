"""An independent numpy transcription of SPEC.md's plant and mixing, for solve_ivp."""

from __future__ import annotations

import numpy as np

M, G = 5.2, 9.81
JXX, JYY, JZZ = 3.8e-3, 3.8e-3, 7.1e-3
L, JR, KT, KM = 0.32, 6e-5, 3.13e-5, 7.5e-7


MIX = np.array(
    [
        [KT, KT, KT, KT],
        [0.0, -L * KT, 0.0, L * KT],
        [-L * KT, 0.0, L * KT, 0.0],
        [-KM, KM, -KM, KM],
    ]
)


def speeds_squared(U: np.ndarray) -> np.ndarray:
    """w_i^2 (for one U or each row of U) from the + mixing, solved as a linear system."""
    return np.linalg.solve(MIX, np.asarray(U, dtype=float).T).T


def rotor_wr(U: np.ndarray) -> float:
    """Wr = -w1 + w2 - w3 + w4 from the + mixing, negative w_i^2 clipped to 0."""
    w = np.sqrt(np.clip(speeds_squared(U), 0.0, None))
    return -w[0] + w[1] - w[2] + w[3]


def rhs(s: np.ndarray, U: np.ndarray, wr: float, mass: float, dist: np.ndarray) -> np.ndarray:
    x, y, z, ph, th, ps, dx, dy, dz, dph, dth, dps = s
    a = U[0] / mass
    return np.array(
        [
            dx,
            dy,
            dz,
            dph,
            dth,
            dps,
            (np.sin(ps) * np.sin(ph) + np.cos(ps) * np.sin(th) * np.cos(ph)) * a + dist[0],
            (np.sin(ps) * np.sin(th) * np.cos(ph) - np.cos(ps) * np.sin(ph)) * a + dist[1],
            -G + np.cos(th) * np.cos(ph) * a + dist[2],
            ((JYY - JZZ) * dth * dps - JR * wr * dth + U[1]) / JXX,
            ((JZZ - JXX) * dph * dps + JR * wr * dph + U[2]) / JYY,
            ((JXX - JYY) * dph * dth + U[3]) / JZZ,
        ]
    )

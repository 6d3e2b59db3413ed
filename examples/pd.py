"""A PD law written in Python, flown by quadbench's C++ simulator.

Position PD -> virtual accelerations ux, uy, uz -> the commanded attitude of Eq. 10
and the thrust of Eq. 12 -> attitude PD torques. Twelve gains, a stiffness kp and a
damping kd per axis. It returns the commanded attitude too, so the ITSE's attitude
terms measure the inner loop against it. Run it:

    python examples/pd.py          # the nominal spiral with its defaults

or from Python, by class or by key:

    pyquad.simulate("examples/pd.py:PD", pyquad.example_gains("examples/pd.py:PD"))
"""

from __future__ import annotations

import math

M, G = 5.2, 9.81  # nominal mass (kg), gravity (m/s^2): Table 1
JXX, JYY, JZZ = 3.8e-3, 3.8e-3, 7.1e-3  # kg m^2
TILT_LIMIT = math.pi / 4  # rad, as the engine's outer loop
THRUST_FLOOR = 0.981  # m/s^2, uz + g is floored here


class PD:
    name = "pd"
    params = [
        *[(f"{a}.{s}", 0.0, 100.0) for a in ("x", "y", "z") for s in ("kp", "kd")],
        *[
            (f"{a}.{s}", 0.0, hi)
            for a in ("phi", "theta", "psi")
            for s, hi in (("kp", 1e4), ("kd", 200.0))
        ],
    ]
    # Position: wn = 4 rad/s; attitude: wn = 20 rad/s; both critically damped.
    defaults = [16.0, 8.0] * 3 + [400.0, 40.0] * 3

    def __init__(self, gains):
        g = [float(v) for v in gains]
        self.kp_pos, self.kd_pos = g[0:6:2], g[1:6:2]
        self.kp_att, self.kd_att = g[6::2], g[7::2]

    def update(self, t, state, reference):
        x, y, z, phi, theta, psi, dx, dy, dz, dphi, dtheta, dpsi = state.tolist()
        (xd, yd, zd, psi_d), (vxd, vyd, vzd, _), (axd, ayd, azd, _) = reference.tolist()
        kp, kd = self.kp_pos, self.kd_pos
        # Position PD with the reference acceleration fed forward (Eq. 2).
        ux = axd + kp[0] * (xd - x) + kd[0] * (vxd - dx)
        uy = ayd + kp[1] * (yd - y) + kd[1] * (vyd - dy)
        uz = azd + kp[2] * (zd - z) + kd[2] * (vzd - dz)
        # Commanded attitude (Eq. 10 and the singularity-free Eq. 8/9), tilt-limited.
        lift = max(uz + G, THRUST_FLOOR)
        a, b = ux / lift, uy / lift
        sp, cp = math.sin(psi_d), math.cos(psi_d)
        theta_d = math.atan(a * cp + b * sp)
        phi_d = math.atan(math.cos(theta_d) * (a * sp - b * cp))
        theta_d = min(max(theta_d, -TILT_LIMIT), TILT_LIMIT)
        phi_d = min(max(phi_d, -TILT_LIMIT), TILT_LIMIT)
        # Thrust (Eq. 12) with the measured attitude; attitude PD torques.
        u1 = lift * M / (math.cos(phi) * math.cos(theta))
        kp, kd = self.kp_att, self.kd_att
        u2 = JXX * (kp[0] * (phi_d - phi) - kd[0] * dphi)
        u3 = JYY * (kp[1] * (theta_d - theta) - kd[1] * dtheta)
        u4 = JZZ * (kp[2] * (psi_d - psi) - kd[2] * dpsi)
        return u1, u2, u3, u4, phi_d, theta_d


if __name__ == "__main__":
    import pyquad

    res = pyquad.simulate(PD, pyquad.example_gains(PD))
    print(res)

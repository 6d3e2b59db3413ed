"""examples/pd.py's PD law in the compiled form: flown as native code compiled with Numba.

The same gains, parameter spec, defaults and arithmetic as examples/pd.py, written as a
plain function over float64 arrays (docs/extending.md, "Compiled laws"): the engine
compiles it once per process and calls it with no GIL and no Python frame per step.
Needs numba (pip install 'quadbench[jit]'). Run it:

    python examples/pd_jit.py          # the nominal spiral with its defaults

or from Python, by class or by key:

    pyquad.simulate("examples/pd_jit.py:PD", pyquad.example_gains("examples/pd_jit.py:PD"))
"""

from __future__ import annotations

import math

M, G = 5.2, 9.81  # nominal mass (kg), gravity (m/s^2): Table 1
JXX, JYY, JZZ = 3.8e-3, 3.8e-3, 7.1e-3  # kg m^2
TILT_LIMIT = math.pi / 4  # rad, as the engine's outer loop
THRUST_FLOOR = 0.981  # m/s^2, uz + g is floored here


class PD:
    name = "pd_jit"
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
    compiled = True  # fly step as native code
    outputs = 6  # U1..U4, phi_d, theta_d
    memory_size = 0  # a PD keeps nothing between steps

    @staticmethod
    def step(t, state, reference, gains, memory, out):
        x, y, z, phi, theta, psi = state[0], state[1], state[2], state[3], state[4], state[5]
        dx, dy, dz = state[6], state[7], state[8]
        dphi, dtheta, dpsi = state[9], state[10], state[11]
        xd, yd, zd, psi_d = reference[0, 0], reference[0, 1], reference[0, 2], reference[0, 3]
        vxd, vyd, vzd = reference[1, 0], reference[1, 1], reference[1, 2]
        axd, ayd, azd = reference[2, 0], reference[2, 1], reference[2, 2]
        # Position PD with the reference acceleration fed forward (Eq. 2).
        ux = axd + gains[0] * (xd - x) + gains[1] * (vxd - dx)
        uy = ayd + gains[2] * (yd - y) + gains[3] * (vyd - dy)
        uz = azd + gains[4] * (zd - z) + gains[5] * (vzd - dz)
        # Commanded attitude (Eq. 10 and the singularity-free Eq. 8/9), tilt-limited.
        lift = max(uz + G, THRUST_FLOOR)
        a, b = ux / lift, uy / lift
        sp, cp = math.sin(psi_d), math.cos(psi_d)
        theta_d = math.atan(a * cp + b * sp)
        phi_d = math.atan(math.cos(theta_d) * (a * sp - b * cp))
        theta_d = min(max(theta_d, -TILT_LIMIT), TILT_LIMIT)
        phi_d = min(max(phi_d, -TILT_LIMIT), TILT_LIMIT)
        # Thrust (Eq. 12) with the measured attitude; attitude PD torques.
        out[0] = lift * M / (math.cos(phi) * math.cos(theta))
        out[1] = JXX * (gains[6] * (phi_d - phi) - gains[7] * dphi)
        out[2] = JYY * (gains[8] * (theta_d - theta) - gains[9] * dtheta)
        out[3] = JZZ * (gains[10] * (psi_d - psi) - gains[11] * dpsi)
        out[4] = phi_d
        out[5] = theta_d


if __name__ == "__main__":
    import pyquad

    res = pyquad.simulate(PD, pyquad.example_gains(PD))
    print(res)

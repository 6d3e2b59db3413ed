"""The paper's backstepping law (bsc, Eq. 31/33) in the compiled form, flown with Numba.

The built-in bsc's loop (cpp/control/axis_loop.hpp) written as one compiled step: per axis
the error e, its filtered derivative de (Eq. 13's N s / (s + N), Tustin), and the law
e2 = de + a1 e, u = e + dd_ref + a1 de + a2 e2; the position laws' u give the commanded
attitude (Eq. 10, tilt-limited), whose second derivative is the same filter applied twice;
the attitude laws' u, times the inertia, minus the plant's coupling, give the torques. The
same 18 gains and bounds as bsc. It differs from the built-in law in three ways, each
because a compiled step sees only (t, state, reference, gains):

- no gyroscopic term (Jr Wr): the step is not given the rotors' speed (Jr is 1e-4 of Jxx);
- the step dt is read from t (t minus the previous step's t), not from the scenario;
- the filter corner N is in rad/s (the built-in law scales it by a scenario's corner_scale).

Its ITSE is the built-in bsc's to a few parts in a million on the paper's spiral (tested).
It is the benchmark's same-law comparison of a compiled law against lane code
(docs/performance.md). Needs numba (pip install 'quadbench[jit]'). Run it:

    python examples/bsc_jit.py          # the nominal spiral with its defaults
"""

from __future__ import annotations

import math

M, G = 5.2, 9.81  # nominal mass (kg), gravity (m/s^2): Table 1
JXX, JYY, JZZ = 3.8e-3, 3.8e-3, 7.1e-3  # kg m^2
TILT_LIMIT = math.pi / 4  # rad, as the engine's outer loop
THRUST_FLOOR = 0.981  # m/s^2, uz + g is floored here

# Memory layout (doubles): each filter's (u_prev, y), the previous t and a started flag.
# Filters 0-5 are the axes' errors', 6-9 the commanded attitude's (PHI_1 ... THETA_2).
FILT, T_PREV, STARTED = 0, 20, 21
PHI_1, PHI_2, THETA_1, THETA_2 = 6, 7, 8, 9


class BSC:
    name = "bsc_jit"
    params = [
        (f"{a}.{s}", lo, 100.0)
        for a in ("x", "y", "z", "phi", "theta", "psi")
        for s, lo in (("a1", 0.0), ("a2", 0.0), ("N", 10.0))
    ]
    defaults = [3.0, 3.0, 100.0] * 3 + [30.0, 30.0, 100.0] * 3  # bsc's example gains
    compiled = True
    outputs = 6  # U1..U4, phi_d, theta_d
    memory_size = 22

    @staticmethod
    def step(t, state, reference, gains, memory, out):
        started = memory[STARTED] != 0.0
        dt = t - memory[T_PREV]

        def filtered(i, corner, u):
            # Eq. 13 by Tustin: y = c1 (u - u_prev) + c2 y, at rest on the first sample.
            j = FILT + 2 * i
            y = 0.0
            if started:
                nd = corner * dt
                y = (
                    2.0 * corner / (2.0 + nd) * (u - memory[j])
                    + (2.0 - nd) / (2.0 + nd) * (memory[j + 1])
                )
            memory[j] = u
            memory[j + 1] = y
            return y

        def law(a, e, dd_ref):
            # Eq. 31/33 on the filtered derivative (bsc keeps no integral).
            de = filtered(a, gains[3 * a + 2], e)
            a1, a2 = gains[3 * a], gains[3 * a + 1]
            return e + dd_ref + a1 * de + a2 * (de + a1 * e)

        ux = law(0, reference[0, 0] - state[0], reference[2, 0])
        uy = law(1, reference[0, 1] - state[1], reference[2, 1])
        uz = law(2, reference[0, 2] - state[2], reference[2, 2])
        # Commanded attitude (Eq. 10 and the singularity-free Eq. 8/9), tilt-limited.
        psi_d = reference[0, 3]
        lift = max(uz + G, THRUST_FLOOR)
        a, b = ux / lift, uy / lift
        sp = 0.0 if psi_d == 0.0 else math.sin(psi_d)
        cp = 1.0 if psi_d == 0.0 else math.cos(psi_d)
        tan_theta = a * cp + b * sp
        theta_d = min(max(math.atan(tan_theta), -TILT_LIMIT), TILT_LIMIT)
        phi_d = math.atan((a * sp - b * cp) / math.sqrt(1.0 + tan_theta * tan_theta))
        phi_d = min(max(phi_d, -TILT_LIMIT), TILT_LIMIT)
        # Its second derivatives: the attitude axis' filter applied twice.
        phi_dd = filtered(PHI_2, gains[11], filtered(PHI_1, gains[11], phi_d))
        theta_dd = filtered(THETA_2, gains[14], filtered(THETA_1, gains[14], theta_d))
        v_phi = law(3, phi_d - state[3], phi_dd)
        v_theta = law(4, theta_d - state[4], theta_dd)
        v_psi = law(5, psi_d - state[5], reference[2, 3])
        memory[STARTED] = 1.0
        memory[T_PREV] = t
        dphi, dtheta, dpsi = state[9], state[10], state[11]
        out[0] = lift * M / (math.cos(state[3]) * math.cos(state[4]))  # Eq. 12
        out[1] = JXX * v_phi - (JYY - JZZ) * dtheta * dpsi
        out[2] = JYY * v_theta - (JZZ - JXX) * dphi * dpsi
        out[3] = JZZ * v_psi - (JXX - JYY) * dphi * dtheta
        out[4] = phi_d
        out[5] = theta_d


if __name__ == "__main__":
    import pyquad

    print(pyquad.simulate(BSC, pyquad.example_gains(BSC)))

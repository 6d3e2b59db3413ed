"""Small compiled laws for the tests (pyquad.jit): one with memory written both ways, and
each way a compiled law can fail."""

from __future__ import annotations

import math

import numpy as np

M, G = 5.2, 9.81
PARAMS = [("z.kp", 0.0, 50.0), ("z.kd", 0.0, 50.0), ("z.ki", 0.0, 10.0), ("phi.kp", 0.0, 1e4)]
DEFAULTS = [4.0, 4.0, 1.0, 400.0]
DT = 0.001


def _pid_step(t, state, reference, gains, memory, out):
    """Altitude PID (its integral in memory[0], steps counted in memory[1]), level attitude."""
    ez = reference[0, 2] - state[2]
    memory[0] += ez * DT
    memory[1] += 1.0
    uz = reference[2, 2] + gains[0] * ez + gains[1] * (reference[1, 2] - state[8])
    uz += gains[2] * memory[0]
    out[0] = M * (uz + G) / (math.cos(state[3]) * math.cos(state[4]))
    out[1] = 3.8e-3 * (gains[3] * -state[3] - 40.0 * state[9])
    out[2] = 3.8e-3 * (gains[3] * -state[4] - 40.0 * state[10])
    out[3] = 7.1e-3 * (gains[3] * (reference[0, 3] - state[5]) - 40.0 * state[11])


class HoverPID:
    """Compiled, with memory: the integral must start from zero at every run."""

    name = "hover_pid_jit"
    params = PARAMS
    defaults = DEFAULTS
    compiled = True
    memory_size = 2
    step = staticmethod(_pid_step)


class HoverPIDInterpreted:
    """The same law as an interpreted one (update)."""

    name = "hover_pid"
    params = PARAMS
    defaults = DEFAULTS

    def __init__(self, gains):
        self.gains = np.array(gains, dtype=float)
        self.memory = np.zeros(2)

    def update(self, t, state, reference):
        out = np.full(6, np.nan)
        _pid_step(t, state, reference, self.gains, self.memory, out)
        return out[:4]


class NanAfter:
    """Flies HoverPID, then writes U1 = NaN from t = 0.5 s."""

    name = "nan_jit"
    params = PARAMS
    defaults = DEFAULTS
    compiled = True
    memory_size = 2

    @staticmethod
    def step(t, state, reference, gains, memory, out):
        _pid_jitted(t, state, reference, gains, memory, out)
        if t >= 0.5:
            out[0] = np.nan


class InfTorque:
    name = "inf_jit"
    params = PARAMS
    defaults = DEFAULTS
    compiled = True
    memory_size = 2

    @staticmethod
    def step(t, state, reference, gains, memory, out):
        _pid_jitted(t, state, reference, gains, memory, out)
        if t >= 0.25:
            out[2] = math.inf


class Unwritten:
    """Declares 6 outputs, writes 4: phi_d stays NaN."""

    name = "unwritten_jit"
    params = PARAMS
    defaults = DEFAULTS
    compiled = True
    memory_size = 2
    outputs = 6
    step = staticmethod(_pid_step)


class Raises:
    name = "raises_jit"
    params = PARAMS
    defaults = DEFAULTS
    compiled = True
    memory_size = 2

    @staticmethod
    def step(t, state, reference, gains, memory, out):
        _pid_jitted(t, state, reference, gains, memory, out)
        if t >= 0.1:
            raise ValueError("too late")


class Uncompilable:
    """Numba cannot type a dict of strings to a float operation."""

    name = "uncompilable_jit"
    params = PARAMS
    defaults = DEFAULTS
    compiled = True

    @staticmethod
    def step(t, state, reference, gains, memory, out):
        table = {"U1": "thrust"}
        out[0] = table["U1"] + 1.0  # the offending line
        out[1] = out[2] = out[3] = 0.0


class Fallback(Uncompilable):
    """Uncompilable, but asks to run interpreted then (it still fails: a str + float)."""

    name = "fallback_jit"
    interpreted_fallback = True


class FallbackFlies:
    """Uses a Python object Numba cannot compile (a class instance); flies interpreted."""

    name = "fallback_flies_jit"
    params = PARAMS
    defaults = DEFAULTS
    compiled = True
    memory_size = 2
    interpreted_fallback = True

    @staticmethod
    def step(t, state, reference, gains, memory, out):
        _pid_step(t, state, reference, gains, memory, out)
        out[0] = float(_Scale().times(out[0]))


class _Scale:
    def times(self, v):
        return 1.0 * v


def _jit(fn):
    try:
        import numba
    except ImportError:  # the tests that need it are skipped
        return fn
    return numba.njit(cache=True)(fn)


_pid_jitted = _jit(_pid_step)

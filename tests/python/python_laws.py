"""Small Python laws for the tests: one that works, and each way one can fail."""

from __future__ import annotations

import math

M, G = 5.2, 9.81


class Hover:
    """Holds altitude by a z PD and levels the attitude; returns U1..U4 only."""

    name = "hover"
    params = [
        ("z.kp", 0.0, 50.0),
        ("z.kd", 0.0, 50.0),
        ("phi.kp", 0.0, 1e4),
        ("phi.kd", 0.0, 200.0),
    ]
    defaults = [4.0, 4.0, 400.0, 40.0]

    def __init__(self, gains):
        self.kp, self.kd, self.ka, self.kw = (float(v) for v in gains)

    def update(self, t, state, reference):
        s = state.tolist()
        uz = (
            reference[2, 2]
            + self.kp * (reference[0, 2] - s[2])
            + self.kd * (reference[1, 2] - s[8])
        )
        u1 = (uz + G) * M / (math.cos(s[3]) * math.cos(s[4]))
        u2 = 3.8e-3 * (-self.ka * s[3] - self.kw * s[9])
        u3 = 3.8e-3 * (-self.ka * s[4] - self.kw * s[10])
        return [u1, u2, u3, 0.0]


class RaisesLater(Hover):
    name = "raises_later"

    def update(self, t, state, reference):
        if t >= 0.1:
            raise ZeroDivisionError("division by zero in the law")
        return super().update(t, state, reference)


class Interrupted(Hover):
    name = "interrupted"

    def update(self, t, state, reference):
        raise KeyboardInterrupt


class WrongShape(Hover):
    name = "wrong_shape"

    def update(self, t, state, reference):
        return [1.0, 2.0, 3.0]


class NotNumbers(Hover):
    name = "not_numbers"

    def update(self, t, state, reference):
        return "four"


class ReturnsNaN(Hover):
    name = "returns_nan"

    def update(self, t, state, reference):
        u = super().update(t, state, reference)
        if t >= 0.05:
            u[2] = math.nan
        return u


class ReturnsInf(Hover):
    name = "returns_inf"

    def update(self, t, state, reference):
        return [*super().update(t, state, reference), math.inf, 0.0]


class InitRaises(Hover):
    name = "init_raises"

    def __init__(self, gains):
        raise RuntimeError("cannot build")


class Counter(Hover):
    """Counts its own update calls: one instance per run, one call per step."""

    name = "counter"
    instances: list = []

    def __init__(self, gains):
        super().__init__(gains)
        self.calls = 0
        self.times: list = []
        Counter.instances.append(self)

    def update(self, t, state, reference):
        self.calls += 1
        self.times.append(t)
        return super().update(t, state, reference)


class FailsForStiffGains(Hover):
    """Works for most gains; raises for a stiff z gain, as a law with a bug in one branch."""

    name = "fails_stiff"

    def update(self, t, state, reference):
        if self.kp > 45.0 and t >= 0.05:
            raise FloatingPointError("the stiff branch is broken")
        return super().update(t, state, reference)

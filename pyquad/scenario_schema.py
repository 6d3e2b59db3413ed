"""The scenario file's schema: every section and key with its default, unit and rule.

Written once, here; ``pyquad.scenarios`` validates files against it and
docs/scenarios.md is the reader's version of the same tables. Each checker refuses
(``Bad``) every value of the wrong type (a string, boolean, list or table where a number
is expected, and the reverse), every number it cannot convert to a finite double (a
400-digit integer, NaN, inf) and every number out of range; it carries its rule as
attributes (``kind``, ``lo``, ``hi``, ``lo_open``, ``hi_open``, ``n``, ``names``) so that
the tests can generate the values on and beyond each boundary.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

U64_MAX = 2**64 - 1
#: The engine's limit on duration / dt (cpp/sim/simulator.cpp).
MAX_STEPS = 10**8
#: The longest sensor delay, in steps: the engine keeps a ring of that many states.
MAX_DELAY_STEPS = 10**6


@dataclass(frozen=True)
class Key:
    """One key of a section: default (None = absent), a checker and its words for errors."""

    default: Any
    check: Callable[[Any], Any]  # returns the normalised value or raises Bad
    allowed: str
    unit: str = ""


class Bad(Exception):
    pass


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


#: A circle's rate when it gives neither omega nor speed (as before speed was a key).
CIRCLE_OMEGA = 0.5


def _tagged(check: Callable, kind: str, **rule: Any) -> Callable:
    check.kind = kind  # type: ignore[attr-defined]
    for k, v in rule.items():
        setattr(check, k, v)
    return check


def _real(
    lo: float = -math.inf, hi: float = math.inf, *, lo_open: bool = False, hi_open: bool = False
) -> Callable:
    def check(v: Any) -> float:
        if not _is_number(v):
            raise Bad
        try:
            x = float(v)  # an integer too large for a double overflows here
        except OverflowError:
            raise Bad from None
        if not math.isfinite(x) or x < lo or x > hi or (lo_open and x == lo):
            raise Bad
        if hi_open and x == hi:
            raise Bad
        return x

    return _tagged(check, "real", lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open)


def _optional(inner: Callable, word: str = "none", means: Any = None) -> Callable:
    """``inner``'s values, or the string ``word`` (read as ``means``)."""

    def check(v: Any) -> Any:
        return means if isinstance(v, str) and v == word else inner(v)

    return _tagged(check, "optional", inner=inner, word=word)


def _integer(lo: int, hi: int) -> Callable:
    def check(v: Any) -> int:
        if not isinstance(v, int) or isinstance(v, bool) or not lo <= v <= hi:
            raise Bad
        return int(v)

    return _tagged(check, "integer", lo=lo, hi=hi)


def vector(n: int, element: Callable) -> Callable:
    """A list of n values, or one value for all n."""

    def check(v: Any) -> list:
        items = [v] * n if _is_number(v) else v
        if not isinstance(items, list) or len(items) != n:
            raise Bad
        return [element(x) for x in items]

    return _tagged(check, "vector", n=n, element=element)


def _choice(*names: str) -> Callable:
    def check(v: Any) -> str:
        if not isinstance(v, str) or v not in names:
            raise Bad
        return v

    return _tagged(check, "choice", names=names)


def _tilt() -> Callable:
    """Degrees, 0 < limit < 90, and within (0, pi/2) once converted as the engine does."""
    degrees = _real(0.0, 90.0, lo_open=True, hi_open=True)

    def check(v: Any) -> float:
        x = degrees(v)
        if not 0.0 < x * math.pi / 180.0 < math.pi / 2:  # 5e-324 deg is 0 rad
            raise Bad
        return x

    return _tagged(check, "real", lo=0.0, hi=90.0, lo_open=True, hi_open=True)


def _initial_state(v: Any) -> list:
    """12 finite numbers with |phi|, |theta| < pi/2 (the engine's rule)."""
    state = vector(12, REAL)(v)
    if abs(state[3]) >= math.pi / 2 or abs(state[4]) >= math.pi / 2:
        raise Bad
    return state


def _checked_elsewhere(v: Any) -> Any:
    """A value whose structure ``pyquad.scenarios`` checks itself (steps, points, file)."""
    return v


POSITIVE = _real(0.0, lo_open=True)
NON_NEGATIVE = _real(0.0)
REAL = _real()
VEC3 = vector(3, REAL)

#: The vehicle's Table 1 values, the keys [plant] (what flies) and [model] (what the
#: controllers believe) share; the engine reads both with one read_vehicle.
VEHICLE: dict[str, Key] = {
    "mass": Key(5.2, POSITIVE, "a number > 0", "kg"),
    "Jxx": Key(3.8e-3, POSITIVE, "a number > 0", "kg m^2"),
    "Jyy": Key(3.8e-3, POSITIVE, "a number > 0", "kg m^2"),
    "Jzz": Key(7.1e-3, POSITIVE, "a number > 0", "kg m^2"),
    "arm": Key(0.32, POSITIVE, "a number > 0", "m"),
    "kt": Key(3.13e-5, POSITIVE, "a number > 0", "N s^2"),
    "km": Key(7.5e-7, POSITIVE, "a number > 0", "N m s^2"),
    "Jr": Key(6e-5, NON_NEGATIVE, "a number >= 0", "kg m^2"),
}

SECTIONS: dict[str, dict[str, Key]] = {
    "run": {
        "duration": Key(20.0, _real(0.0, 3600.0, lo_open=True), "0 < duration <= 3600", "s"),
        "dt": Key(0.001, _real(0.0, 0.01, lo_open=True), "0 < dt <= 0.01", "s"),
        "seed": Key(0, _integer(0, U64_MAX), f"an integer 0 .. {U64_MAX}"),
    },
    "plant": {
        # Eq. 1 (the paper's small-angle model) or the rigid-body equations (docs/model.md)
        "model": Key("paper", _choice("paper", "rigid_body"), "paper, rigid_body"),
        **VEHICLE,
        "max_rotor_speed": Key(
            None, _optional(POSITIVE), 'a speed > 0, or "none" for no limit', "rad/s"
        ),
        "motor_time_constant": Key(0.0, _real(0.0, 1.0), "0 <= tau <= 1 (0: instant)", "s"),
        "linear_drag": Key(
            [0.0, 0.0, 0.0], vector(3, NON_NEGATIVE), "a number >= 0 or 3 of them", "N/(m/s)"
        ),
    },
    # What the controllers believe of the vehicle (their model-based terms, mixing); Table 1
    # by default, whatever the plant is.
    "model": dict(VEHICLE),
    "sensors": {
        "position_noise": Key([0.0] * 3, vector(3, NON_NEGATIVE), "std >= 0 (1 or 3)", "m"),
        "velocity_noise": Key([0.0] * 3, vector(3, NON_NEGATIVE), "std >= 0 (1 or 3)", "m/s"),
        "attitude_noise": Key([0.0] * 3, vector(3, NON_NEGATIVE), "std >= 0 (1 or 3)", "rad"),
        "rate_noise": Key([0.0] * 3, vector(3, NON_NEGATIVE), "std >= 0 (1 or 3)", "rad/s"),
        "position_bias": Key([0.0] * 3, VEC3, "a number or 3 of them", "m"),
        "velocity_bias": Key([0.0] * 3, VEC3, "a number or 3 of them", "m/s"),
        "attitude_bias": Key([0.0] * 3, VEC3, "a number or 3 of them", "rad"),
        "rate_bias": Key([0.0] * 3, VEC3, "a number or 3 of them", "rad/s"),
        "delay": Key(
            0.0,
            NON_NEGATIVE,
            "a whole number of steps dt, shorter than the run, at most 1,000,000 steps",
            "s",
        ),
        "sample_rate": Key(
            None, _optional(POSITIVE), 'a rate whose period is whole steps, or "none"', "Hz"
        ),
    },
    "readings": {
        "position_derivative": Key("filtered", _choice("filtered", "exact"), "filtered, exact"),
        "corner_unit": Key("rad/s", _choice("rad/s", "Hz"), "rad/s, Hz"),
        "tilt_limit": Key(45.0, _tilt(), "0 < limit < 90", "deg"),
        "thrust_floor": Key(0.981, POSITIVE, "a number > 0", "m/s^2"),
    },
    "initial": {
        "state": Key(
            None,
            _tagged(_initial_state, "vector", n=12, element=REAL),
            "12 finite numbers (SI, rad), |phi| and |theta| < pi/2",
        ),
    },
}

#: [sensors.position] (position and velocity: motion capture, GNSS) and [sensors.imu]
#: (attitude and its rates: the flight controller's IMU and estimator): each group's own
#: noise, bias, delay and sample rate; a key a group leaves out is [sensors]' (default None:
#: take it from there). A noise or bias key may be given in [sensors] or in its group, not
#: in both.
_GROUP_TIMING = {
    "delay": Key(None, NON_NEGATIVE, "a whole number of steps dt, shorter than the run", "s"),
    "sample_rate": Key(
        None,
        _optional(POSITIVE, "none", "none"),
        'a rate whose period is whole steps, or "none" (every step)',
        "Hz",
    ),
}
SENSOR_GROUPS: dict[str, dict[str, Key]] = {
    group: {
        **{
            k: Key(
                None,
                SECTIONS["sensors"][k].check,
                SECTIONS["sensors"][k].allowed,
                SECTIONS["sensors"][k].unit,
            )
            for k in keys
        },
        **_GROUP_TIMING,
    }  # fmt: skip
    for group, keys in (
        ("position", ("position_noise", "velocity_noise", "position_bias", "velocity_bias")),
        ("imu", ("attitude_noise", "rate_noise", "attitude_bias", "rate_bias")),
    )
}

DISTURBANCES: dict[str, dict[str, Key]] = {
    "paper": {
        "amplitude": Key(2.0, NON_NEGATIVE, "a number >= 0", "m/s^2"),
        "frequency": Key(5.0, REAL, "a finite number", "rad/s"),
        "draw": Key(
            "per-axis-step",
            _choice("per-axis-step", "shared-step", "once"),
            "per-axis-step, shared-step, once",
        ),
    },
    "force": {"force": Key(None, VEC3, "3 numbers", "N")},
    "gust": {
        # along the wind axes u, v, w (docs/scenarios.md: MIL-F-8785C's low-altitude rules)
        "intensity": Key(None, vector(3, POSITIVE), "a number > 0 or 3 of them (u, v, w)", "m/s"),
        "length_scale": Key(None, vector(3, POSITIVE), "a number > 0 or 3 of them", "m"),
        "airspeed": Key(
            "path",
            _optional(POSITIVE, "path", "path"),
            'a speed > 0, or "path" (the path\'s own airspeed)',
            "m/s",
        ),
        "min_airspeed": Key(1.0, POSITIVE, "a number > 0 (the floor of the path's)", "m/s"),
        "mean_wind": Key([0.0] * 3, VEC3, "a number or 3 of them", "m/s"),
    },
    "impulse": {
        "force": Key(None, VEC3, "3 numbers", "N"),
        "start": Key(None, NON_NEGATIVE, "a time >= 0", "s"),
        "duration": Key(None, POSITIVE, "a time > 0", "s"),
    },
}

#: Flown from rest: the reference p(s(t)) over a smootherstep time warp of this length
#: (cpp/sim/paths.hpp, RampedReference); 0, the default, is the reference as written.
RAMP = Key(0.0, _real(0.0, 3600.0), "0 <= ramp <= 3600 (0: none)", "s")

TRAJECTORIES: dict[str, dict[str, Key]] = {
    "spiral": {
        "radius": Key(5.0, POSITIVE, "a number > 0", "m"),
        "omega": Key(0.25 * math.pi, REAL, "a finite number", "rad/s"),
        "climb": Key(1.0, REAL, "a finite number", "m/s"),
        "ramp": RAMP,
    },
    "hover": {
        "position": Key([0.0, 0.0, 1.0], VEC3, "3 numbers", "m"),
        "yaw": Key(0.0, REAL, "a finite number", "rad"),
    },
    "step": {
        "start": Key([0.0, 0.0, 0.0], VEC3, "3 numbers", "m"),
        "steps": Key(None, _checked_elsewhere, "a list of {t, position, yaw} tables"),
    },
    "circle": {
        "radius": Key(2.0, POSITIVE, "a number > 0", "m"),
        # exactly one of omega and speed (circle_rate): omega = speed / radius
        "omega": Key(
            None, REAL, f"a finite number (or give speed; neither: {CIRCLE_OMEGA})", "rad/s"
        ),
        "speed": Key(None, POSITIVE, "a number > 0 (or give omega)", "m/s"),
        "height": Key(1.0, REAL, "a finite number", "m"),
        "ramp": RAMP,
    },
    "lemniscate": {
        "size": Key(3.0, POSITIVE, "a number > 0", "m"),
        "omega": Key(0.4, REAL, "a finite number", "rad/s"),
        "height": Key(1.0, REAL, "a finite number", "m"),
        "ramp": RAMP,
    },
    "waypoints": {
        "points": Key(None, _checked_elsewhere, "a list of [t, x, y, z, psi] rows"),
        "file": Key(None, _checked_elsewhere, "a CSV with columns t, x, y, z, psi"),
    },
}

#: A kind's keys of which exactly one is given (neither has a default).
ONE_OF: dict[str, tuple[str, str]] = {"circle": ("omega", "speed"), "waypoints": ("points", "file")}


def circle_rate(traj: dict[str, Any]) -> str | None:
    """A checked circle's omega from its speed (omega = speed / radius), in place; the
    error's text (naming both keys) if both or neither are given or the rate is not finite."""
    omega, speed = traj["omega"], traj["speed"]
    if omega is None and speed is None:  # neither: the circle's rate as it always was
        traj["omega"] = CIRCLE_OMEGA
        return None
    if omega is not None and speed is not None:
        return (
            "trajectory (circle) has both of trajectory.omega and trajectory.speed; allowed: "
            "at most one of them (omega in rad/s, or speed in m/s: omega = speed / radius; "
            f"neither: omega = {CIRCLE_OMEGA} rad/s)"
        )
    if speed is not None:
        rate = speed / traj["radius"]
        if not math.isfinite(rate):
            return (
                f"trajectory.speed = {speed} m/s over trajectory.radius = {traj['radius']} m is "
                "an infinite omega; allowed: speed / radius finite"
            )
        traj["omega"] = rate
    return None


def scenario_document(data: Any) -> Any:
    """Checked scenario data back into a document that validates to the same data (for a
    study's variant of a scenario): a key whose value is None (absent, or "none") is left
    out, which reads back as the same value, and so is a circle's omega where its speed is
    given (the check derives it; giving both is refused)."""
    if isinstance(data, dict):
        out = {k: scenario_document(v) for k, v in data.items() if v is not None}
        if out.get("kind") == "circle" and "speed" in out:
            out.pop("omega", None)
        return out
    if isinstance(data, list):
        return [scenario_document(v) for v in data]
    return data

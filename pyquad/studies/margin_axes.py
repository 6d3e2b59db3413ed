"""The uncertainty axes of the margins study: each one's value in the base scenario, its
search range, and the scenario with that one value changed (every other value the base's).

Axis values are in the units a reader thinks in: the plant mass as a ratio to the base
plant's, the disturbance and the sensor noise as multipliers, the input delay and the
motor time constant in ms, the rotor-speed cap in rad/s.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any

from ..engine import PARAMS
from ..scenario_schema import SENSOR_GROUPS, scenario_document
from ..scenarios import Scenario, load_scenario, validate_scenario

#: Amplitude (m/s^2) of the paper's disturbance added, times the multiplier, to a base
#: scenario that has none (the robust scenario's value).
REFERENCE_DISTURBANCE = {"kind": "paper", "amplitude": 2.0, "frequency": 5.0}
#: The scenario whose sensor noise is the reference for a base scenario without noise.
REFERENCE_NOISE_SCENARIO = "realistic"
NOISE_KEYS = ("position_noise", "velocity_noise", "attitude_noise", "rate_noise")


@dataclass(frozen=True)
class Axis:
    """One uncertainty: ``sides`` "low" (the lowest stable value) and/or "high"."""

    name: str
    label: str
    unit: str
    sides: tuple[str, ...]
    range_text: str
    first_step: float | None = None  # the first value tried up from a base of 0
    log_scale: bool = False


AXES: dict[str, Axis] = {
    a.name: a
    for a in (
        Axis("mass", "Plant mass ratio", "x base mass", ("low", "high"), "0.1..10", log_scale=True),
        Axis("disturbance", "Disturbance amplitude", "x", ("high",), "0..100", 0.25),
        Axis("delay", "Input delay", "ms", ("high",), "0..200 (whole steps)", 1.0),
        Axis("tau", "Motor time constant", "ms", ("high",), "0..500", 2.0),
        Axis("cap", "Rotor-speed cap", "rad/s", ("low",), "hover..10x hover", log_scale=True),
        Axis("noise", "Sensor-noise multiplier", "x", ("high",), "0..1000", 0.25),
    )
}


def check_axes(axes: Any) -> tuple[str, ...]:
    """The axes asked for, in the study's order; ValueError naming an unknown one."""
    names = tuple(AXES) if not axes else tuple(axes)
    for a in names:
        if a not in AXES:
            raise ValueError(f"axis: unknown axis {a!r}; allowed: {', '.join(AXES)}")
    return tuple(a for a in AXES if a in names)


def hover_speed(data: dict) -> float:
    """The plant's hover rotor speed sqrt(m g / (4 kt)), rad/s: no cap at or below it can
    hold the plant's weight, even level."""
    plant = data["plant"]
    return math.sqrt(plant["mass"] * PARAMS["g"] / (4.0 * plant["kt"]))


def _paper(data: dict) -> list[dict]:
    return [d for d in data["disturbance"] if d["kind"] == "paper" and d["amplitude"] > 0]


def _noisy(data: dict) -> bool:
    return any(v > 0 for k in NOISE_KEYS for v in data["sensors"][k])


def base_value(axis: str, data: dict) -> float:
    """The axis' value in the base scenario (``inf`` for a rotor cap of "none")."""
    if axis == "mass":
        return 1.0
    if axis == "disturbance":
        return 1.0 if _paper(data) else 0.0
    if axis == "delay":
        return max(data["sensors"][g]["delay"] for g in SENSOR_GROUPS) * 1000.0
    if axis == "tau":
        return data["plant"]["motor_time_constant"] * 1000.0
    if axis == "cap":
        cap = data["plant"]["max_rotor_speed"]
        return math.inf if cap is None else float(cap)
    return 1.0 if _noisy(data) else 0.0


def default_range(axis: str, data: dict) -> tuple[float, float]:
    """The search range of ``axis`` for this base (the cap's depends on the plant)."""
    if axis == "mass":
        return 0.1, 10.0
    if axis == "disturbance":
        return 0.0, 100.0
    if axis == "delay":
        run = data["run"]
        last = (round(run["duration"] / run["dt"]) - 1) * run["dt"] * 1000.0
        return 0.0, min(200.0, last)
    if axis == "tau":
        return 0.0, 500.0
    if axis == "cap":
        h = hover_speed(data)
        return h, 10.0 * h
    return 0.0, 1000.0


def quantum(axis: str, data: dict) -> float | None:
    """The axis' grid: whole steps for the delay (ms), none for the others."""
    return data["run"]["dt"] * 1000.0 if axis == "delay" else None


def lowest(axis: str, data: dict) -> float:
    """The smallest value above 0 the engine resolves: one step dt (ms) for the delay (whole
    steps) and for the motor time constant (the rotor lag is integrated by RK4 at dt, which
    is unstable for a lag under dt / 2.785 and inaccurate under about one step); 0 else."""
    return data["run"]["dt"] * 1000.0 if axis in ("delay", "tau") else 0.0


def parse_range(text: str) -> tuple[str, float, float]:
    """``AXIS=LO:HI`` -> (axis, lo, hi); ValueError saying what is allowed."""
    allowed = f"AXIS=LO:HI with AXIS one of {', '.join(AXES)} and numbers LO < HI"
    name, eq, rest = str(text).partition("=")
    lo_text, colon, hi_text = rest.partition(":")
    try:
        lo, hi = float(lo_text), float(hi_text)
    except ValueError:
        lo = hi = math.nan
    if not (eq and colon and math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ValueError(f"range: {text!r} is not allowed; allowed: {allowed}")
    check_axes([name.strip()])
    return name.strip(), lo, hi


def reference_noise() -> dict[str, list[float]]:
    """The sensor noise std of the reference scenario, key by key."""
    sensors = load_scenario(REFERENCE_NOISE_SCENARIO).data["sensors"]
    return {k: list(sensors[k]) for k in NOISE_KEYS}


def _set(data: dict, axis: str, value: float, base: dict) -> None:
    if axis == "mass":
        data["plant"]["mass"] = base["plant"]["mass"] * value
    elif axis == "disturbance":
        if _paper(base):
            for d in _paper(data):
                d["amplitude"] *= value
        elif value > 0:
            data["disturbance"].append(
                {**REFERENCE_DISTURBANCE, "amplitude": 2.0 * value, "draw": "per-axis-step"}
            )
    elif axis == "delay":
        _set_delay(data, value, base)
    elif axis == "tau":
        data["plant"]["motor_time_constant"] = value / 1000.0
    elif axis == "cap":
        data["plant"]["max_rotor_speed"] = None if value == math.inf else float(value)
    else:
        ref = base["sensors"] if _noisy(base) else reference_noise()
        for k in NOISE_KEYS:
            data["sensors"][k] = [value * v for v in ref[k]]


def _set_delay(data: dict, value: float, base: dict) -> None:
    """The delay axis: every sensor group's delay (the checked scenario's, which is what the
    engine flies; [sensors].delay is only their default) moved by one whole number of steps,
    so that the slowest group's is ``value`` ms; a group would go below 0 stays at 0. A base
    whose groups share one delay (every paper scenario) has them all at ``value``."""
    dt = data["run"]["dt"]
    steps = {g: round(base["sensors"][g]["delay"] / dt) for g in SENSOR_GROUPS}
    shift = round(value / 1000.0 / dt) - max(steps.values())
    for g, n in steps.items():
        data["sensors"][g]["delay"] = max(0, n + shift) * dt
    data["sensors"]["delay"] = max(0, round(base["sensors"]["delay"] / dt) + shift) * dt


def with_value(base: Scenario, axis: str, value: float) -> Scenario:
    """The base scenario with ``axis`` at ``value``, checked as a scenario file would be."""
    data = copy.deepcopy(dict(base.data))
    _set(data, axis, value, dict(base.data))
    where = f"{base.name} with {axis} = {value:g}"
    return Scenario(base.name, base.source, validate_scenario(scenario_document(data), where))


def with_run(base: Scenario, duration: float | None, dt: float | None) -> Scenario:
    """The base scenario with its own run length replaced by the given ones."""
    data = copy.deepcopy(dict(base.data))
    if duration is not None:
        data["run"]["duration"] = float(duration)
    if dt is not None:
        data["run"]["dt"] = float(dt)
    return Scenario(base.name, base.source, validate_scenario(scenario_document(data), base.name))

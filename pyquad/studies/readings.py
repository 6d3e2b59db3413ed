"""The readings of what the paper leaves open, as data: each one a named set of values
applied to both of the paper's scenarios (nominal and robust), and the scenario files
they give. ``quadbench readings`` (``readings_run.run_readings``) re-runs Tables 3 and 4,
tuning included, under each of them; docs/readings.md is the reader's version of the
table below.

A reading changes only these seven open points; everything else is the project's
default reading (SPEC): the run length, whether the disturbance 2 sin(5t) r is an
acceleration or a force on the plant's mass, when its random factor r is drawn, whether
the position axes' error derivatives are filtered or exact, the unit of the filter
corners N, the tilt limit of the outer loop, and a rotor-speed cap.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable
from dataclasses import dataclass, fields
from typing import Any

from ..metrics import HOVER_ROTOR_SPEED
from ..scenario_schema import scenario_document
from ..scenarios import PAPER, load_scenario, validate_scenario


@dataclass(frozen=True)
class Reading:
    """One reading. The defaults are the project's own reading (the baseline row)."""

    name: str
    text: str  # what the reading says, one line
    duration: float = 20.0  # s, run length of both scenarios (and of tuning)
    disturbance: str = "acceleration"  # "force": 2 sin(5t) r is in N, divided by the plant mass
    draw: str = "per-axis-step"  # when r ~ U[0, 1) is drawn: per-axis-step, shared-step, once
    position_derivative: str = "filtered"  # x, y, z error derivatives: filtered, exact
    corner_unit: str = "rad/s"  # the unit of every filter corner N: rad/s, Hz
    tilt_limit: float = 45.0  # deg, the outer loop's limit on phi_d and theta_d
    rotor_cap: float | None = None  # rotor-speed cap in hover speeds (5.2 kg); None: unlimited

    @property
    def rotor_limit(self) -> float | None:
        """The cap in rad/s (a multiple of the nominal hover speed), or None."""
        return None if self.rotor_cap is None else self.rotor_cap * HOVER_ROTOR_SPEED

    def differences(self) -> dict[str, Any]:
        """The values in which this reading departs from the project's default one."""
        base = Reading("", "")
        skip = {"name", "text"}
        return {
            f.name: getattr(self, f.name)
            for f in fields(self)
            if f.name not in skip and getattr(self, f.name) != getattr(base, f.name)
        }

    def as_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


#: Every reading, the project's default first. One open point at a time, then the
#: combinations of the mechanism docs/results.md found for the paper's IBSC verdict
#: (integral windup when the rotors are capped and the tilt limit saturates).
_DEFAULT = (
    "the project's default reading (SPEC): 20 s runs, d an acceleration, r per axis and "
    "step, filtered derivatives, N in rad/s, 45 deg tilt limit, no rotor cap"
)
_FORCE = "2 sin(5t) r is a force (N) on the plant: d / m = 0.32 sin(5t) r m/s^2 at 6.24 kg"
_EXACT = "the position error derivatives from the measured velocity, not the filter"
READINGS: tuple[Reading, ...] = (
    Reading("baseline", _DEFAULT),
    Reading("run-10s", "the run (and tuning) lasts 10 s", duration=10.0),
    Reading("run-30s", "the run (and tuning) lasts 30 s", duration=30.0),
    Reading("force", _FORCE, disturbance="force"),
    Reading("draw-shared", "one r per step, the same on x, y and z", draw="shared-step"),
    Reading("draw-once", "r drawn once per run and axis, then held", draw="once"),
    Reading("derivative-exact", _EXACT, position_derivative="exact"),
    Reading("corner-hz", "Table 2's N (10..100) in Hz: N x 2 pi rad/s", corner_unit="Hz"),
    Reading("tilt-30", "tilt limit 30 deg", tilt_limit=30.0),
    Reading("tilt-60", "tilt limit 60 deg", tilt_limit=60.0),
    Reading("rotors-2x", "rotor speeds capped at 2x hover (1277 rad/s, T/W 4)", rotor_cap=2.0),
    Reading("rotors-3x", "rotor speeds capped at 3x hover (1915 rad/s, T/W 9)", rotor_cap=3.0),
    Reading(
        "rotors-2x-tilt-30",
        "rotors capped at 2x hover and tilt limit 30 deg",
        tilt_limit=30.0,
        rotor_cap=2.0,
    ),
    Reading(
        "rotors-2x-run-30s", "rotors capped at 2x hover and 30 s runs", duration=30.0, rotor_cap=2.0
    ),
)
BASELINE = READINGS[0].name
READING_NAMES: tuple[str, ...] = tuple(r.name for r in READINGS)


def get_reading(name: str) -> Reading:
    """The reading called ``name``; ValueError naming the allowed ones otherwise."""
    for r in READINGS:
        if r.name == name:
            return r
    raise ValueError(f"reading: unknown name {name!r}; allowed: {', '.join(READING_NAMES)}")


def check_readings(names: Iterable[str] | None) -> tuple[Reading, ...]:
    """The readings asked for (all if none), in the table's order, each once."""
    if names is None:
        return READINGS
    if isinstance(names, str):
        names = (names,)
    wanted = [get_reading(n).name for n in names]
    if not wanted:
        return READINGS
    return tuple(r for r in READINGS if r.name in wanted)


def scenario_data(reading: Reading, which: str) -> dict[str, Any]:
    """The checked data of the paper's ``which`` scenario ("nominal" or "robust") read as
    ``reading`` says; ValueError for another scenario."""
    if which not in PAPER:
        raise ValueError(f"scenario: {which!r} is not allowed; allowed: {', '.join(PAPER)}")
    data = copy.deepcopy(dict(load_scenario(which).data))
    data["name"] = which if reading.name == BASELINE else f"{which}-{reading.name}"
    data["description"] = f"The paper's {which} scenario under reading {reading.name!r}"
    data["run"]["duration"] = float(reading.duration)
    data["readings"]["position_derivative"] = reading.position_derivative
    data["readings"]["corner_unit"] = reading.corner_unit
    data["readings"]["tilt_limit"] = float(reading.tilt_limit)
    data["plant"]["max_rotor_speed"] = reading.rotor_limit
    mass = data["plant"]["mass"]
    for d in data["disturbance"]:
        if d["kind"] != "paper":
            continue
        d["draw"] = reading.draw
        if reading.disturbance == "force":
            d["amplitude"] = d["amplitude"] / mass
    return validate_scenario(scenario_document(data), f"{which} under reading {reading.name}")


def scenario_toml(reading: Reading, which: str) -> str:
    """The scenario file (TOML) of the paper's ``which`` scenario read as ``reading`` says."""
    import tomli_w

    return tomli_w.dumps(scenario_document(scenario_data(reading, which)))


def same_flight(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """True when two scenarios' data fly the same runs (their names and descriptions aside)."""
    skip = ("name", "description")
    return {k: v for k, v in a.items() if k not in skip} == {
        k: v for k, v in b.items() if k not in skip
    }


def tuning_owner(reading: Reading) -> Reading:
    """The first reading of the table whose nominal scenario flies as ``reading``'s does:
    tuning (on the nominal scenario) is the same run for both, done once, in its folder."""
    mine = scenario_data(reading, "nominal")
    for r in READINGS:
        if same_flight(scenario_data(r, "nominal"), mine):
            return r
    return reading  # a reading outside the table: its own

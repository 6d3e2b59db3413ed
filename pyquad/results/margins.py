"""Result of the margins study: per controller and uncertainty axis, how far the axis can
move from the base scenario before some seed's run diverges (or misses the ITSE bound)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

#: Column heading of each (axis, side), unit included.
HEADINGS = {
    ("mass", "low"): "Mass ratio, low",
    ("mass", "high"): "Mass ratio, high",
    ("disturbance", "high"): "Disturbance (x)",
    ("delay", "high"): "Input delay (ms)",
    ("tau", "high"): "Motor tau (ms)",
    ("cap", "low"): "Rotor cap, low (rad/s)",
    ("noise", "high"): "Sensor noise (x)",
}


def _num(v: Any) -> float | None:
    """A JSON value back to a float (the strict JSON writer stores inf as "inf")."""
    return None if v is None else float(v)


@dataclass(frozen=True)
class Margin:
    """One margin: ``status`` "found" (``value`` the last value flown stable, ``unstable``
    the first unstable one next to it), "above" / "below" (the margin lies beyond
    ``value``, an end of the search range ``lo..hi``) or "base-unstable"."""

    controller: str
    axis: str
    side: str  # "low": the lowest stable value; "high": the highest
    unit: str
    base: float  # the axis' value in the base scenario (inf: a rotor cap of "none")
    status: str
    value: float | None
    unstable: float | None
    lo: float
    hi: float
    points: int  # values flown, each over every seed

    @property
    def text(self) -> str:
        """The margin as a table shows it: a number, "> limit", "< limit" or "base unstable"."""
        if self.status == "base-unstable":
            return "base unstable"
        v = _fmt(self.value)
        if self.status == "above":
            return f"> {v}"
        if self.status == "below":
            return f"< {v}"
        return v

    def as_dict(self) -> dict:
        return {
            "controller": self.controller,
            "axis": self.axis,
            "side": self.side,
            "unit": self.unit,
            "base": self.base,
            "status": self.status,
            "value": self.value,
            "unstable": self.unstable,
            "range": [self.lo, self.hi],
            "points": self.points,
            "text": self.text,
        }

    @classmethod
    def from_dict(cls, d: dict) -> Margin:
        return cls(
            d["controller"],
            d["axis"],
            d["side"],
            d["unit"],
            float(d["base"]),
            d["status"],
            _num(d["value"]),
            _num(d["unstable"]),
            float(d["range"][0]),
            float(d["range"][1]),
            int(d["points"]),
        )


def _fmt(v: float | None) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if math.isinf(v):
        return "none"
    return f"{v:.0f}" if abs(v) >= 1000 else f"{v:.3g}"


@dataclass(frozen=True)
class BasePoint:
    """A controller at the base scenario over every seed: stable, and its worst ITSE."""

    controller: str
    stable: bool
    worst_itse: float
    failed_seeds: tuple[int, ...]

    def as_dict(self) -> dict:
        return {
            "controller": self.controller,
            "stable": self.stable,
            "worst_itse": self.worst_itse,
            "failed_seeds": list(self.failed_seeds),
        }

    @classmethod
    def from_dict(cls, d: dict) -> BasePoint:
        return cls(
            d["controller"], bool(d["stable"]), float(d["worst_itse"]), tuple(d["failed_seeds"])
        )


@dataclass(frozen=True, repr=False)
class MarginResult:
    scenario: str
    duration: float
    dt: float
    seeds: tuple[int, ...]
    tolerance: float  # relative, of the margin's value
    performance: float | None  # ITSE bound as a multiple of the base's worst; None: none
    bases: tuple[BasePoint, ...]
    margins: tuple[Margin, ...]
    notes: tuple[str, ...] = ()
    provenance: dict = field(default_factory=dict)

    @property
    def controllers(self) -> tuple[str, ...]:
        return tuple(b.controller for b in self.bases)

    @property
    def columns(self) -> tuple[tuple[str, str], ...]:
        """The (axis, side) pairs present, in the study's order."""
        out: list[tuple[str, str]] = []
        for m in self.margins:
            if (m.axis, m.side) not in out:
                out.append((m.axis, m.side))
        return tuple(out)

    def margin(self, controller: str, axis: str, side: str) -> Margin:
        for m in self.margins:
            if (m.controller, m.axis, m.side) == (controller, axis, side):
                return m
        raise KeyError((controller, axis, side))

    def base(self, controller: str) -> BasePoint:
        for b in self.bases:
            if b.controller == controller:
                return b
        raise KeyError(controller)

    def as_dict(self) -> dict:
        return {
            "kind": "margins",
            "scenario": self.scenario,
            "duration": self.duration,
            "dt": self.dt,
            "seeds": list(self.seeds),
            "tolerance": self.tolerance,
            "performance": self.performance,
            "bases": [b.as_dict() for b in self.bases],
            "margins": [m.as_dict() for m in self.margins],
            "notes": list(self.notes),
            "provenance": self.provenance,
        }

    @classmethod
    def from_dict(cls, d: dict) -> MarginResult:
        return cls(
            d["scenario"],
            float(d["duration"]),
            float(d["dt"]),
            tuple(int(s) for s in d["seeds"]),
            float(d["tolerance"]),
            _num(d.get("performance")),
            tuple(BasePoint.from_dict(b) for b in d["bases"]),
            tuple(Margin.from_dict(m) for m in d["margins"]),
            tuple(d.get("notes", ())),
            d.get("provenance", {}),
        )

    def __repr__(self) -> str:
        return (
            f"MarginResult({self.scenario}, {len(self.seeds)} seeds, "
            f"{len(self.bases)} controllers, {len(self.margins)} margins)"
        )

"""Result of the map study: per controller, stability and worst ITSE over a 2-D grid of two
uncertainties (the margins' axes), every other value the base scenario's."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np


def _itse_out(v: float) -> float | None:
    return None if not math.isfinite(v) else float(v)


@dataclass(frozen=True, repr=False)
class ControllerMap:
    """One controller's map: ``stable[j, i]`` and ``itse[j, i]`` at ``y[j]``, ``x[i]``
    (``itse`` the worst over the seeds; NaN where the cell is unstable); ``runs``: the
    engine runs flown (a cell stops at its first unstable seed)."""

    controller: str
    stable: np.ndarray  # (ny, nx) bool
    itse: np.ndarray  # (ny, nx) float
    runs: int

    @property
    def stable_fraction(self) -> float:
        return float(np.mean(self.stable)) if self.stable.size else 0.0

    def as_dict(self) -> dict:
        return {
            "controller": self.controller,
            "stable": [[bool(v) for v in row] for row in self.stable],
            "itse": [[_itse_out(v) for v in row] for row in self.itse],
            "runs": self.runs,
        }

    @classmethod
    def from_dict(cls, d: dict) -> ControllerMap:
        stable = np.array(d["stable"], dtype=bool)
        itse = np.array([[math.nan if v is None else float(v) for v in r] for r in d["itse"]])
        return cls(d["controller"], stable, itse.reshape(stable.shape), int(d["runs"]))


@dataclass(frozen=True)
class MapAxis:
    """One axis of the grid: its name (a key of ``margin_axes.AXES``), label, unit, values,
    scale, the base scenario's value and the paper's operating point (None: not on it)."""

    name: str
    label: str
    unit: str
    values: tuple[float, ...]
    log: bool
    base: float
    paper: float | None

    def as_dict(self) -> dict:
        return {
            "name": self.name,
            "label": self.label,
            "unit": self.unit,
            "values": list(self.values),
            "log": self.log,
            "base": self.base,
            "paper": self.paper,
        }

    @classmethod
    def from_dict(cls, d: dict) -> MapAxis:
        paper = None if d["paper"] is None else float(d["paper"])
        values = tuple(float(v) for v in d["values"])
        return cls(
            d["name"], d["label"], d["unit"], values, bool(d["log"]), float(d["base"]), paper
        )


@dataclass(frozen=True, repr=False)
class MapResult:
    scenario: str
    duration: float
    dt: float
    seeds: tuple[int, ...]
    x: MapAxis
    y: MapAxis
    maps: tuple[ControllerMap, ...]
    notes: tuple[str, ...] = ()
    provenance: dict = field(default_factory=dict)

    @property
    def controllers(self) -> tuple[str, ...]:
        return tuple(m.controller for m in self.maps)

    def map(self, controller: str) -> ControllerMap:
        for m in self.maps:
            if m.controller == controller:
                return m
        raise KeyError(controller)

    def paper_cell(self) -> tuple[int, int] | None:
        """(j, i) of the grid cell at the paper's operating point, if it is on the grid."""
        if self.x.paper is None or self.y.paper is None:
            return None
        try:
            return self.y.values.index(self.y.paper), self.x.values.index(self.x.paper)
        except ValueError:
            return None

    def as_dict(self) -> dict[str, Any]:
        return {
            "kind": "map",
            "scenario": self.scenario,
            "duration": self.duration,
            "dt": self.dt,
            "seeds": list(self.seeds),
            "x": self.x.as_dict(),
            "y": self.y.as_dict(),
            "maps": [m.as_dict() for m in self.maps],
            "notes": list(self.notes),
            "provenance": self.provenance,
        }

    @classmethod
    def from_dict(cls, d: dict) -> MapResult:
        return cls(
            d["scenario"],
            float(d["duration"]),
            float(d["dt"]),
            tuple(int(s) for s in d["seeds"]),
            MapAxis.from_dict(d["x"]),
            MapAxis.from_dict(d["y"]),
            tuple(ControllerMap.from_dict(m) for m in d["maps"]),
            tuple(d.get("notes", ())),
            d.get("provenance", {}),
        )

    def __repr__(self) -> str:
        return (
            f"MapResult({self.scenario}, {self.x.name} x {self.y.name}, "
            f"{len(self.x.values)} x {len(self.y.values)}, {len(self.seeds)} seeds, "
            f"{len(self.maps)} controllers)"
        )

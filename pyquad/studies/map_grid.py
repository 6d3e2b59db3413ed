"""The grid of the map study: two of the margins' axes (``margin_axes.AXES``), each with a
range that contains the base scenario's value and ``points`` values (geometric on the axes
the margins draw on a log scale, mass and rotor cap; linear on the others), and the
scenario of one cell (the base with both values changed).

The paper's operating point (its robust scenario: plant mass 1.2 x the 5.2 kg the
controllers assume, the paper disturbance at 2 m/s^2) is expressed in the base's axis
units, so that the figures can mark it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..results.maps import MapAxis
from ..scenarios import Scenario, load_scenario
from . import margin_axes as ax
from .margin_common import check_axis_range

DEFAULT_X, DEFAULT_Y = "mass", "disturbance"
#: Values along each axis.
DEFAULT_POINTS = 41
MAX_POINTS = 401
#: The map's default range of each axis (in its unit); the cap's is hover..10x hover.
MAP_RANGES: dict[str, tuple[float, float] | None] = {
    "mass": (0.25, 4.0),
    "disturbance": (0.0, 10.0),
    "delay": (0.0, 40.0),
    "tau": (0.0, 40.0),
    "cap": None,
    "noise": (0.0, 5.0),
}
RANGE_TEXT = "mass 0.25:4, disturbance 0:10, delay 0:40, tau 0:40, cap hover:10x hover, noise 0:5"
#: The scenario that is the paper's operating point.
PAPER_SCENARIO = "robust"


def default_map_range(axis: str, data: dict) -> tuple[float, float]:
    rng = MAP_RANGES[axis]
    if rng is None:
        h = ax.hover_speed(data)
        return h, 10.0 * h
    return rng


def parse_span(text: str, option: str) -> tuple[float, float]:
    """``LO:HI`` -> (lo, hi); ValueError naming ``option`` and what is allowed."""
    lo_text, colon, hi_text = str(text).partition(":")
    try:
        lo, hi = float(lo_text), float(hi_text)
    except ValueError:
        lo = hi = math.nan
    if not (colon and math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ValueError(f"{option}: {text!r} is not allowed; allowed: LO:HI, numbers LO < HI")
    return lo, hi


def check_points(points: Any) -> tuple[int, int]:
    """(nx, ny) from ``points`` N (both axes) or a pair; ValueError outside [2, MAX_POINTS]."""
    pair = tuple(points) if isinstance(points, (tuple, list)) else (points, points)
    allowed = f"an integer in [2, {MAX_POINTS}], or a pair of them (x, y)"
    for p in pair:
        if isinstance(p, bool) or not isinstance(p, (int, np.integer)) or not 2 <= p <= MAX_POINTS:
            raise ValueError(f"points: {points!r} is not allowed; allowed: {allowed}")
    if len(pair) != 2:
        raise ValueError(f"points: {points!r} is not allowed; allowed: {allowed}")
    return int(pair[0]), int(pair[1])


def _snap(values: np.ndarray, targets: list[float]) -> np.ndarray:
    """Grid values within 1e-9 (relative) of a target become that target exactly, so that
    the base and the paper's point are cells of the grid when they fall on it."""
    out = values.copy()
    for t in targets:
        if t is None or not math.isfinite(t):
            continue
        near = np.isclose(out, t, rtol=1e-9, atol=1e-12)
        out[near] = t
    return out


def grid_values(axis: str, lo: float, hi: float, points: int, data: dict, targets=()) -> np.ndarray:
    """``points`` values from ``lo`` to ``hi``: geometric on a log axis (``lo`` > 0),
    linear else; the delay's rounded to whole steps (what the engine flies)."""
    log = ax.AXES[axis].log_scale and lo > 0
    v = np.geomspace(lo, hi, points) if log else np.linspace(lo, hi, points)
    v = _snap(np.array([float(f"{w:.12g}") for w in v]), list(targets))
    q = ax.quantum(axis, data)
    if q:
        v = np.round(v / q) * q
    return v


def paper_value(axis: str, data: dict) -> float | None:
    """The paper's operating point on ``axis``, in the base's units (None: not a value of
    the axis, e.g. a rotor cap of "none")."""
    paper = dict(load_scenario(PAPER_SCENARIO).data)
    if axis == "mass":
        return paper["plant"]["mass"] / data["plant"]["mass"]
    if axis == "disturbance":
        amp = max(d["amplitude"] for d in paper["disturbance"] if d["kind"] == "paper")
        base = [d["amplitude"] for d in data["disturbance"] if d["kind"] == "paper"]
        base = [a for a in base if a > 0]
        return amp / (base[0] if base else ax.REFERENCE_DISTURBANCE["amplitude"])
    if axis == "noise":
        return 0.0  # the paper's sensors are ideal
    v = ax.base_value(axis, paper)
    return v if math.isfinite(v) else None


def plan_axis(
    sc: Scenario, axis: str, rng: tuple[float, float] | None, points: int, option: str
) -> MapAxis:
    """The axis of the grid, checked: a known axis, a range that contains the base value
    and makes valid scenarios at both ends (ValueError naming ``option``)."""
    if axis not in ax.AXES:
        raise ValueError(f"{option[0]}: unknown axis {axis!r}; allowed: {', '.join(ax.AXES)}")
    data = dict(sc.data)
    lo, hi = default_map_range(axis, data) if rng is None else rng
    try:
        check_axis_range(sc, axis, float(lo), float(hi))
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{option}: {axis} {exc}") from None
    base, paper = ax.base_value(axis, data), paper_value(axis, data)
    values = grid_values(axis, lo, hi, points, data, (base, paper))
    if paper is not None:
        paper = float(_snap(np.array([paper]), list(values))[0])
        if not lo <= paper <= hi:
            paper = None
    a = ax.AXES[axis]
    log = a.log_scale and lo > 0
    return MapAxis(axis, a.label, a.unit, tuple(float(v) for v in values), log, base, paper)


def cell_scenario(sc: Scenario, x: str, xv: float, y: str, yv: float) -> Scenario:
    """The base with ``x`` at ``xv`` and ``y`` at ``yv`` (each changed as the margins change
    one value)."""
    return ax.with_value(ax.with_value(sc, x, xv), y, yv)


def derived_unstable(cell: Scenario) -> bool:
    """A cell known unstable without flying it: a rotor cap at or below the cell plant's
    hover speed cannot hold its weight (docs/margins.md)."""
    cap = cell.data["plant"]["max_rotor_speed"]
    return cap is not None and math.isfinite(cap) and cap <= ax.hover_speed(dict(cell.data))

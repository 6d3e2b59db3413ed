"""Typed Python face of the C++ engine (``pyquad._core``).

Every function here validates its input, calls the engine once and wraps the
result in a plain dataclass. Units are SI; angles are radians. A controller is a
built-in name (``CONTROLLERS``), a key string naming a Python law
(``"path/to/file.py:Class"``, ``"package.module:Class"``) or such a class, or a C++
plugin's law (``"path/to/law.so:NAME"``; see ``pyquad.controllers``, ``pyquad.plugins``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Union

import numpy as np

from . import _core
from .controllers import ControllerLike, controller_label, engine_controller
from .scenarios import Scenario, ScenarioError, builtin_scenarios, load_scenario
from .values import (
    MAX_RECORDING_BYTES,
    RECORDING_BYTES_PER_STEP,
    is_real,
    real_array,
    real_number,
    seed_value,
    thread_count,
)

GainsLike = Union[Sequence[float], np.ndarray, Mapping[str, float]]

#: The registry's controllers: the paper's five, then those beyond it (geo).
CONTROLLERS: tuple[str, ...] = tuple(_core.controller_names())
#: The five laws the paper compares, in its order.
PAPER_CONTROLLERS: tuple[str, ...] = tuple(
    c["name"] for c in _core.controller_info() if not c["beyond_paper"]
)
#: The built-in scenarios: the files shipped in pyquad/data/scenarios (the paper's
#: nominal and robust first). Any scenario file's path is accepted too.
SCENARIOS: tuple[str, ...] = tuple(builtin_scenarios())
STATUS_NAMES: tuple[str, ...] = ("ok", "diverged", "abandoned")
STATE_NAMES: tuple[str, ...] = (
    "x",
    "y",
    "z",
    "phi",
    "theta",
    "psi",
    "dx",
    "dy",
    "dz",
    "dphi",
    "dtheta",
    "dpsi",
)
AXES: tuple[str, ...] = ("x", "y", "z", "phi", "theta", "psi")
#: The effort measures every run reports (engine summaries, no recording needed):
#: peak U1 (N), peak rotor speed (rad/s), RMS of U1 minus the plant's hover thrust (N),
#: and the rotors' aerodynamic work, the integral of km sum(w_i^3) (J).
EFFORTS: tuple[str, ...] = (
    "peak_thrust",
    "peak_rotor_speed",
    "thrust_rms_deviation",
    "rotor_energy",
)
PARAMS: dict[str, float] = dict(_core.PARAMS)


@dataclass(frozen=True)
class ParamSpec:
    """Names ("axis.symbol", axis-major) and Table 2 bounds of a controller's parameters.

    ``symbols`` are the distinct symbols in order - every axis' for the paper's five,
    e.g. ("a1", "a2", "N"); geo takes different ones per axis, listed in ``axis_symbols``
    (axis -> its symbols; empty for a Python law whose names are not "axis.symbol").
    ``description`` says it in one line, e.g. "3 per axis: a1, a2, N".
    """

    controller: str
    symbols: tuple[str, ...]
    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    axis_symbols: dict[str, tuple[str, ...]] = field(default_factory=dict)
    description: str = ""

    def __len__(self) -> int:
        return len(self.names)

    @property
    def uniform(self) -> bool:
        """Every axis takes the same symbols (the paper's five)."""
        lists = list(self.axis_symbols.values())
        return len(lists) == len(AXES) and all(a == lists[0] for a in lists)

    def __repr__(self) -> str:
        return (
            f"ParamSpec({self.controller!r}, {len(self.names)} parameters, "
            f"{self.description or ', '.join(self.symbols)})"
        )


@dataclass(frozen=True, repr=False)
class SimResult:
    """One recorded run. Arrays hold one row per control step (t_k = k dt)."""

    controller: str
    scenario: str
    itse: float
    cost: float
    status: str  # "ok", "diverged" or "abandoned"
    reason: str
    t_end: float
    t: np.ndarray  # (n,)
    state: np.ndarray  # (n, 12), see STATE_NAMES
    reference: np.ndarray  # (n, 4): xd, yd, zd, psi_d
    command: np.ndarray  # (n, 2): phi_d, theta_d (saturated)
    U: np.ndarray  # (n, 4): U1 (N), U2..U4 (N m)
    errors: np.ndarray  # (n, 6): e_x, e_y, e_z, e_phi, e_theta, e_psi
    rotor_speeds: np.ndarray  # (n, 4), rad/s
    gains: np.ndarray = field(default_factory=lambda: np.empty(0))
    effort: dict[str, float] = field(default_factory=dict)  # as EvalResult.effort, one run

    def __repr__(self) -> str:
        extra = f", reason={self.reason!r}" if self.reason else ""
        return (
            f"SimResult({self.controller}, {self.scenario}, status={self.status!r}, "
            f"itse={self.itse:.6g}, t_end={self.t_end:g}s, steps={len(self.t)}{extra})"
        )


@dataclass(frozen=True, repr=False)
class EvalResult:
    """Summaries of a batch: one entry per row of the gains batch."""

    itse: np.ndarray  # partial (a lower bound) where not ok
    cost: np.ndarray  # itse, or the divergence penalty where diverged
    status: np.ndarray  # str: "ok", "diverged", "abandoned"
    t_end: np.ndarray
    steps: np.ndarray  # control steps taken
    #: Actuator effort over the steps taken: {name: k-array} with EFFORTS' names (empty
    #: when the batch went through an executor that did not carry it).
    effort: dict[str, np.ndarray] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.itse)

    def __repr__(self) -> str:
        counts = {s: int(np.sum(self.status == s)) for s in STATUS_NAMES}
        return f"EvalResult({len(self)} runs, {counts})"


def param_spec(controller: ControllerLike) -> ParamSpec:
    """Names and lower/upper bounds of ``controller``'s parameters, in gains order."""
    c = engine_controller(controller)
    d = _core.param_spec(c) if isinstance(c, str) else _core.python_param_spec(c)
    per_axis = d["axis_symbols"]
    return ParamSpec(
        controller=d["controller"],
        symbols=tuple(d["symbols"]),
        names=tuple(d["names"]),
        lower=np.asarray(d["lower"]),
        upper=np.asarray(d["upper"]),
        axis_symbols={a: tuple(s) for a, s in zip(AXES, per_axis)} if per_axis else {},
        description=d["description"],
    )


def gains_vector(controller: ControllerLike, gains: GainsLike) -> np.ndarray:
    """Gains as a float array in ``param_spec`` order, from a sequence or a name -> value map.

    Raises ValueError for unknown or missing names and for a wrong count; bounds are
    checked by the engine.
    """
    spec = param_spec(controller)
    label = spec.controller
    if isinstance(gains, Mapping):
        unknown = sorted(set(gains) - set(spec.names))
        if unknown:
            raise ValueError(
                f"gains: unknown parameter(s) {', '.join(map(str, unknown))} for {label}; "
                f"allowed: {', '.join(spec.names)}"
            )
        missing = [n for n in spec.names if n not in gains]
        if missing:
            raise ValueError(f"gains: {label} is missing {', '.join(missing)}")
        values = [gains[n] for n in spec.names]
    else:
        values = gains
    if not isinstance(values, np.ndarray) and isinstance(values, Sequence):
        if len(values) == len(spec):  # name the parameter whose value is not a number
            for n, v in zip(spec.names, values):
                if not is_real(v):
                    raise ValueError(f"gains: {n} = {v!r} is not allowed; allowed: real numbers")
    arr = real_array("gains", values, finite=False)  # NaN and inf: the bounds name them
    if arr.ndim != 1 or arr.size != len(spec):
        raise ValueError(
            f"gains: {label} takes {len(spec)} parameters ({spec.description}), "
            f"got shape {arr.shape}"
        )
    return arr


def _optional(name: str, value: float | None) -> float | None:
    """An optional positive limit: None (none), a number > 0, or inf (also none)."""
    if value is None:
        return None
    v = real_number(name, value, "a number > 0, or None for none", finite=False)
    if v <= 0:
        raise ValueError(f"{name}: {value!r} is not allowed; allowed: a number > 0, or None")
    return v


def _run_length(duration: object, dt: object) -> tuple[float, float]:
    return (
        real_number("duration", duration, "0 < duration <= 3600 s"),
        real_number("dt", dt, "0 < dt <= 0.01 s"),
    )


ScenarioLike = Union[str, Path, Scenario]


def resolve_scenario(scenario: ScenarioLike) -> Scenario:
    """A built-in name, a scenario file's path or a loaded Scenario, validated."""
    if isinstance(scenario, Scenario):
        return scenario
    if not isinstance(scenario, (str, Path)):
        raise ValueError(
            f"scenario: {scenario!r} is not allowed; allowed: {', '.join(SCENARIOS)} or a path"
        )
    try:
        return load_scenario(scenario)
    except ScenarioError as exc:
        raise ValueError(str(exc)) from None


def _run_settings(sc: Scenario, duration, dt, seed, max_rotor_speed):
    """The run's settings: explicit arguments, else the scenario file's."""
    run, plant = sc.data["run"], sc.data["plant"]
    duration, dt = _run_length(
        run["duration"] if duration is None else duration, run["dt"] if dt is None else dt
    )
    seed = seed_value(run["seed"] if seed is None else seed)
    limit = plant["max_rotor_speed"] if max_rotor_speed is None else max_rotor_speed
    limit = _optional("max_rotor_speed", limit)
    return duration, dt, seed, None if limit == math.inf else limit


def _engine_scenario(sc: Scenario) -> object:
    """What _core takes: the scenario's data (the engine maps the paper's two onto the
    loop they always ran in, so their results stay bit-identical)."""
    return dict(sc.data)


def simulate(
    controller: ControllerLike,
    gains: GainsLike,
    scenario: ScenarioLike = "nominal",
    duration: float | None = None,
    dt: float | None = None,
    seed: int | None = None,
    itse_threshold: float | None = None,
    *,
    max_rotor_speed: float | None = None,
    max_recording_bytes: int = MAX_RECORDING_BYTES,
) -> SimResult:
    """One closed-loop run of a scenario (a built-in name, a scenario file's path or a
    loaded ``Scenario``; the paper's spiral of Eq. 67 by default), recorded at every
    control step. ``duration``, ``dt``, ``seed`` and ``max_rotor_speed`` default to the
    scenario file's (``inf`` for an explicit "no limit").

    ``controller`` is a built-in name, a Python law's key string or its class (a Python
    law that fails raises ``ControllerError``, a ValueError, naming the time and value).
    ``gains`` is a sequence in ``param_spec(controller)`` order or a name -> value map.
    The run stops early when it diverges or its ITSE exceeds ``itse_threshold``
    ("abandoned", with the partial ITSE). ``max_rotor_speed`` (rad/s) optionally
    limits the rotors to [0, limit] (torque before thrust) and applies the U they
    produce - an actuator limit the paper does not have; any finite limit also forbids
    negative rotor thrust. A run whose recording would take more than
    ``max_recording_bytes`` (2 GB by default) is refused before it starts; ``evaluate``
    keeps only summaries and has no such limit.
    """
    ctrl = engine_controller(controller)
    sc = resolve_scenario(scenario)
    g = gains_vector(controller, gains)
    duration, dt, seed, limit = _run_settings(sc, duration, dt, seed, max_rotor_speed)
    threshold = _optional("itse_threshold", itse_threshold)
    _check_recording(duration, dt, max_recording_bytes)
    d = _core.simulate(ctrl, g, _engine_scenario(sc), duration, dt, seed, threshold, limit)
    return SimResult(
        controller=controller_label(controller),
        scenario=sc.name,
        itse=d["itse"],
        cost=d["cost"],
        status=d["status"],
        reason=d["reason"],
        t_end=d["t_end"],
        t=d["t"],
        state=d["state"],
        reference=d["reference"],
        command=d["command"],
        U=d["U"],
        errors=d["errors"],
        rotor_speeds=d["rotor_speeds"],
        gains=g,
        effort=dict(d["effort"]),
    )


def _check_recording(duration: float, dt: float, limit: object) -> None:
    if isinstance(limit, bool) or not isinstance(limit, (int, np.integer)) or limit <= 0:
        raise ValueError(f"max_recording_bytes: {limit!r} is not allowed; allowed: bytes > 0")
    if not (dt > 0 and duration > 0):
        return  # the engine names the bad value
    need = (duration / dt + 1) * RECORDING_BYTES_PER_STEP
    if need > limit:
        raise ValueError(
            f"duration: a recording of {duration:g} s at dt = {dt:g} s needs about "
            f"{need / 1e9:.1f} GB, over the limit of {int(limit) / 1e9:.1f} GB; shorten the "
            "run, raise max_recording_bytes, or use evaluate(), which records nothing"
        )


def evaluate(
    controller: ControllerLike,
    gains_batch: np.ndarray | Sequence[Sequence[float]],
    scenario: ScenarioLike = "nominal",
    duration: float | None = None,
    dt: float | None = None,
    seed: int | None = None,
    thresholds: np.ndarray | Sequence[float] | None = None,
    *,
    max_rotor_speed: float | None = None,
    engine: str = "auto",
    threads: int = 1,
) -> EvalResult:
    """ITSE and status of every row of a (k x p) batch, in one engine call.

    No trajectory is recorded. ``thresholds`` (k values, ``inf`` for none) abandons a row
    once its running ITSE exceeds its threshold - a losing candidate stops early.
    ``controller`` is as for ``simulate``: a Python law runs one instance per row.
    ``engine``: "auto" flies built-in laws in the batched SIMD engine (docs/performance.md)
    when the batch has at least ``AUTO_BATCHED_MIN_ROWS`` rows, else (and Python laws) in the
    scalar one; "scalar" forces the reference engine; "batched" insists on the SIMD one.
    The two engines agree bit for bit, so the choice changes the time, never a result.
    ``threads`` (1 to 256): the batched engine flies the rows on that many threads at once,
    one kernel each, taking rows from one queue as lanes free up (the same bits for any
    count; no more kernels than the rows fill; the scalar engine ignores it).
    """
    ctrl = engine_controller(controller)
    sc = resolve_scenario(scenario)
    batch = real_array("gains", gains_batch, finite=False)
    if batch.ndim == 1 and batch.size == 0:
        batch = batch.reshape(0, len(param_spec(controller)))
    th = None if thresholds is None else real_array("thresholds", thresholds, finite=False)
    duration, dt, seed, limit = _run_settings(sc, duration, dt, seed, max_rotor_speed)
    engine = chosen_engine(engine, len(batch) if batch.ndim == 2 else 1)
    d = _core.evaluate(ctrl, batch, _engine_scenario(sc), duration, dt, seed, th, limit, engine,
                       thread_count(threads))  # fmt: skip
    return EvalResult(
        itse=d["itse"],
        cost=d["cost"],
        status=np.asarray(STATUS_NAMES, dtype=object)[d["status"]],
        t_end=d["t_end"],
        steps=d["steps"],
        effort={k: d[k] for k in EFFORTS},
    )


#: The fewest rows "auto" flies in the batched engine: one row alone would leave all but one
#: of the kernel's lanes parked, 1.1 to 1.3 times slower than the scalar engine (two rows
#: already take the batched engine half the scalar one's time; docs/performance.md).
AUTO_BATCHED_MIN_ROWS = 2


def chosen_engine(engine: str, rows: int) -> str:
    """The engine ``evaluate`` asks for with ``engine`` and a batch of ``rows`` rows: "auto"
    becomes "scalar" below ``AUTO_BATCHED_MIN_ROWS`` (the C++ side then still flies Python
    laws and the laws without a batched kernel in the scalar engine)."""
    return "scalar" if engine == "auto" and rows < AUTO_BATCHED_MIN_ROWS else engine


def integrate_plant(
    state0: Sequence[float],
    inputs: np.ndarray,
    dt: float = 0.001,
    mass: float = 5.2,
    disturbance: np.ndarray | None = None,
) -> np.ndarray:
    """The plant and RK4 alone: (n x 4) inputs held step by step -> ((n+1) x 12) states.

    Wr comes from the inputs' rotor mixing; ``disturbance`` (n x 3, m/s^2) is added to
    the translational accelerations. For checking the engine against independent solvers.
    """
    s0 = real_array("state0", state0)
    u = real_array("inputs", inputs)
    dist = None if disturbance is None else real_array("disturbance", disturbance)
    dt = real_number("dt", dt, "a finite number > 0 s")
    mass = real_number("mass", mass, "a finite mass > 0 kg")
    return _core.integrate_plant(s0, u, dt, mass, dist)


def stable_itse_bound(duration: float = 20.0) -> float:
    """Upper bound on the ITSE of any run that does not diverge (see docs/model.md)."""
    d = real_number("duration", duration, "a number > 0")
    if d <= 0:
        raise ValueError(f"duration: {duration!r} is not allowed; allowed: a number > 0")
    return float(_core.stable_itse_bound(d))

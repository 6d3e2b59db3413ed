"""Scenario files: what a run flies, as data (TOML, read by ``pyquad.safe_read``).

A scenario file says what the plant is, what the controllers believe, which
disturbances act, what the sensors report, which trajectory is flown and how the
paper's open choices are read. ``pyquad.scenario_schema`` holds every section and
key with its unit, default and allowed range; this module validates a file against
it, naming the file, the key, the value and what is allowed before anything runs.

The built-in scenarios are shipped files (``pyquad/data/scenarios/*.toml``);
``load_scenario`` takes a built-in name or a path. A loaded scenario is a plain,
JSON-ready mapping (``Scenario.data``) so that worker processes and checkpoints
receive data, never objects.
"""

from __future__ import annotations

import math
import reprlib
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Union

from . import _core
from .safe_read import (
    MAX_SCENARIO_BYTES,
    FileReadError,
    check_regular_file,
    read_csv,
    read_text,
    read_toml,
)
from .scenario_schema import (
    DISTURBANCES,
    MAX_DELAY_STEPS,
    MAX_STEPS,
    NON_NEGATIVE,
    ONE_OF,
    REAL,
    SECTIONS,
    SENSOR_GROUPS,
    TRAJECTORIES,
    VEC3,
    Bad,
    Key,
    circle_rate,
    vector,
)

PathLike = Union[str, Path]


PAPER = ("nominal", "robust")  # the paper's two scenarios (Sec. 5)


class ScenarioError(ValueError):
    """A scenario file that cannot be flown: the message names file, key, value and rule."""


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: its name, where it came from and its full data (defaults filled)."""

    name: str
    source: str
    data: Mapping[str, Any]

    def __repr__(self) -> str:
        return f"Scenario({self.name!r}, from {self.source})"


_short = reprlib.Repr()
_short.maxstring, _short.maxother, _short.maxlong, _short.maxlevel = 60, 60, 40, 2


def _key_name(key: str) -> str:
    """A key as written when it is a plain name, else its repr cut short."""
    return key if key.isidentifier() and len(key) <= 60 else _short.repr(key)


def _fail(where: str, key: str, value: Any, allowed: str) -> ScenarioError:
    """The error of one value (its repr cut short: a 400-digit number, a 3,000-element
    list or a long string stays on one line)."""
    shown = _short.repr(value)
    return ScenarioError(f"{where}: {key} = {shown} is not allowed; allowed: {allowed}")


def _table(where: str, section: str, raw: Any, schema: Mapping[str, Key]) -> dict[str, Any]:
    """One section: unknown keys refused, each value checked, defaults filled."""
    if not isinstance(raw, dict):
        raise _fail(where, section, raw, "a table")
    unknown = sorted(set(raw) - set(schema))
    if unknown:
        raise ScenarioError(
            f"{where}: unknown key {section}.{_key_name(unknown[0])}; allowed: {', '.join(schema)}"
        )
    out: dict[str, Any] = {}
    for key, spec in schema.items():
        if key not in raw:
            out[key] = spec.default
            continue
        try:
            out[key] = spec.check(raw[key])
        except (Bad, TypeError, ValueError, OverflowError):
            unit = f" ({spec.unit})" if spec.unit else ""
            raise _fail(where, f"{section}.{key}", raw[key], spec.allowed + unit) from None
    return out


def _required(where: str, section: str, values: Mapping[str, Any], schema: Mapping[str, Key]):
    either = {k for keys in ONE_OF.values() for k in keys if k in schema}
    for key, spec in schema.items():
        if spec.default is None and values[key] is None and key not in either:
            raise ScenarioError(f"{where}: {section}.{key} is required; allowed: {spec.allowed}")


def _kinded(where: str, section: str, raw: Any, kinds: Mapping[str, Mapping[str, Key]]) -> dict:
    if not isinstance(raw, dict):
        raise _fail(where, section, raw, "a table")
    kind = raw.get("kind")
    if not isinstance(kind, str) or kind not in kinds:
        raise _fail(where, f"{section}.kind", kind, ", ".join(kinds))
    body = {k: v for k, v in raw.items() if k != "kind"}
    values = _table(where, section, body, kinds[kind])
    _required(where, section, values, kinds[kind])
    return {"kind": kind, **values}


def _whole_steps(value: float, dt: float) -> bool:
    """Whether ``value`` is a whole number of steps ``dt`` (as the engine rounds), at most
    MAX_STEPS of them (a quotient that overflows is not)."""
    n = value / dt
    if not math.isfinite(n) or n > MAX_STEPS:
        return False
    return abs(n - round(n)) <= 1e-9 * max(1.0, n)


def _check_run(where: str, data: dict[str, Any]) -> None:
    run, sensors = data["run"], data["sensors"]
    duration, dt = run["duration"], run["dt"]
    if not _whole_steps(duration, dt) or duration / dt < 1:
        raise _fail(
            where,
            "run.dt",
            dt,
            f"a step that divides run.duration ({duration} s) into 1 to {MAX_STEPS:,} steps",
        )
    for name, timing in (
        ("sensors", sensors),
        *((f"sensors.{g}", sensors[g]) for g in SENSOR_GROUPS),
    ):
        delay = timing["delay"]
        if not (delay < duration and _whole_steps(delay, dt) and delay / dt <= MAX_DELAY_STEPS):
            raise _fail(
                where,
                f"{name}.delay",
                delay,
                f"a whole number of steps dt ({dt} s), shorter than run.duration ({duration} s), "
                f"at most {MAX_DELAY_STEPS:,} steps",
            )
        rate = timing["sample_rate"]
        if rate not in (None, "none") and (
            not 1.0 / rate >= dt or not _whole_steps(1.0 / rate, dt)
        ):
            raise _fail(
                where, f"{name}.sample_rate", rate, f"1/rate a whole number of steps ({dt} s)"
            )
    tau = data["plant"]["motor_time_constant"]
    if 0 < tau < dt:  # RK4 at dt does not resolve a faster lag (unstable below ~dt/2.8)
        raise _fail(
            where,
            "plant.motor_time_constant",
            tau,
            f"0 (rotors follow at once) or at least one step dt ({dt} s)",
        )
    for i, d in enumerate(data["disturbance"]):
        if d["kind"] == "gust" and not any(data["plant"]["linear_drag"]):
            raise ScenarioError(
                f"{where}: disturbance[{i}] (gust) acts through drag, but plant.linear_drag "
                "is 0: a gust would have no effect; set plant.linear_drag > 0"
            )


def _step_list(where: str, steps: Any) -> list[dict[str, Any]]:
    if not isinstance(steps, list) or not steps:
        raise _fail(where, "trajectory.steps", steps, "a non-empty list of {t, position, yaw}")
    schema = {
        "t": Key(None, NON_NEGATIVE, "a time >= 0", "s"),
        "position": Key(None, VEC3, "3 numbers", "m"),
        "yaw": Key(0.0, REAL, "a finite number", "rad"),
    }
    out = []
    for i, raw in enumerate(steps):
        values = _table(where, f"trajectory.steps[{i}]", raw, schema)
        _required(where, f"trajectory.steps[{i}]", values, schema)
        if out and values["t"] <= out[-1]["t"]:
            raise _fail(where, f"trajectory.steps[{i}].t", values["t"], "times that increase")
        out.append(values)
    return out


def _waypoint_rows(where: str, traj: dict[str, Any], base: Path | None) -> list[list[float]]:
    if (traj["points"] is None) == (traj["file"] is None):
        raise ScenarioError(
            f"{where}: trajectory (waypoints) has {'both' if traj['file'] else 'neither'} of "
            "trajectory.points and trajectory.file; allowed: exactly one of them"
        )
    if traj["file"] is not None:
        rows = _read_waypoint_csv(where, traj["file"], base)
    else:
        rows = traj["points"]
        if not isinstance(rows, list):
            raise _fail(where, "trajectory.points", rows, "a list of [t, x, y, z, psi] rows")
    checked = []
    for i, row in enumerate(rows):
        try:
            values = vector(5, REAL)(row)
        except (Bad, TypeError):
            raise _fail(
                where, f"trajectory.points[{i}]", row, "5 finite numbers t, x, y, z, psi"
            ) from None
        if checked and values[0] <= checked[-1][0]:
            raise _fail(where, f"trajectory.points[{i}].t", values[0], "times that increase")
        checked.append(values)
    if len(checked) < 2:
        raise ScenarioError(
            f"{where}: trajectory.points has {len(checked)} point(s); allowed: at least 2 "
            "rows [t, x, y, z, psi] with increasing t"
        )
    return checked


def _csv_path(name: str, base: Path | None) -> Path:
    return Path(name) if base is None or Path(name).is_absolute() else base / name


def _read_waypoint_csv(where: str, name: Any, base: Path | None) -> list[list[float]]:
    if not isinstance(name, str):
        raise _fail(where, "trajectory.file", name, "a path to a CSV file")
    path = _csv_path(name, base)
    try:
        lines = read_csv(path, what="trajectory.file")
    except FileReadError as exc:
        raise ScenarioError(f"{where}: {exc}") from None
    columns = ["t", "x", "y", "z", "psi"]
    header = lines[0][1] if lines else []
    missing = [c for c in columns if c not in header]
    if missing:
        raise ScenarioError(
            f"{where}: trajectory.file {path}: missing column(s) {', '.join(missing)}; "
            "needed: t, x, y, z, psi"
        )
    index = [header.index(c) for c in columns]
    rows = []
    for line, fields in lines[1:]:
        try:
            values = [float(fields[i]) for i in index]
        except (IndexError, ValueError):
            raise ScenarioError(
                f"{where}: trajectory.file {path}:{line}: not a number (columns t, x, y, z, "
                "psi: each a finite number)"
            ) from None
        if not all(math.isfinite(v) for v in values):
            raise ScenarioError(f"{where}: trajectory.file {path}:{line}: {values} is not finite")
        rows.append(values)
    return rows


def _sensor_groups(where: str, sensors: Any) -> dict[str, dict[str, Any]]:
    """[sensors.position] and [sensors.imu] of a file's [sensors] table, checked."""
    body = sensors if isinstance(sensors, dict) else {}
    return {g: _table(where, f"sensors.{g}", body.get(g, {}), s) for g, s in SENSOR_GROUPS.items()}


def _resolve_sensor_groups(where: str, given: Any, sensors: dict, groups: dict) -> None:
    """Each group into the checked ``sensors``: its noise and bias keys (given in [sensors]
    or in the group, not both) at [sensors]' level, its timing as sensors[group] =
    {delay, sample_rate}, each value the group leaves out taken from [sensors]."""
    given = given if isinstance(given, dict) else {}
    for g, values in groups.items():
        for key, value in values.items():
            if key in ("delay", "sample_rate") or value is None:
                continue
            if key in given:
                raise ScenarioError(
                    f"{where}: sensors.{key} and sensors.{g}.{key} are both given; allowed: "
                    "one of them"
                )
            sensors[key] = value
        rate = values["sample_rate"]
        sensors[g] = {
            "delay": sensors["delay"] if values["delay"] is None else values["delay"],
            "sample_rate": (sensors["sample_rate"] or "none") if rate is None else rate,
        }


def validate_scenario(raw: Any, where: str = "scenario", base: Path | None = None) -> dict:
    """The full, checked data of a scenario document (a parsed TOML mapping)."""
    if not isinstance(raw, dict):
        raise ScenarioError(f"{where}: expected a TOML table at the top level")
    top = {"name", "description", "disturbance", "trajectory", *SECTIONS}
    unknown = sorted(set(raw) - top)
    if unknown:
        raise ScenarioError(
            f"{where}: unknown section or key {_short.repr(unknown[0])}; allowed: "
            + ", ".join(sorted(top))
        )
    data: dict[str, Any] = {}
    for key in ("name", "description"):
        value = raw.get(key, "")
        if not isinstance(value, str):
            raise _fail(where, key, value, "a string")
        data[key] = value
    groups = _sensor_groups(where, raw.get("sensors"))
    for section, schema in SECTIONS.items():
        body = raw.get(section, {})
        if section == "sensors" and isinstance(body, dict):  # its groups are checked apart
            body = {k: v for k, v in body.items() if k not in SENSOR_GROUPS}
        data[section] = _table(where, section, body, schema)
    _resolve_sensor_groups(where, raw.get("sensors"), data["sensors"], groups)
    dist = raw.get("disturbance", [])
    if not isinstance(dist, list):
        raise _fail(where, "disturbance", dist, "an array of tables ([[disturbance]])")
    data["disturbance"] = [
        _kinded(where, f"disturbance[{i}]", d, DISTURBANCES) for i, d in enumerate(dist)
    ]
    traj = _kinded(where, "trajectory", raw.get("trajectory", {"kind": "spiral"}), TRAJECTORIES)
    if traj["kind"] == "step":
        traj["steps"] = _step_list(where, traj["steps"])
    elif traj["kind"] == "waypoints":
        traj["points"] = _waypoint_rows(where, traj, base)
        traj["file"] = None
    elif traj["kind"] == "circle" and (why := circle_rate(traj)):
        raise ScenarioError(f"{where}: {why}")
    data["trajectory"] = traj
    _check_run(where, data)
    return data


def builtin_dir() -> Path:
    return Path(str(resources.files("pyquad") / "data" / "scenarios"))


def builtin_scenarios() -> dict[str, str]:
    """Built-in name -> its one-line description: the paper's two first, then by name."""
    out = {}
    paths = sorted(builtin_dir().glob("*.toml"), key=lambda p: (p.stem not in PAPER, p.stem))
    for path in sorted(paths, key=lambda p: p.stem != "nominal"):
        out[path.stem] = read_toml(path, what="scenario", max_bytes=MAX_SCENARIO_BYTES).get(
            "description", ""
        )
    return out


def scenario_path(name_or_path: PathLike) -> Path:
    """The file of a built-in name or a path; ScenarioError naming both kinds if neither."""
    text = str(name_or_path)
    builtin = builtin_dir() / f"{text}.toml"
    if "/" not in text and not text.endswith(".toml") and builtin.is_file():
        return builtin
    path = Path(text)
    try:
        if check_regular_file(path, "scenario file"):
            return path
    except FileReadError as exc:
        raise ScenarioError(str(exc)) from None
    raise ScenarioError(
        f"scenario: unknown name {text!r}; allowed: a built-in "
        f"({', '.join(builtin_scenarios())}) or the path of a scenario file"
    )


# (file, mtime, size) -> the scenario and the same of the waypoint CSV it read, if any.
_cache: dict[tuple, tuple[Scenario, tuple | None]] = {}


def _stamp(path: Path) -> tuple | None:
    try:
        st = path.stat()
        return (str(path.resolve()), st.st_mtime_ns, st.st_size)
    except OSError:
        return None


def _waypoint_file(raw: Any, base: Path) -> Path | None:
    traj = raw.get("trajectory") if isinstance(raw, dict) else None
    name = traj.get("file") if isinstance(traj, dict) else None
    return _csv_path(name, base) if isinstance(name, str) else None


def load_scenario(name_or_path: PathLike) -> Scenario:
    """A built-in scenario or a TOML file, validated; ScenarioError says what is wrong.
    A file read before is not parsed again unless it or its waypoint CSV changed (size or
    modification time)."""
    if isinstance(name_or_path, Scenario):
        return name_or_path
    path = scenario_path(name_or_path)
    key = _stamp(path)
    if key in _cache:
        sc, csv_stamp = _cache[key]
        if csv_stamp is None or _stamp(Path(csv_stamp[0])) == csv_stamp:
            return sc
    sc, csv = _load(path)
    if key is not None:
        _cache[key] = (sc, None if csv is None else _stamp(csv))
    return sc


def _load(path: Path) -> tuple[Scenario, Path | None]:
    try:
        raw = read_toml(path, what="scenario file", max_bytes=MAX_SCENARIO_BYTES)
    except FileReadError as exc:
        raise ScenarioError(str(exc)) from None
    data = validate_scenario(raw, str(path), path.parent)
    engine_check(data, str(path))
    name = data["name"] or path.stem
    return Scenario(name=name, source=str(path), data=data), _waypoint_file(raw, path.parent)


def engine_check(data: Mapping[str, Any], where: str = "scenario") -> None:
    """The engine's own checks of a validated scenario - its setup (references, initial
    state, sensors, disturbances) and first steps, abandoned at once - so that nothing the
    file check accepts fails later: ScenarioError naming ``where`` for what the schema's
    ranges let through (e.g. a trajectory whose speed overflows), about 0.1 ms."""
    spec = _core.param_spec("bsc")  # any law and gains within bounds: the scenario is tested
    gains = [[(lo + hi) / 2 for lo, hi in zip(spec["lower"], spec["upper"])]]
    run, limit = data["run"], data["plant"]["max_rotor_speed"]
    try:
        _core.evaluate(
            "bsc", gains, dict(data), run["duration"], run["dt"], run["seed"], [1e-300], limit,
            "scalar",
        )  # fmt: skip
    except ValueError as exc:
        raise ScenarioError(
            f"{where}: the engine refuses this scenario ({exc}); allowed: values whose "
            "trajectory, initial state and rates stay finite"
        ) from None


def scenario_text(name_or_path: PathLike) -> str:
    """The file behind a built-in name or path, as written."""
    path = scenario_path(name_or_path)
    try:
        return read_text(path, what="scenario file", max_bytes=MAX_SCENARIO_BYTES)
    except FileReadError as exc:
        raise ScenarioError(str(exc)) from None

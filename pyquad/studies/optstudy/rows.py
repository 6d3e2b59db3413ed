"""Every value a study database holds, checked when it is read: the definition (its keys,
types and ranges, and its digest in ``meta``), each controller's gain bounds, and each run's
row with its history (the row's digest first, then every column's type and range and the
history's consistency with the row). A value that fails is refused with a ``StudyError``
naming the file, the run's key (controller, optimizer, seed) and the column; it is never
used. ``row_digest`` is the SHA-256 (``pyquad.digests``) of a run's columns and history as
they are stored, so a cost edited to another finite number is refused too.
"""

from __future__ import annotations

import datetime
import functools
import json
import math
import re
from pathlib import Path
from typing import Any

from ...digests import value_digest
from ...engine import CONTROLLERS, param_spec
from ...optim import OPTIMIZERS
from .errors import StudyError

#: The definition's settings and what each must be.
DEFINITION_KEYS = (
    "budget", "cma_restart", "dt", "duration", "engine", "evaluation", "incpopsize",
    "max_rotor_speed", "population", "scenario",
)  # fmt: skip
#: The runs table's columns, in order, without the digest.
RUN_COLUMNS = (
    "controller", "optimizer", "seed", "best_cost", "best_gains", "evaluations",
    "generations", "restarts", "diverged", "abandoned", "wall_time", "settings",
    "package_version", "finished",
)  # fmt: skip
_PYTHON_LAW = re.compile(r"[^:\x00]+:[A-Za-z_][A-Za-z0-9_]*")
_REBUILD = "the database was edited or damaged; restore it, or rebuild it with `quadbench study`"


def row_digest(row: tuple, history: list[tuple]) -> str:
    """SHA-256 of a run's stored columns (``RUN_COLUMNS``, in order) and history rows."""
    return value_digest({"run": list(row), "history": [list(h) for h in history]})


def _int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _real(v: Any, low: float = 0.0) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= low


def definition_problem(d: dict[str, Any]) -> str | None:
    """None if the definition's settings have their types and ranges, else the first that
    does not, as "setting VALUE (allowed: ...)"."""
    if sorted(d) != sorted(DEFINITION_KEYS):
        return f"settings {sorted(d)} (allowed: exactly {', '.join(DEFINITION_KEYS)})"
    pop, budget, cap = d["population"], d["budget"], d["max_rotor_speed"]
    checks = (
        ("population", _int(pop) and 5 <= pop <= 100_000, "an integer 5 to 100000"),
        ("budget", _int(budget) and _int(pop) and budget >= 2 * pop, ">= 2 x population"),
        ("duration", _real(d["duration"]) and d["duration"] > 0, "a number > 0"),
        ("dt", _real(d["dt"]) and d["dt"] > 0, "a number > 0"),
        ("max_rotor_speed", cap is None or (_real(cap) and cap > 0), "null or a number > 0"),
        ("incpopsize", _real(d["incpopsize"]) and d["incpopsize"] >= 1, "a number >= 1"),
        ("cma_restart", d["cma_restart"] == "ipop", '"ipop"'),
        ("evaluation", isinstance(d["evaluation"], str), "a string"),
        ("engine", isinstance(d["engine"], str), "a string"),
        (
            "scenario",
            isinstance(d["scenario"], list)
            and bool(d["scenario"])
            and all(isinstance(s, str) and s for s in d["scenario"]),
            "a non-empty list of scenario names or files",
        ),
    )
    for name, ok, allowed in checks:
        if not ok:
            return f"{name} {d[name]!r} (allowed: {allowed})"
    return None


def check_bounds_row(path: Path, controller: Any, lower: Any, upper: Any) -> tuple[list, list]:
    """A controllers row's bounds (JSON text) as two lists of floats; StudyError unless the
    controller is a built-in law or a Python law's key (``FILE.py:Class``,
    ``module:Class``) and the bounds are equal-length lists of finite numbers with
    lower < upper, for a built-in law its parameter bounds."""
    try:
        lo, hi = json.loads(lower), json.loads(upper)
    except (TypeError, ValueError):
        lo = hi = None
    ok = (
        isinstance(controller, str)
        and (controller in CONTROLLERS or _PYTHON_LAW.fullmatch(controller) is not None)
        and isinstance(lo, list)
        and isinstance(hi, list)
        and len(lo) == len(hi) > 0
        and all(_real(v, -math.inf) for v in lo + hi)
        and all(a < b for a, b in zip(lo, hi))
    )
    if ok and controller in CONTROLLERS:
        spec = param_spec(controller)
        ok = lo == list(spec.lower) and hi == list(spec.upper)
    if not ok:
        raise StudyError(
            f"{path}: controllers row {controller!r} is not allowed (allowed: a known law, its "
            f"gain bounds equal-length finite lists, lower < upper, the law's own); {_REBUILD}"
        )
    return [float(v) for v in lo], [float(v) for v in hi]


def _refuse(path: Path, key: tuple, column: str, value: Any, allowed: str) -> StudyError:
    text = repr(value)
    text = text if len(text) <= 60 else text[:57] + "..."
    return StudyError(
        f"{path}: run {key}: {column} {text} is not allowed (allowed: {allowed}); the run is "
        f"refused, never used: {_REBUILD}"
    )


def check_run(
    path: Path,
    row: tuple,
    history: list[tuple],
    definition: dict[str, Any],
    bounds: dict[str, tuple[list, list]],
) -> tuple[list, dict]:
    """A run's stored row (``RUN_COLUMNS``) and history rows (generation, evaluations, best,
    median) checked column by column against the definition and the gain ``bounds`` of
    each controller; (best_gains, settings) decoded. StudyError naming the key and column."""
    key = tuple(row[:3])
    values = dict(zip(RUN_COLUMNS, row))
    refuse = functools.partial(_refuse, path)
    (ctrl, opt, seed, cost, gains_text, evals, gens, restarts, diverged, abandoned, wall,
     settings_text, version, finished) = row  # fmt: skip
    if ctrl not in bounds:
        raise refuse(key, "controller", ctrl, "a controller of the controllers table")
    if opt not in OPTIMIZERS:
        raise refuse(key, "optimizer", opt, ", ".join(OPTIMIZERS))
    if not (_int(seed) and 0 <= seed < 2**63):
        raise refuse(key, "seed", seed, "an integer >= 0")
    if not _real(cost):
        raise refuse(key, "best_cost", cost, "a finite number >= 0")
    lower, upper = bounds[ctrl]
    gains = _json(gains_text)
    if not (
        isinstance(gains, list)
        and len(gains) == len(lower)
        and all(_real(g, -math.inf) and lo <= g <= hi for g, lo, hi in zip(gains, lower, upper))
    ):
        raise refuse(key, "best_gains", gains_text, f"{len(lower)} finite gains within bounds")
    budget, k = definition["budget"], len(definition["scenario"])
    counts = (
        ("evaluations", evals, 1, budget),
        ("generations", gens, 1, budget),
        ("restarts", restarts, 0, budget),
        ("diverged", diverged, 0, budget * k),
        ("abandoned", abandoned, 0, budget * k),
    )
    for name, v, lo, hi in counts:
        if not (_int(v) and lo <= v <= hi):
            raise refuse(key, name, v, f"an integer {lo} to {hi}")
    if not _real(wall):
        raise refuse(key, "wall_time", wall, "a finite number >= 0")
    settings = _json(settings_text)
    if not isinstance(settings, dict):
        raise refuse(key, "settings", settings_text, "a JSON object")
    if not (isinstance(version, str) and version):
        raise refuse(key, "package_version", version, "a version string")
    if not _iso_time(finished):
        raise refuse(key, "finished", finished, "an ISO 8601 time")
    _check_history(refuse, key, values, history, definition["population"])
    return gains, settings


def _check_history(refuse, key: tuple, run: dict[str, Any], history: list[tuple], n: int) -> None:
    """One row per generation 0..g-1; evaluations rising from the initial population's
    ``n`` to the run's; the best so far finite, never rising, ending at the run's best cost;
    each median at least its best."""
    if len(history) != run["generations"]:
        raise refuse(key, "history", f"{len(history)} rows", f"{run['generations']} rows")
    before_evals, before_best = 0, math.inf
    for i, (gen, evals, best, median) in enumerate(history):
        where = f"history[{i}]"
        if gen != i or not _int(gen):
            raise refuse(key, f"{where}.generation", gen, f"generation {i}")
        if not (_int(evals) and before_evals < evals <= run["evaluations"]) or (
            i == 0 and evals != n
        ):
            allowed = f"the population {n}" if i == 0 else f"> {before_evals}, rising"
            raise refuse(key, f"{where}.evaluations", evals, allowed)
        if not (_real(best) and best <= before_best):
            raise refuse(key, f"{where}.best", best, f"a finite number <= {before_best}")
        if not (_real(median) and median >= best):
            raise refuse(key, f"{where}.median", median, f"a finite number >= best {best}")
        before_evals, before_best = evals, best
    if before_evals != run["evaluations"]:
        raise refuse(key, "evaluations", run["evaluations"], f"the history's {before_evals}")
    if before_best != run["best_cost"]:
        raise refuse(key, "best_cost", run["best_cost"], f"the history's last best {before_best}")


def _json(text: Any) -> Any:
    try:
        return json.loads(text) if isinstance(text, str) else None
    except (ValueError, RecursionError):
        return None


def _iso_time(text: Any) -> bool:
    try:
        datetime.datetime.fromisoformat(text)
    except (TypeError, ValueError):
        return False
    return True

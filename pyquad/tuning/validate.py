"""Every field of a checkpoint checked before a resume runs anything.

``validate_checkpoint`` refuses (CheckpointError naming the file and the field) any value
of the wrong type or range and any inconsistency between fields: the RNG state's shape and
types, counters against the history and the population, the history's rows (finite,
best non-increasing, median >= best, evaluations in steps of the population), the arrays'
names, shapes, dtypes, finiteness and bounds, and the last history row against the
arrays. The digest (store.py) already refuses any change to a checkpoint; these checks
make sure that even a consistently re-signed document cannot carry nonsense into a run.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from .errors import CheckpointError

HINT = "delete the run directory or choose another --out to start afresh"
TOP_KEYS = frozenset(
    {
        "format",
        "version",
        "settings",
        "resumable",
        "generation",
        "history",
        "evaluations",
        "counters",
        "wall_time",
        "optimizer_state",
        "package_version",
        "arrays_sha256",
    }
)
# Settings a resumed run must share with its checkpoint (iterations may grow: nothing an
# optimizer draws depends on the target, so continuing further stays exact).
MATCHED_FIELDS = (
    "controller",
    "scenario",
    "optimizer",
    "optimizer_settings",
    "duration",
    "dt",
    "seed",
    "population",
    "max_rotor_speed",
    "max_effort",
    "scenario_seeds",
)
SETTINGS_KEYS = frozenset(MATCHED_FIELDS) | {"iterations"}
COUNTER_KEYS = ("evaluations", "rk4_steps", "rk4_steps_full", "abandoned", "diverged")
ROW_KEYS = ("generation", "evaluations", "best", "median")
RNG_KEYS = frozenset({"bit_generator", "state", "has_uint32", "uinteger"})


class _Refuse:
    """Builds the CheckpointError of one file."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __call__(self, field: str, value: Any, allowed: str) -> CheckpointError:
        shown = repr(value)
        if len(shown) > 80:
            shown = shown[:77] + "..."
        return CheckpointError(
            f"{self.path}: checkpoint refused, field {field}: {shown} is not allowed; "
            f"allowed: {allowed}; nothing was changed ({HINT})"
        )


def is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _int(refuse: _Refuse, field: str, value: Any, lo: int, hi: int | None = None) -> int:
    if not is_int(value) or value < lo or (hi is not None and value > hi):
        span = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise refuse(field, value, f"an integer {span}")
    return value


def _finite(refuse: _Refuse, field: str, value: Any, lo: float = 0.0) -> float:
    if not is_number(value) or not math.isfinite(value) or value < lo:
        raise refuse(field, value, f"a finite number >= {lo:g}")
    return float(value)


def _keys(refuse: _Refuse, field: str, value: Any, allowed: frozenset, required: frozenset):
    if not isinstance(value, dict):
        raise refuse(field, value, "an object")
    extra = sorted(set(value) - allowed)
    if extra:
        raise refuse(f"{field}.{extra[0]}", value[extra[0]], "no such field")
    missing = sorted(required - set(value))
    if missing:
        raise refuse(f"{field}.{missing[0]}", "(missing)", "the field must be present")


def check_rng(refuse: _Refuse, field: str, rng: Any) -> None:
    """A PCG64 ``bit_generator.state``: 128-bit state, odd 128-bit increment, the
    buffered 32-bit half as has_uint32 (0 or 1) and uinteger (32 bits)."""
    _keys(refuse, field, rng, RNG_KEYS, RNG_KEYS)
    if rng["bit_generator"] != "PCG64":
        raise refuse(f"{field}.bit_generator", rng["bit_generator"], "'PCG64'")
    inner = rng["state"]
    _keys(refuse, f"{field}.state", inner, frozenset({"state", "inc"}), frozenset({"state", "inc"}))
    _int(refuse, f"{field}.state.state", inner["state"], 0, 2**128 - 1)
    inc = _int(refuse, f"{field}.state.inc", inner["inc"], 0, 2**128 - 1)
    if inc % 2 != 1:
        raise refuse(f"{field}.state.inc", inc, "an odd integer (a PCG64 increment)")
    _int(refuse, f"{field}.has_uint32", rng["has_uint32"], 0, 1)
    _int(refuse, f"{field}.uinteger", rng["uinteger"], 0, 2**32 - 1)


def replayed_rng_state(opt: Any, generations: int) -> dict[str, Any] | None:
    """The RNG state ``opt`` (fresh, generation 0) reaches after ``generations`` asks and
    tells, or None if it has no RNG to replay. Every optimizer draws its random numbers in
    fixed-shape arrays, whatever the costs (docs/tuning.md), so telling zeros consumes the
    stream exactly as the real run did; a test checks this for every resumable optimizer."""
    rng = getattr(opt, "rng", None)
    if not isinstance(rng, np.random.Generator) or opt.generation != 0:
        return None
    for _ in range(generations):
        batch = opt.ask()
        if batch is None:
            break
        opt.tell(np.zeros(len(batch)))
    return opt.rng.bit_generator.state


def check_rng_replay(path: Path, saved: Any, expected: dict[str, Any] | None, seed: Any) -> None:
    """CheckpointError unless the saved RNG state is the one the seed gives after the
    checkpoint's generations (``expected``; None: nothing to compare)."""
    if expected is not None and saved != expected:
        raise _Refuse(path)(
            "optimizer_state.rng",
            saved,
            f"the state seed {seed} gives after the checkpoint's generations",
        )


def check_settings(refuse: _Refuse, settings: Any, generation: int) -> None:
    """Types and ranges of the stored settings (their values are matched against the
    run's by ``store.check_match``); ``max_rotor_speed`` may be absent (older runs)."""
    optional = {"max_rotor_speed", "max_effort", "scenario_seeds"}
    _keys(refuse, "settings", settings, SETTINGS_KEYS, SETTINGS_KEYS - optional)
    if "scenario_seeds" in settings:
        seeds, sc = settings["scenario_seeds"], settings["scenario"]
        n = 1 if isinstance(sc, str) else len(sc) if isinstance(sc, list) else -1
        if not (
            isinstance(seeds, list)
            and len(seeds) == n
            and all(isinstance(k, int) and not isinstance(k, bool) and k >= 0 for k in seeds)
        ):
            raise refuse("settings.scenario_seeds", seeds, "one seed >= 0 per scenario")
    if "max_effort" in settings:
        from .effort import EFFORT_BOUNDS

        bounds = settings["max_effort"]
        if not isinstance(bounds, dict) or not bounds:
            raise refuse("settings.max_effort", bounds, "an object of effort bounds")
        for name, b in bounds.items():
            if name not in EFFORT_BOUNDS or not is_number(b) or not 0 < b < math.inf:
                raise refuse(f"settings.max_effort.{name}", b, "a known bound, a number > 0")
    for name in ("controller", "optimizer"):
        if not isinstance(settings[name], str):
            raise refuse(f"settings.{name}", settings[name], "a name")
    sc = settings["scenario"]
    if not (
        isinstance(sc, str)
        or (isinstance(sc, list) and len(sc) > 1 and all(isinstance(s, str) for s in sc))
    ):
        raise refuse("settings.scenario", sc, "a name or a list of several names")
    if not isinstance(settings["optimizer_settings"], dict):
        raise refuse("settings.optimizer_settings", settings["optimizer_settings"], "an object")
    for name in ("duration", "dt"):
        if _finite(refuse, f"settings.{name}", settings[name]) <= 0:
            raise refuse(f"settings.{name}", settings[name], "a finite number > 0")
    _int(refuse, "settings.seed", settings["seed"], 0, 2**63 - 1)
    _int(refuse, "settings.population", settings["population"], 5)
    _int(refuse, "settings.iterations", settings["iterations"], max(generation - 1, 0))
    limit = settings.get("max_rotor_speed")
    if limit is not None and not (is_number(limit) and math.isfinite(limit) and limit > 0):
        raise refuse("settings.max_rotor_speed", limit, "null or a finite number > 0")


def check_history(refuse: _Refuse, history: Any, generation: int, population: int) -> None:
    """One row per generation: its index, evaluations (i + 1) x population, best and
    median finite and >= 0, median >= best, best never increasing."""
    if not isinstance(history, list) or len(history) != generation:
        shown = f"{len(history)} rows" if isinstance(history, list) else history
        raise refuse("history", shown, f"a list of {generation} rows (one per generation)")
    previous = math.inf
    for i, row in enumerate(history):
        f = f"history[{i}]"
        _keys(refuse, f, row, frozenset(ROW_KEYS), frozenset(ROW_KEYS))
        _int(refuse, f"{f}.generation", row["generation"], i, i)
        n = (i + 1) * population
        _int(refuse, f"{f}.evaluations", row["evaluations"], n, n)
        best = _finite(refuse, f"{f}.best", row["best"])
        median = _finite(refuse, f"{f}.median", row["median"])
        if best > previous:
            raise refuse(f"{f}.best", row["best"], f"at most the previous row's {previous!r}")
        if median < best:
            raise refuse(f"{f}.median", row["median"], f"at least the row's best {best!r}")
        previous = best


def check_counters(refuse: _Refuse, doc: dict, k: int, full_steps: int) -> None:
    """Non-negative integers consistent with the evaluations and the number of scenarios."""
    evaluations = doc["evaluations"]
    counters = doc.get("counters")
    if counters is None:
        return  # checkpoints older than the counters: they read as zeros
    keys = frozenset(COUNTER_KEYS)
    _keys(refuse, "counters", counters, keys, keys)
    for name in COUNTER_KEYS:
        _int(refuse, f"counters.{name}", counters[name], 0)
    _int(refuse, "counters.evaluations", counters["evaluations"], evaluations, evaluations)
    runs = evaluations * k
    for name in ("abandoned", "diverged"):
        _int(refuse, f"counters.{name}", counters[name], 0, runs)
    _int(refuse, "counters.rk4_steps_full", counters["rk4_steps_full"], 0, runs * full_steps)
    _int(refuse, "counters.rk4_steps", counters["rk4_steps"], 0, counters["rk4_steps_full"])


def check_arrays(
    refuse: _Refuse,
    arrays: dict[str, np.ndarray],
    generation: int,
    history: list[dict],
    bounds: tuple[np.ndarray, np.ndarray],
    n: int,
) -> None:
    """No arrays before generation 0 is done; then the population (n x p, float64, finite,
    within the bounds) and its costs (n, float64, finite, >= 0), whose minimum and median
    are the last history row's best and median."""
    lower, upper = bounds
    p = lower.size
    if generation == 0:
        if arrays:
            raise refuse("checkpoint.npz", sorted(arrays), "no arrays before generation 0")
        return
    if set(arrays) != {"population", "cost"}:
        raise refuse("checkpoint.npz", sorted(arrays), "the arrays population and cost")
    pop, cost = arrays["population"], arrays["cost"]
    for name, a, shape in (("population", pop, (n, p)), ("cost", cost, (n,))):
        if a.dtype != np.float64 or a.shape != shape:
            raise refuse(f"checkpoint.npz:{name}", f"{a.dtype} {a.shape}", f"float64 {shape}")
        if not np.all(np.isfinite(a)):
            raise refuse(f"checkpoint.npz:{name}", "non-finite values", "finite numbers")
    if np.any(pop < lower) or np.any(pop > upper):
        raise refuse("checkpoint.npz:population", "values out of bounds", "within the bounds")
    if np.any(cost < 0):
        raise refuse("checkpoint.npz:cost", float(cost.min()), "costs >= 0")
    last = history[-1]
    if float(cost.min()) != last["best"] or float(np.median(cost)) != last["median"]:
        raise refuse(
            f"history[{len(history) - 1}]",
            {"best": last["best"], "median": last["median"]},
            f"the arrays' best {float(cost.min())!r} and median {float(np.median(cost))!r}",
        )


def validate_checkpoint(
    path: Path,
    doc: dict[str, Any],
    arrays: dict[str, np.ndarray],
    bounds: tuple[np.ndarray, np.ndarray],
    scenarios: int,
    full_steps: int,
) -> None:
    """CheckpointError naming ``path`` and the field unless every field of ``doc`` and
    ``arrays`` has its type and range and all are consistent (``bounds`` of the gains,
    ``scenarios`` the number of scenarios, ``full_steps`` at least the RK4 steps of one run)."""
    refuse = _Refuse(path)
    required = TOP_KEYS - {"counters", "package_version"}
    _keys(refuse, "checkpoint", doc, TOP_KEYS, required)
    if not isinstance(doc["resumable"], bool):
        raise refuse("resumable", doc["resumable"], "true or false")
    generation = _int(refuse, "generation", doc["generation"], 0)
    check_settings(refuse, doc["settings"], generation)
    settings = doc["settings"]
    population = settings["population"]
    _int(refuse, "generation", generation, 0, settings["iterations"] + 1)
    check_history(refuse, doc["history"], generation, population)
    n = generation * population
    _int(refuse, "evaluations", doc["evaluations"], n, n)
    check_counters(refuse, doc, scenarios, full_steps)
    _finite(refuse, "wall_time", doc["wall_time"])
    if "package_version" in doc and not isinstance(doc["package_version"], str):
        raise refuse("package_version", doc["package_version"], "a version string")
    state = doc["optimizer_state"]
    keys = frozenset({"generation", "rng"})
    _keys(refuse, "optimizer_state", state, keys, keys)
    _int(refuse, "optimizer_state.generation", state["generation"], generation, generation)
    check_rng(refuse, "optimizer_state.rng", state["rng"])
    check_arrays(refuse, arrays, generation, doc["history"], bounds, population)

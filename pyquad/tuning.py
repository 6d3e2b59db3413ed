"""The tuning loop: an optimizer's generations evaluated in parallel, checkpointed, resumable.

``tune`` writes into ``out_dir/controller``:

- ``gains.json``: the best gains, loadable by ``quadbench simulate --gains``, with provenance;
- ``history.csv``: generation, evaluations, best and median cost of the population;
- ``convergence.png``: best and median cost against evaluations (log scale);
- ``metadata.json``: seed, budget, optimizer settings, version, wall time, speed figures;
- ``checkpoint.json`` + ``checkpoint.npz``: the state after the last full generation
  (JSON with the RNG state, arrays in npz; never pickle), written atomically.

Generation 0 is the initial population; generations 1..iterations cost ``population``
evaluations each, so a full run costs (iterations + 1) x population evaluations.

Several scenarios (``scenario=("nominal", "robust")``) are tuned at once by summing their
costs, a diverged scenario counting ``k * stable_itse_bound(duration) * (2 - t_end / T)`` for
k scenarios (docs/tuning.md, "Several scenarios at once"); an evaluation is then one trial
flown in every scenario it still needs.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import math
import signal
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ._core import __version__
from .engine import (
    CONTROLLERS,
    SCENARIOS,
    EvalResult,
    param_spec,
    simulate,
    stable_itse_bound,
)
from .gains import parse_gains, save_gains
from .optim import OPTIMIZERS, make_optimizer
from .parallel import Evaluator

CHECKPOINT_FORMAT = "quadbench-tune-checkpoint"
CHECKPOINT_VERSION = 1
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
)


class TuningError(ValueError):
    """A clear, user-facing problem with a tuning run (bad option, checkpoint conflict)."""


class TuningInterrupted(KeyboardInterrupt):
    """Ctrl-C during ``tune``: the checkpoint of the last full generation is valid."""

    def __init__(self, message: str, resume_command: str, generation: int) -> None:
        super().__init__(message)
        self.message = message
        self.resume_command = resume_command
        self.generation = generation


@dataclass
class TuneResult:
    """What ``tune`` returns; the same figures are in ``out_dir``'s files."""

    controller: str
    scenario: str  # the scenario's name, or several joined by "+" ("nominal+robust")
    optimizer: str
    best_gains: np.ndarray
    best_itse: float  # with several scenarios: the combined cost (their sum)
    history: list[dict]  # per generation: generation, evaluations, best, median
    out_dir: Path  # DIR/controller
    wall_time: float

    def __repr__(self) -> str:
        return (
            f"TuneResult({self.controller}, {self.scenario}, {self.optimizer}, "
            f"best_itse={self.best_itse:.6g}, generations={len(self.history)}, "
            f"wall_time={self.wall_time:.1f}s, out_dir={str(self.out_dir)!r})"
        )


def _check_int(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise TuningError(f"{name}: {value!r} is not allowed; allowed: an integer >= {minimum}")
    return int(value)


def _check_choice(name: str, value: Any, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise TuningError(f"{name}: unknown name {value!r}; allowed: {', '.join(allowed)}")
    return value


def check_scenarios(value: Any) -> tuple[str, ...]:
    """Scenario names from a name or a sequence of distinct names, each in SCENARIOS."""
    allowed = f"one name or several distinct names of {', '.join(SCENARIOS)}"
    if isinstance(value, str):
        names: tuple[Any, ...] = (value,)
    else:
        try:
            names = tuple(value)
        except TypeError:
            raise TuningError(f"scenario: {value!r} is not allowed; allowed: {allowed}") from None
    if not names:
        raise TuningError(f"scenario: no scenario given; allowed: {allowed}")
    for name in names:
        if not isinstance(name, str):
            raise TuningError(f"scenario: {name!r} is not allowed; allowed: {allowed}")
        _check_choice("scenario", name, SCENARIOS)
    for i, name in enumerate(names):
        if name in names[:i]:
            raise TuningError(f"scenario: {name!r} is given twice; allowed: {allowed}")
    return names


def scenario_setting(names: Sequence[str]) -> str | list[str]:
    """The settings' form of a scenario list: a lone name stays a string (as checkpoints
    made before multi-scenario tuning store it), several are a list."""
    return names[0] if len(names) == 1 else list(names)


def _check_positive(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    if not (math.isfinite(v) and v > 0):
        raise TuningError(f"{name}: {value!r} is not allowed; allowed: a number > 0")
    return v


def check_max_rotor_speed(value: Any) -> float | None:
    """None (no limit) or a finite speed > 0, rad/s, as a float."""
    if value is None:
        return None
    try:
        v = math.nan if isinstance(value, bool) else float(value)
    except (TypeError, ValueError):
        v = math.nan
    if not (math.isfinite(v) and v > 0):
        raise TuningError(
            f"max_rotor_speed: {value!r} is not allowed; allowed: None (no limit) or a "
            f"finite number > 0, rad/s"
        )
    return v


def _number(value: float) -> str:
    """``value`` as short as it reads back exactly (1277 rather than 1277.0)."""
    short = f"{value:g}"
    return short if float(short) == value else repr(value)


def _scenario_names(setting: str | Sequence[str]) -> tuple[str, ...]:
    return (setting,) if isinstance(setting, str) else tuple(setting)


def resume_command(settings: dict[str, Any], out_dir: str | Path, workers: int) -> str:
    """The ``quadbench tune`` command line that reproduces (or resumes) a run."""
    parts = [
        "quadbench tune",
        f"--ctrl {settings['controller']}",
        *(f"--scenario {s}" for s in _scenario_names(settings["scenario"])),
        f"--optimizer {settings['optimizer']}",
        f"--population {settings['population']}",
        f"--iterations {settings['iterations']}",
        f"--seed {settings['seed']}",
    ]
    if settings["duration"] != 20.0:
        parts.append(f"--duration {settings['duration']:g}")
    if settings["dt"] != 0.001:
        parts.append(f"--dt {settings['dt']:g}")
    if settings.get("max_rotor_speed") is not None:
        parts.append(f"--max-rotor-speed {_number(settings['max_rotor_speed'])}")
    parts.append(f"--workers {workers}")
    if out_dir is not None:
        parts.append(f"--out {out_dir}")
    return " ".join(parts)


# --- checkpoint files ------------------------------------------------------------------------


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    tmp.replace(path)


@contextlib.contextmanager
def _sigint_deferred() -> Iterator[None]:
    """Hold back Ctrl-C while the two checkpoint files are replaced, then deliver it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[Any] = []
    previous = signal.signal(signal.SIGINT, lambda *a: caught.append(a))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        raise KeyboardInterrupt


def _npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **{k: np.asarray(v) for k, v in arrays.items()})
    return buf.getvalue()


# The arrays of a checkpoint whose JSON is written but whose npz is not yet in place.
NEXT_ARRAYS = "checkpoint.next.npz"


def write_checkpoint(directory: Path, doc: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
    """Replace the checkpoint so that a crash at any moment leaves a readable one.

    The new arrays go to checkpoint.next.npz, then checkpoint.json (naming their SHA-256)
    replaces the old JSON, then the arrays replace checkpoint.npz; every write is atomic.
    A crash before the JSON's rename leaves the old pair; one after it leaves the new
    JSON with its arrays in checkpoint.next.npz, which ``read_checkpoint`` then uses.
    """
    data = _npz_bytes(arrays)
    doc = dict(doc, arrays_sha256=hashlib.sha256(data).hexdigest())
    text = (json.dumps(doc, indent=1) + "\n").encode()
    with _sigint_deferred():
        _atomic_write_bytes(directory / NEXT_ARRAYS, data)
        _atomic_write_bytes(directory / "checkpoint.json", text)
        (directory / NEXT_ARRAYS).replace(directory / "checkpoint.npz")


def read_checkpoint(directory: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The checkpoint's JSON document and arrays; TuningError if either is corrupt."""
    jpath, npath = directory / "checkpoint.json", directory / "checkpoint.npz"
    hint = "delete the run directory or choose another --out to start afresh"
    try:
        doc = json.loads(jpath.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise TuningError(f"{jpath}: corrupt checkpoint ({exc}); {hint}") from exc
    required = (
        "format",
        "version",
        "settings",
        "generation",
        "history",
        "optimizer_state",
        "arrays_sha256",
        "evaluations",
        "wall_time",
        "resumable",
    )
    if not isinstance(doc, dict) or doc.get("format") != CHECKPOINT_FORMAT:
        raise TuningError(f"{jpath}: not a quadbench tuning checkpoint; {hint}")
    missing = [k for k in required if k not in doc]
    if missing:
        raise TuningError(f"{jpath}: corrupt checkpoint (missing {', '.join(missing)}); {hint}")
    if doc["version"] != CHECKPOINT_VERSION:
        raise TuningError(
            f"{jpath}: checkpoint version {doc['version']!r} is not supported "
            f"(this quadbench writes version {CHECKPOINT_VERSION})"
        )
    try:
        data = npath.read_bytes()
    except OSError as exc:
        data = None
        failure: OSError | None = exc
    else:
        failure = None
    if data is None or hashlib.sha256(data).hexdigest() != doc["arrays_sha256"]:
        # A write interrupted between the JSON's rename and the arrays' (write_checkpoint).
        nxt = directory / NEXT_ARRAYS
        pending = nxt.read_bytes() if nxt.is_file() else None
        if pending is not None and hashlib.sha256(pending).hexdigest() == doc["arrays_sha256"]:
            data = pending
    if data is None:
        raise TuningError(
            f"{npath}: cannot read the checkpoint's arrays ({failure}); {hint}"
        ) from failure
    if hashlib.sha256(data).hexdigest() != doc["arrays_sha256"]:
        raise TuningError(
            f"{npath}: corrupt checkpoint (its arrays do not match "
            f"checkpoint.json's SHA-256); {hint}"
        )
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise TuningError(f"{npath}: corrupt checkpoint arrays ({exc}); {hint}") from exc
    return doc, arrays


def _check_match(directory: Path, saved: dict[str, Any], wanted: dict[str, Any]) -> None:
    for name in MATCHED_FIELDS:
        if saved.get(name) != wanted[name]:
            raise TuningError(
                f"{directory / 'checkpoint.json'}: the checkpoint was made with "
                f"{name}={saved.get(name)!r}, this run asks for {name}={wanted[name]!r}; "
                f"resume with the checkpoint's settings, or use another --out"
            )
    if wanted["iterations"] < saved["generations_done"] - 1:
        raise TuningError(
            f"{directory / 'checkpoint.json'}: the checkpoint already has "
            f"{saved['generations_done'] - 1} iterations, more than iterations="
            f"{wanted['iterations']}; ask for at least that many"
        )


# --- outputs -------------------------------------------------------------------------------


def _write_history(path: Path, history: list[dict]) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["generation", "evaluations", "best", "median"])
    for h in history:
        w.writerow([h["generation"], h["evaluations"], repr(h["best"]), repr(h["median"])])
    _atomic_write_bytes(path, buf.getvalue().encode())


def plot_convergence(history: list[dict], path: Path, title: str = "") -> Path:
    """Best and median population cost (log scale) against evaluations, as PNG."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    ev = [h["evaluations"] for h in history]
    fig = Figure(figsize=(6.4, 4.0), dpi=120)
    ax = fig.add_subplot()
    ax.semilogy(ev, [h["best"] for h in history], label="best")
    ax.semilogy(ev, [h["median"] for h in history], label="median", alpha=0.7)
    ax.set_xlabel("evaluations")
    ax.set_ylabel("ITSE (penalty if diverged)")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    tmp = path.with_name(path.name + ".tmp.png")
    fig.savefig(tmp)
    tmp.replace(path)
    return path


def _progress(total: int, initial: int, enabled: bool, desc: str):
    from tqdm import tqdm

    disable = not (enabled and sys.stderr.isatty())
    return tqdm(
        total=total,
        initial=initial,
        desc=desc,
        unit="gen",
        disable=disable,
        dynamic_ncols=True,
        leave=True,
    )


# --- the cost of a generation ---------------------------------------------------------------


def _remaining_thresholds(parent: np.ndarray, acc: np.ndarray, safe: np.ndarray) -> np.ndarray:
    """ITSE thresholds for the next scenario of trials that have cost ``acc`` so far.

    A threshold r is safe when every ITSE c > r makes ``acc + c`` (in floating point) exceed
    the parent's cost: such a trial is rejected whether or not it is abandoned. ``acc == 0``
    (the first scenario) gives the parent's cost itself, as single-scenario tuning uses. A
    trial whose ``acc`` equals its parent's cost could still tie, so it gets no threshold;
    trials with ``acc`` above it are not evaluated at all.
    """
    r = np.where(acc == 0, parent, np.nextafter(parent, np.inf) - acc)
    use = safe & ((acc == 0) | (acc < parent))
    for _ in range(8):
        short = use & (acc + np.nextafter(r, np.inf) <= parent)
        if not short.any():
            break
        r = np.where(short, np.nextafter(r, np.inf), r)
    else:
        use &= ~short  # never seen; no threshold is always exact
    return np.where(use, r, np.inf)


def _evaluate_generation(
    evaluate_batch: Callable[..., EvalResult],
    x: np.ndarray,
    scenarios: tuple[str, ...],
    parent: np.ndarray | None,
    bound: float,
    full_steps: int,
    counters: dict[str, int],
) -> np.ndarray:
    """The cost of every trial (rows of ``x``), summed over ``scenarios``; updates ``counters``.

    With ``parent`` (early abandon), trials that lose to their parent in one scenario, or
    whose accumulated cost already exceeds it, are not flown in the later ones: their cost,
    the partial sum, exceeds the parent's either way, so greedy selection is unchanged.
    A single scenario is exactly one ``evaluate`` call of the whole batch, as it always was.
    """
    k = len(scenarios)
    n = len(x)
    total = np.zeros(n)
    live = np.ones(n, dtype=bool)
    # Only a parent stable in every scenario gives a safe threshold: any abandoned trial then
    # costs more than it whether it would end ok or diverged (a divergence costs > k * bound).
    safe = None if parent is None else parent <= k * bound
    for name in scenarios:
        idx = np.flatnonzero(live)
        skipped = n - len(idx)
        counters["abandoned"] += skipped
        counters["rk4_steps_full"] += skipped * full_steps
        if len(idx) == 0:
            continue
        thresholds = None
        if parent is not None:
            thresholds = _remaining_thresholds(parent[idx], total[idx], safe[idx])
        res = evaluate_batch(x if skipped == 0 else x[idx], thresholds, name)
        if k == 1:
            cost = res.cost
        else:
            cost = np.where(res.status == "diverged", k * res.cost, res.cost)
        total[idx] = total[idx] + cost
        abandoned = res.status == "abandoned"
        counters["rk4_steps"] += int(np.sum(res.steps))
        counters["abandoned"] += int(np.sum(abandoned))
        counters["diverged"] += int(np.sum(res.status == "diverged"))
        counters["rk4_steps_full"] += int(np.sum(np.where(abandoned, full_steps, res.steps)))
        if parent is not None:
            # Costs are >= 0 and float addition is monotone: a sum above the parent's stays so.
            live[idx[abandoned]] = False
            live[idx] &= ~(total[idx] > parent[idx])
    return total if k > 1 else res.cost


def combined_cost(costs: Sequence[float], diverged: Sequence[bool]) -> float:
    """Sum of per-scenario costs, a diverged one counted k times (k = number of scenarios).

    ``costs`` are ``evaluate``/``simulate`` costs in scenario order; one scenario gives its
    cost unchanged.
    """
    k = len(costs)
    if k == 1:
        return float(costs[0])
    total = 0.0
    for c, d in zip(costs, diverged):
        total = total + (k * float(c) if d else float(c))
    return total


# --- the loop ------------------------------------------------------------------------------


def tune(
    controller: str,
    *,
    scenario: str | Sequence[str] = "nominal",
    population: int = 80,
    iterations: int = 1000,
    seed: int = 0,
    workers: int = 2,
    optimizer: str = "fpa-ga",
    out_dir: str | Path = "runs",
    resume: bool = False,
    duration: float = 20.0,
    dt: float = 0.001,
    max_rotor_speed: float | None = None,
    dask_address: str | None = None,
    early_abandon: bool = True,
    progress: bool = True,
    optimizer_settings: dict[str, Any] | None = None,
    callback: Callable[[dict], None] | None = None,
    command: str | None = None,
) -> TuneResult:
    """Tune ``controller``'s gains by minimising the ITSE of ``scenario`` (Table 2 defaults).

    ``scenario`` is a name or a sequence of distinct names: several are tuned at once by
    minimising the sum of their costs, each flown with the run's seed; a diverged scenario
    counts ``k * stable_itse_bound(duration) * (2 - t_end / T)`` (k scenarios), so any
    divergence costs more than every candidate stable in all of them.

    ``early_abandon`` stops a trial once its running ITSE exceeds its parent's (it would be
    rejected anyway), which changes no result. ``max_rotor_speed`` (rad/s, None for no limit)
    limits the rotors of every evaluation and of the final check run, as in ``pyquad.evaluate``:
    the gains are then tuned for a vehicle with bounded actuators. ``callback(row)`` is called
    after each generation's checkpoint. Ctrl-C raises ``TuningInterrupted`` (a KeyboardInterrupt)
    with the command that resumes. Raises ``TuningError`` for bad options and for checkpoint
    conflicts (an existing run without ``resume``, a mismatched or corrupt checkpoint).
    """
    _check_choice("controller", controller, CONTROLLERS)
    scenarios = check_scenarios(scenario)
    scenario = "+".join(scenarios)
    _check_choice("optimizer", optimizer, OPTIMIZERS)
    population = _check_int("population", population, 5)
    iterations = _check_int("iterations", iterations, 0)
    seed = _check_int("seed", seed, 0)
    workers = _check_int("workers", workers, 1)
    duration = _check_positive("duration", duration)
    dt = _check_positive("dt", dt)
    if dt > duration:
        raise TuningError(f"dt: {dt!r} is not allowed; allowed: 0 < dt <= duration ({duration})")
    max_rotor_speed = check_max_rotor_speed(max_rotor_speed)

    spec = param_spec(controller)
    try:
        opt = make_optimizer(
            optimizer,
            spec.lower,
            spec.upper,
            population,
            seed,
            iterations,
            **(optimizer_settings or {}),
        )
    except TypeError as exc:
        raise TuningError(f"optimizer_settings: {exc}") from exc
    settings: dict[str, Any] = {
        "controller": controller,
        "scenario": scenario_setting(scenarios),
        "optimizer": optimizer,
        "optimizer_settings": json.loads(json.dumps(opt.settings())),
        "duration": duration,
        "dt": dt,
        "seed": seed,
        "population": population,
        "iterations": iterations,
        "max_rotor_speed": max_rotor_speed,
    }
    run_dir = Path(out_dir) / controller
    ckpt = run_dir / "checkpoint.json"
    where = str(out_dir)
    if command is None:
        command = resume_command(settings, None, workers)

    history: list[dict] = []
    counters = {
        "evaluations": 0,
        "rk4_steps": 0,
        "rk4_steps_full": 0,
        "abandoned": 0,
        "diverged": 0,
    }
    wall_before = 0.0
    if resume:
        if not opt.resumable:
            raise TuningError(
                f"optimizer {optimizer!r} cannot resume (its state can only be "
                f"saved by pickle); rerun it into another --out"
            )
        if not ckpt.exists():
            raise TuningError(
                f"--resume: no checkpoint in {run_dir}; run without --resume to start"
            )
        doc, arrays = read_checkpoint(run_dir)
        if not doc["resumable"]:
            raise TuningError(
                f"{ckpt}: the run used optimizer {doc['settings'].get('optimizer')!r},"
                f" which cannot resume; use another --out"
            )
        # Checkpoints older than the rotor-speed limit were all made without one.
        saved = {"max_rotor_speed": None, **doc["settings"], "generations_done": doc["generation"]}
        _check_match(run_dir, saved, settings)
        try:
            opt.set_state(doc["optimizer_state"], arrays)
        except (KeyError, ValueError, TypeError) as exc:
            raise TuningError(f"{ckpt}: corrupt optimizer state ({exc})") from exc
        history = list(doc["history"])
        if len(history) != opt.generation:
            raise TuningError(
                f"{ckpt}: corrupt checkpoint (history has {len(history)} rows, "
                f"the state {opt.generation} generations)"
            )
        for k in counters:
            counters[k] = int(doc.get("counters", {}).get(k, 0))
        counters["evaluations"] = int(doc["evaluations"])
        wall_before = float(doc["wall_time"])
    elif ckpt.exists() or (run_dir / "checkpoint.npz").exists():
        raise TuningError(
            f"{run_dir} already holds a tuning run; pass --resume to continue it, or choose "
            f"another --out (nothing was overwritten)"
        )
    run_dir.mkdir(parents=True, exist_ok=True)

    bound = stable_itse_bound(duration)
    full_steps = int(round(duration / dt))
    total_gens = iterations + 1
    t0 = time.perf_counter()
    session_evals = 0
    title = f"{controller} {optimizer}"
    bar = _progress(total_gens, opt.generation, progress, title)

    def checkpoint() -> None:
        if not opt.resumable:
            # Still mark the directory as used, so a rerun does not overwrite it silently.
            meta, arrays = {}, {}
        else:
            meta, arrays = opt.get_state()
        write_checkpoint(
            run_dir,
            {
                "format": CHECKPOINT_FORMAT,
                "version": CHECKPOINT_VERSION,
                "settings": settings,
                "resumable": opt.resumable,
                "generation": opt.generation,
                "history": history,
                "evaluations": counters["evaluations"],
                "counters": counters,
                "wall_time": wall_before + time.perf_counter() - t0,
                "optimizer_state": meta,
                "package_version": __version__,
            },
            arrays,
        )

    try:
        with Evaluator(
            controller,
            scenarios[0],
            duration,
            dt,
            seed,
            workers=workers,
            dask_address=dask_address,
            max_rotor_speed=max_rotor_speed,
        ) as evaluate_batch:
            try:
                if not history:
                    checkpoint()
                while opt.generation < total_gens:
                    batch = opt.ask()
                    if batch is None:  # the optimizer stopped by itself (scipy DE)
                        break
                    parent = batch.parent_cost if early_abandon else None
                    cost = _evaluate_generation(
                        evaluate_batch, batch.x, scenarios, parent, bound, full_steps, counters
                    )
                    opt.tell(cost)
                    n = len(batch)
                    counters["evaluations"] += n
                    session_evals += n
                    pop_cost = opt.population_cost()
                    row = {
                        "generation": opt.generation - 1,
                        "evaluations": counters["evaluations"],
                        "best": float(opt.best_cost),
                        "median": float(np.median(pop_cost)),
                    }
                    history.append(row)
                    checkpoint()
                    elapsed = time.perf_counter() - t0
                    bar.set_postfix_str(
                        f"best {opt.best_cost:.5g}, "
                        f"{session_evals / max(elapsed, 1e-9):.0f} evals/s"
                    )
                    bar.update(1)
                    if callback is not None:
                        callback(dict(row))
            finally:
                close = getattr(opt, "close", None)
                if close is not None:
                    close()
    except KeyboardInterrupt as exc:
        bar.close()
        cmd = resume_command(settings, where, workers) + " --resume"
        done = len(history)
        if opt.resumable:
            msg = (
                f"interrupted after {max(done - 1, 0)} of {iterations} iterations; the "
                f"checkpoint in {run_dir} is valid. Resume with:\n  {cmd}"
            )
        else:
            msg = f"interrupted; optimizer {optimizer!r} cannot resume, rerun it into another --out"
        raise TuningInterrupted(msg, cmd, done) from exc
    bar.close()
    wall = wall_before + time.perf_counter() - t0

    best_x, best_cost = np.array(opt.best_x), float(opt.best_cost)
    checks = {
        name: simulate(
            controller, best_x, name, duration, dt, seed, max_rotor_speed=max_rotor_speed
        )
        for name in scenarios
    }
    check = checks[scenarios[0]]
    check_doc: dict[str, Any] = {"itse": check.itse, "status": check.status}
    by_scenario: dict[str, Any] = {}
    if len(scenarios) > 1:
        statuses = [c.status for c in checks.values()]
        check_doc = {
            "itse": float(sum(c.itse for c in checks.values())),
            "cost": combined_cost(
                [c.cost for c in checks.values()], [st == "diverged" for st in statuses]
            ),
            "status": "ok" if all(st == "ok" for st in statuses) else "diverged",
            "by_scenario": {n: {"itse": c.itse, "status": c.status} for n, c in checks.items()},
        }
        by_scenario = {
            "scenarios": list(scenarios),
            "itse_by_scenario": {n: c.itse for n, c in checks.items()},
            "status_by_scenario": {n: c.status for n, c in checks.items()},
        }
    budget = {
        "population": population,
        "iterations": iterations,
        "generations": len(history),
        "evaluations": counters["evaluations"],
        "evaluations_rule": "initial population + iterations x population",
    }
    steps_saved = 1.0 - counters["rk4_steps"] / max(counters["rk4_steps_full"], 1)
    metadata = {
        "controller": controller,
        "scenario": scenario,
        **by_scenario,
        "optimizer": optimizer,
        "optimizer_settings": settings["optimizer_settings"],
        "seed": seed,
        "duration": duration,
        "dt": dt,
        "max_rotor_speed": max_rotor_speed,
        **budget,
        "early_abandon": bool(early_abandon),
        "workers": workers,
        "executor": "dask" if dask_address else ("serial" if workers == 1 else "process pool"),
        "best_itse": best_cost,
        "check": check_doc,
        "rk4_steps": counters["rk4_steps"],
        "abandoned_runs": counters["abandoned"],
        "diverged_runs": counters["diverged"],
        "rk4_steps_saved_at_most": steps_saved,
        "wall_time": wall,
        "evaluations_per_second": counters["evaluations"] / max(wall, 1e-9),
        "version": __version__,
        "command": command,
        "python": sys.version.split()[0],
        "numpy": np.__version__,
    }
    save_gains(
        run_dir / "gains.json",
        controller,
        best_x,
        itse=best_cost,
        status=check_doc["status"],
        scenario=scenario,
        **by_scenario,
        seed=seed,
        optimizer=optimizer,
        population=population,
        iterations=iterations,
        evaluations=counters["evaluations"],
        wall_time=wall,
        duration=duration,
        dt=dt,
        max_rotor_speed=max_rotor_speed,
        version=__version__,
        command=command,
    )
    _write_history(run_dir / "history.csv", history)
    plot_convergence(
        history,
        run_dir / "convergence.png",
        f"{controller}, {optimizer}, {scenario}"
        + ("" if max_rotor_speed is None else f", rotors <= {max_rotor_speed:.0f} rad/s")
        + f": best {best_cost:.4g}",
    )
    _atomic_write_bytes(run_dir / "metadata.json", (json.dumps(metadata, indent=2) + "\n").encode())
    return TuneResult(
        controller=controller,
        scenario=scenario,
        optimizer=optimizer,
        best_gains=best_x,
        best_itse=best_cost,
        history=history,
        out_dir=run_dir,
        wall_time=wall,
    )


def tuned_gains(controller: str) -> np.ndarray:
    """The gains shipped with the package, tuned by the full paper budget (nominal, seed 0)."""
    _check_choice("controller", controller, CONTROLLERS)
    ref = resources.files("pyquad") / "data" / "tuned_gains" / f"{controller}.json"
    try:
        text = ref.read_text()
    except (FileNotFoundError, OSError) as exc:
        raise ValueError(
            f"no tuned gains are shipped for {controller}; run "
            f"'quadbench tune --ctrl {controller}' to make them"
        ) from exc
    return parse_gains(json.loads(text), f"tuned gains for {controller}")[1]

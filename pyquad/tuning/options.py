"""The options of a tuning run, checked in one place before anything is written.

``TuneOptions.build`` validates every option and returns a frozen ``TuneOptions``; every
problem is a ``TuningError`` naming the option, its value and what is allowed.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..engine import CONTROLLERS, SCENARIOS, evaluate, param_spec, resolve_scenario
from ..fileio import OutputPathError, check_output_dir
from ..names import check_controller, controller_label
from ..optim import OPTIMIZERS, Optimizer, make_optimizer
from ..parallel import MAX_WORKERS, Evaluator
from .effort import parse_max_effort
from .errors import TuningError

#: The largest seed the engine takes (a signed 64-bit integer).
MAX_SEED = 2**63 - 1
#: The largest population a run takes: each generation holds population x parameters
#: arrays (a larger one would exhaust memory before the first evaluation).
MAX_POPULATION = 100_000


def check_int(name: str, value: Any, minimum: int, maximum: int | None = None) -> int:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, np.integer))
        or value < minimum
        or (maximum is not None and value > maximum)
    ):
        span = f">= {minimum}" + ("" if maximum is None else f" and <= {maximum}")
        raise TuningError(f"{name}: {value!r} is not allowed; allowed: an integer {span}")
    return int(value)


def check_choice(name: str, value: Any, allowed: tuple[str, ...]) -> str:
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
        if name not in SCENARIOS:  # a scenario file: checked now, kept by its full path
            try:
                resolve_scenario(name)
            except ValueError as exc:
                raise TuningError(str(exc)) from None
            names = tuple(str(Path(n).resolve()) if n == name else n for n in names)
    for i, name in enumerate(names):
        if name in names[:i]:
            raise TuningError(f"scenario: {name!r} is given twice; allowed: {allowed}")
    return names


def _scenarios_and_seeds(
    scenario: Any, seeds: Sequence[int] | None
) -> tuple[tuple[str, ...], tuple[int, ...] | None]:
    """check_scenarios, and with ``seeds`` (one per scenario) each (scenario, seed) once."""
    if seeds is None:
        return check_scenarios(scenario), None
    names = [scenario] if isinstance(scenario, str) else list(scenario)
    if isinstance(seeds, (str, bytes)) or len(list(seeds)) != len(names):
        raise TuningError(
            f"scenario_seeds: {seeds!r} is not allowed; allowed: one seed per scenario "
            f"({len(names)})"
        )
    checked = [check_int("scenario_seeds", s, 0, MAX_SEED) for s in seeds]
    distinct = list(dict.fromkeys(names))
    resolved = dict(zip(distinct, check_scenarios(distinct)))
    pairs = [(resolved[n], s) for n, s in zip(names, checked)]
    if len(set(pairs)) != len(pairs):
        raise TuningError(
            f"scenario_seeds: a (scenario, seed) pair is given twice in {pairs!r}; allowed: "
            "distinct flights"
        )
    return tuple(p[0] for p in pairs), tuple(checked)


def scenario_setting(names: Sequence[str]) -> str | list[str]:
    """The settings' form of a scenario list: a lone name stays a string (as checkpoints
    made before multi-scenario tuning store it), several are a list."""
    return names[0] if len(names) == 1 else list(names)


def check_positive(name: str, value: Any) -> float:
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
    if settings.get("max_effort"):
        bounds = ",".join(f"{k}={_number(v)}" for k, v in settings["max_effort"].items())
        parts.append(f"--max-effort {bounds}")
    parts.append(f"--workers {workers}")
    if out_dir is not None:
        parts.append(f"--out {out_dir}")
    return " ".join(parts)


def _check_controller(value: Any) -> str:
    try:
        return check_controller(value)
    except ValueError as exc:
        raise TuningError(str(exc)) from None


def _check_with_the_engine(
    controller: str,
    scenarios: tuple[str, ...],
    duration: float,
    dt: float,
    seed: int,
    limit: float | None,
) -> None:
    """The engine's own limits (longest duration, largest step, ...) through an empty
    batch in every scenario: TuningError before anything is written or run."""
    # The limits do not depend on the law: probe with a built-in one if this is not.
    probe = controller if controller in CONTROLLERS else CONTROLLERS[0]
    empty = np.empty((0, len(param_spec(probe))))
    for name in scenarios:
        try:
            evaluate(probe, empty, name, duration, dt, seed, max_rotor_speed=limit)
        except (TypeError, ValueError) as exc:
            raise TuningError(str(exc).splitlines()[0]) from None


@dataclass(frozen=True)
class TuneOptions:
    """A tuning run's options, all checked (build one with ``TuneOptions.build``)."""

    controller: str
    scenarios: tuple[str, ...] = ("nominal",)
    population: int = 80
    iterations: int = 1000
    seed: int = 0
    workers: int = 2
    optimizer: str = "fpa-ga"
    out_dir: str = "runs"  # as given; the run goes to out_dir/<controller label>
    resume: bool = False
    duration: float = 20.0  # s
    dt: float = 0.001  # s
    max_rotor_speed: float | None = None  # rad/s; None: no limit
    max_effort: Mapping[str, float] | None = None  # effort bounds (pyquad.tuning.effort)
    dask_address: str | None = None
    early_abandon: bool = True
    progress: bool = True
    plot: bool = False  # convergence.png (matplotlib: about a second, more than a short run)
    optimizer_settings: Mapping[str, Any] = field(default_factory=dict)
    command: str | None = None  # recorded in gains.json; None: the equivalent quadbench tune
    # The engine seed of each scenario (the league's training flights); None: the run's seed
    # for all. With seeds, a scenario may appear more than once (once per seed).
    scenario_seeds: tuple[int, ...] | None = None

    @classmethod
    def build(
        cls,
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
        duration: float | None = None,
        dt: float | None = None,
        max_rotor_speed: float | None = None,
        max_effort: Any = None,
        dask_address: str | None = None,
        early_abandon: bool = True,
        progress: bool = True,
        plot: bool = False,
        optimizer_settings: Mapping[str, Any] | None = None,
        command: str | None = None,
        scenario_seeds: Sequence[int] | None = None,
    ) -> TuneOptions:
        """The options of ``tune``, every one checked (controller, scenarios, optimizer, budget,
        seed, workers, duration, dt, rotor limit, what the engine accepts of them, the output
        directory, in that order): TuningError naming the first bad one. The optimizer's own
        settings are checked by ``make_optimizer``. Nothing is written."""
        controller = _check_controller(controller)
        scenarios, seeds = _scenarios_and_seeds(scenario, scenario_seeds)
        check_choice("optimizer", optimizer, OPTIMIZERS)
        population = check_int("population", population, 5, MAX_POPULATION)
        iterations = check_int("iterations", iterations, 0)
        seed = check_int("seed", seed, 0, MAX_SEED)
        workers = check_int("workers", workers, 1, MAX_WORKERS)
        if duration is None or dt is None:  # the (first) scenario file's run
            run = resolve_scenario(scenarios[0]).data["run"]
            duration = run["duration"] if duration is None else duration
            dt = run["dt"] if dt is None else dt
        duration = check_positive("duration", duration)
        dt = check_positive("dt", dt)
        if dt > duration:
            raise TuningError(
                f"dt: {dt!r} is not allowed; allowed: 0 < dt <= duration ({duration})"
            )
        limit = check_max_rotor_speed(max_rotor_speed)
        effort = parse_max_effort(max_effort)
        _check_with_the_engine(controller, scenarios, duration, dt, seed, limit)
        try:
            # The run's own directory: an existing one (a resume) must be writable too.
            check_output_dir(Path(out_dir) / controller_label(controller), "out_dir")
        except OutputPathError as exc:
            raise TuningError(str(exc)) from None
        opts = cls(
            controller=controller,
            scenarios=scenarios,
            population=population,
            iterations=iterations,
            seed=seed,
            workers=workers,
            optimizer=optimizer,
            out_dir=str(out_dir),
            resume=bool(resume),
            duration=duration,
            dt=dt,
            max_rotor_speed=limit,
            max_effort=effort,
            dask_address=dask_address,
            early_abandon=bool(early_abandon),
            progress=bool(progress),
            plot=bool(plot),
            optimizer_settings=dict(optimizer_settings or {}),
            command=command,
            scenario_seeds=seeds,
        )
        return opts if command is not None else replace(opts, command=opts.command_line())

    @property
    def scenario(self) -> str:
        """The run's name for its scenarios: one name, or several joined by "+"."""
        return "+".join(self.scenarios)

    @property
    def run_dir(self) -> Path:
        return Path(self.out_dir) / controller_label(self.controller)

    @property
    def executor(self) -> str:
        # the Evaluator's own choice (no pool is started until it is opened)
        return Evaluator(self.controller, workers=self.workers, dask_address=self.dask_address).kind

    def make_optimizer(self) -> Optimizer:
        """The optimizer of the run; TuningError for settings it does not take."""
        spec = param_spec(self.controller)
        try:
            return make_optimizer(
                self.optimizer,
                spec.lower,
                spec.upper,
                self.population,
                self.seed,
                self.iterations,
                **self.optimizer_settings,
            )
        except TypeError as exc:
            raise TuningError(f"optimizer_settings: {exc}") from exc

    def command_line(self, out_dir: str | None = None) -> str:
        """The ``quadbench tune`` command that reproduces the run (into ``out_dir``)."""
        settings = {
            "controller": self.controller,
            "scenario": scenario_setting(self.scenarios),
            "optimizer": self.optimizer,
            "population": self.population,
            "iterations": self.iterations,
            "seed": self.seed,
            "duration": self.duration,
            "dt": self.dt,
            "max_rotor_speed": self.max_rotor_speed,
            **self._effort_setting(),
        }
        return resume_command(settings, out_dir, self.workers)

    def _effort_setting(self) -> dict[str, Any]:
        # Stored only when set: runs without bounds (or per-scenario seeds) keep the
        # settings they always had.
        out: dict[str, Any] = {} if not self.max_effort else {"max_effort": dict(self.max_effort)}
        if self.scenario_seeds is not None:
            out["scenario_seeds"] = list(self.scenario_seeds)
        return out

    def flights(self) -> tuple[tuple[str, int], ...]:
        """(scenario, engine seed) of every flight a trial's cost sums."""
        seeds = self.scenario_seeds or (self.seed,) * len(self.scenarios)
        return tuple(zip(self.scenarios, seeds))

    def settings(self, opt: Optimizer) -> dict[str, Any]:
        """The settings a checkpoint stores and a resume must match, with the optimizer's
        full settings (its defaults included)."""
        return {
            "controller": self.controller,
            "scenario": scenario_setting(self.scenarios),
            "optimizer": self.optimizer,
            "optimizer_settings": json.loads(json.dumps(opt.settings())),
            "duration": self.duration,
            "dt": self.dt,
            "seed": self.seed,
            "population": self.population,
            "iterations": self.iterations,
            "max_rotor_speed": self.max_rotor_speed,
            **self._effort_setting(),
        }

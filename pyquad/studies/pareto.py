"""``quadbench pareto``: NSGA-II fronts of ITSE against one effort measure (docs/pareto.md).

One controller's gains are searched within its bounds by pymoo's NSGA-II
(``pyquad.optim.nsga``), every generation flown as one batch through the project's
``Evaluator`` (process pool, one process or Dask). The objectives are log10 ITSE and the
effort measure (``pyquad.tuning.effort.measures``: the names and definitions of
``tune --max-effort``); a diverged run is infeasible (violation ``2 - t_end / T`` in [1, 2],
a later divergence ranked ahead) and never enters the front. The front is the
non-dominated set of every stable point evaluated, not only of the last population.
A checkpoint is written after every generation; ``resume`` continues it exactly.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..engine import CONTROLLERS, param_spec, resolve_scenario
from ..fileio import OutputPathError, check_output_dir
from ..names import check_controller, controller_label
from ..optim.nsga import Nsga2, knee_index
from ..parallel import MAX_WORKERS, Evaluator, WorkerError
from ..progress import progress_bar
from ..results.pareto import ParetoFront
from ..tuning.effort import EFFORT_BOUNDS, measures
from ..tuning.errors import CheckpointError, TuningError, TuningInterrupted
from ..tuning.options import (
    MAX_POPULATION,
    MAX_SEED,
    check_choice,
    check_int,
    check_positive,
    check_scenarios,
)
from . import pareto_store as store
from . import pareto_validate

#: Default budget: population x (generations + 1) = 80 x 101 = 8080 evaluations, Table 2's
#: population for a tenth of its iterations (docs/pareto.md gives the wall times).
POPULATION, GENERATIONS = 80, 100
#: How generation 0 starts: the shipped tuned gains and the example gains (those a law
#: has) then uniform points, or uniform points only.
STARTS = ("tuned", "uniform")
#: The largest number of generations a run takes (its archive grows by one population each).
MAX_GENERATIONS = 100_000
#: The most memory a run's archive of every point evaluated may take: it is held, grown by
#: one population a generation and written to the checkpoint after each, about three copies
#: of 8 bytes x (gains + objectives + 2) per evaluation. Population x (generations + 1)
#: beyond it is refused before anything runs (NSGA-II's own arrays are linear in the
#: population, about 0.5 GiB at its maximum, plus 64 MiB for the duplicate check).
MAX_ARCHIVE_BYTES = 4 * 2**30


def archive_bytes(n_params: int, population: int, generations: int, n_obj: int = 2) -> int:
    """The memory (bytes) the archive of a run of these sizes peaks at (see above)."""
    return 3 * 8 * (n_params + n_obj + 2) * population * (generations + 1)


def check_archive(controller: Any, population: int, generations: int) -> None:
    """TuningError naming the sizes when their archive would exceed MAX_ARCHIVE_BYTES."""
    p = len(param_spec(controller).names)
    need = archive_bytes(p, population, generations)
    if need > MAX_ARCHIVE_BYTES:
        most = MAX_ARCHIVE_BYTES // archive_bytes(p, 1, 0)
        raise TuningError(
            f"population x (generations + 1): {population} x {generations + 1} = "
            f"{population * (generations + 1):,} evaluations would need about "
            f"{need / 2**30:,.1f} GiB for the archive of every point; allowed: at most "
            f"{MAX_ARCHIVE_BYTES // 2**30} GiB, {most:,} evaluations for {p} gains"
        )


#: (n x p) gains -> (search objectives n x m, violations n, raw objectives n x m)
Objectives = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class ParetoOptions:
    """A Pareto run's options, all checked (``ParetoOptions.build``)."""

    controller: str
    scenario: str = "nominal"
    effort: str = "peak_tw"
    population: int = POPULATION
    generations: int = GENERATIONS
    seed: int = 0
    workers: int = 2
    dask_address: str | None = None
    out_dir: str = "runs/pareto"
    resume: bool = False
    duration: float = 20.0
    dt: float = 0.001
    progress: bool = True
    start: str = "tuned"  # generation 0: "tuned" (shipped and example gains first) or "uniform"

    @classmethod
    def build(
        cls,
        controller: Any,
        *,
        scenario: str = "nominal",
        effort: str = "peak_tw",
        population: int = POPULATION,
        generations: int = GENERATIONS,
        seed: int = 0,
        workers: int = 2,
        dask_address: str | None = None,
        out_dir: str | Path = "runs/pareto",
        resume: bool = False,
        duration: float | None = None,
        dt: float | None = None,
        progress: bool = True,
        start: str = "tuned",
    ) -> ParetoOptions:
        """Every option checked, in order: TuningError naming the first bad one."""
        try:
            controller = check_controller(controller)
        except ValueError as exc:
            raise TuningError(str(exc)) from None
        if not isinstance(scenario, str):
            raise TuningError(f"scenario: {scenario!r} is not allowed; allowed: one name or file")
        scenario = check_scenarios(scenario)[0]
        effort = check_choice("effort", effort, tuple(EFFORT_BOUNDS))
        start = check_choice("start", start, STARTS)
        population = check_int("population", population, 5, MAX_POPULATION)
        generations = check_int("generations", generations, 0, MAX_GENERATIONS)
        check_archive(controller, population, generations)
        seed = check_int("seed", seed, 0, MAX_SEED)
        workers = check_int("workers", workers, 1, MAX_WORKERS)
        run = resolve_scenario(scenario).data["run"]
        duration = check_positive("duration", run["duration"] if duration is None else duration)
        dt = check_positive("dt", run["dt"] if dt is None else dt)
        if dt > duration:
            raise TuningError(f"dt: {dt!r} is not allowed; allowed: 0 < dt <= duration")
        try:
            check_output_dir(Path(out_dir) / scenario_label(scenario), "out_dir")
        except OutputPathError as exc:
            raise TuningError(str(exc)) from None
        return cls(
            controller, scenario, effort, population, generations, seed, workers,
            dask_address, str(out_dir), bool(resume), duration, dt, bool(progress), start,
        )  # fmt: skip

    @property
    def run_dir(self) -> Path:
        """``out_dir/<scenario>/<controller>``: the fronts of one scenario side by side."""
        label = controller_label(self.controller)
        return Path(self.out_dir) / scenario_label(self.scenario) / label

    def settings(self, opt: Nsga2) -> dict[str, Any]:
        """What a checkpoint stores and a resume must match (all but ``generations``)."""
        return {
            "controller": self.controller,
            "scenario": self.scenario,
            "effort": self.effort,
            "population": self.population,
            "generations": self.generations,
            "seed": self.seed,
            "duration": self.duration,
            "dt": self.dt,
            "start": self.start,
            "nsga2": opt.settings(),
        }

    def command_line(self) -> str:
        """The ``quadbench pareto`` command that reproduces (or resumes) the run."""
        parts = [
            f"quadbench pareto --ctrl {self.controller} --scenario {self.scenario}",
            f"--effort {self.effort} --population {self.population}",
            f"--generations {self.generations} --seed {self.seed} --workers {self.workers}",
        ]
        if self.start != "tuned":
            parts.append(f"--start {self.start}")
        if self.duration != 20.0:
            parts.append(f"--duration {self.duration:g}")
        if self.dt != 0.001:
            parts.append(f"--dt {self.dt:g}")
        return " ".join(parts) + f" --out {self.out_dir}"


class ControllerObjectives:
    """A batch of gains -> (log10 ITSE, log10 effort) to minimise, each run's violation
    (0 stable, ``2 - t_end / T`` diverged) and the raw (ITSE, effort)."""

    def __init__(self, evaluate_batch: Callable[..., Any], effort: str, mass: float, duration):
        self.evaluate_batch, self.effort = evaluate_batch, effort
        self.mass, self.duration = float(mass), float(duration)

    def __call__(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        res = self.evaluate_batch(x)
        effort = np.asarray(measures(res, self.mass)[self.effort], dtype=float)
        cost = np.asarray(res.cost, dtype=float)
        ok = (np.asarray(res.status) == "ok") & np.isfinite(cost) & np.isfinite(effort)
        cv = np.where(ok, 0.0, 2.0 - np.clip(np.asarray(res.t_end) / self.duration, 0, 1))
        raw = np.column_stack([cost, effort])
        return pareto_validate.search_objectives(raw), cv, raw


def initial_gains(controller: str, start: str) -> np.ndarray | None:
    """The rows generation 0 starts with (``start`` "tuned"): the shipped tuned gains of a
    built-in law and the example gains, each if the law has them."""
    if start == "uniform":
        return None
    from ..gains import example_gains
    from ..shipped import shipped_gains_available, tuned_gains

    rows = []
    if controller in CONTROLLERS and shipped_gains_available(controller):
        rows.append(tuned_gains(controller))
    try:
        rows.append(example_gains(controller))
    except ValueError:  # a Python law without defaults
        pass
    return np.array(rows) if rows else None


def front_indices(archive: store.Archive) -> np.ndarray:
    """Archive rows on the front: feasible, non-dominated in the raw objectives, one per
    distinct objective vector, sorted by the second objective (effort)."""
    return pareto_validate.front_indices(archive.f, archive.cv)


def search(
    opt: Nsga2,
    objectives: Objectives,
    generations: int,
    run_dir: Path,
    settings: dict[str, Any],
    state: store.ParetoState,
    *,
    progress: bool = False,
    desc: str = "pareto",
    stop_after: int | None = None,
) -> float:
    """Generations ``opt.generation`` .. ``generations`` (0 is the initial population),
    each asked, evaluated as one batch, told, archived and checkpointed; the run's wall
    time (s, earlier sessions included). ``stop_after`` ends the session after that many
    generations in all (tests of resume)."""
    t0 = time.perf_counter()

    def wall() -> float:
        return state.wall_before + time.perf_counter() - t0

    end = generations + 1 if stop_after is None else min(generations + 1, stop_after)
    bar = progress_bar(generations + 1, desc, "gen", progress, opt.generation)
    try:
        if opt.generation == 0 and not state.history:
            store.save(run_dir, settings, opt, state, wall())  # marks the directory as used
        while opt.generation < end:
            g = opt.generation
            x = opt.ask()
            f, cv, raw = objectives(x)
            opt.tell(f, cv)
            state.archive.add(x, raw, cv, g)
            front = front_indices(state.archive)
            best = float(state.archive.f[front, 0].min()) if len(front) else None
            row = {"generation": g, "evaluations": len(state.archive), "front": len(front)}
            state.history.append({**row, "best_itse": best, "feasible": int(np.sum(cv == 0))})
            store.save(run_dir, settings, opt, state, wall())
            bar.update(1)
            if best is not None:
                bar.set_postfix_str(f"front {len(front)}, best {best:.4g}")
    finally:
        bar.close()
    return wall()


def make_front(
    archive: store.Archive,
    opts: ParetoOptions,
    names: tuple[str, ...],
    wall: float,
    settings: dict[str, Any],
) -> ParetoFront:
    """The run's front (its knee: ``pyquad.optim.nsga.knee_index`` on log10 ITSE, effort)."""
    idx = front_indices(archive)
    f = archive.f[idx]
    knee = knee_index(np.column_stack([np.log10(f[:, 0]), f[:, 1]])) if len(idx) else -1
    return ParetoFront(
        controller=controller_label(opts.controller),
        scenario=scenario_label(opts.scenario),
        effort_name=opts.effort,
        param_names=names,
        gains=archive.x[idx],
        itse=f[:, 0].copy(),
        effort=f[:, 1].copy(),
        knee=knee,
        evaluations=len(archive),
        feasible=int(np.sum(archive.cv == 0)),
        generations=opts.generations,
        population=opts.population,
        seed=opts.seed,
        wall_time=wall,
        settings={**settings, "command": opts.command_line(), **_versions()},
    )


def _versions() -> dict[str, str]:
    from importlib.metadata import version

    from .._core import __version__

    return {"version": __version__, "pymoo": version("pymoo")}


def scenario_label(scenario: str) -> str:
    """A built-in scenario's name, or a scenario file's name without its suffix."""
    return scenario if "/" not in scenario and "." not in scenario else Path(scenario).stem


def pareto(
    controller: Any, *, write: bool = True, figures: bool = True, **options: Any
) -> ParetoFront:
    """One controller's front (``ParetoOptions.build``'s options, checked there); with
    ``write`` its files in ``out_dir/<scenario>/<label>`` (docs/pareto.md), the figure
    only with ``figures``. TuningError for bad options,
    CheckpointError for a refused checkpoint, TuningInterrupted on Ctrl-C."""
    opts = ParetoOptions.build(controller, **options)
    spec = param_spec(opts.controller)
    start = initial_gains(opts.controller, opts.start)
    opt = Nsga2(spec.lower, spec.upper, opts.population, opts.seed, initial=start)
    settings = opts.settings(opt)
    run_dir = opts.run_dir
    if opts.resume:
        searched = pareto_validate.search_objectives
        state = store.resume(run_dir, settings, opt, opts.generations, searched)
    elif store.holds_a_run(run_dir):
        raise CheckpointError(
            f"{run_dir} already holds a Pareto run; pass --resume to continue it, or choose "
            f"another --out (nothing was overwritten)"
        )
    else:
        state = store.ParetoState(store.Archive.empty(len(spec.lower), 2))
    with store.one_writer(run_dir, "Pareto run"):  # one writer; creates run_dir
        mass = resolve_scenario(opts.scenario).data["plant"]["mass"]
        evaluator = Evaluator(
            opts.controller, opts.scenario, opts.duration, opts.dt, opts.seed,
            workers=opts.workers, dask_address=opts.dask_address,
        )  # fmt: skip
        desc = f"{controller_label(opts.controller)} pareto"
        try:
            with evaluator as evaluate_batch:
                objectives = ControllerObjectives(evaluate_batch, opts.effort, mass, opts.duration)
                wall = search(
                    opt, objectives, opts.generations, run_dir, settings, state,
                    progress=opts.progress, desc=desc,
                )  # fmt: skip
        except KeyboardInterrupt as exc:
            cmd = opts.command_line() + " --resume"
            raise TuningInterrupted(
                f"interrupted after {len(state.history)} generations; the checkpoint in {run_dir} "
                f"is valid. Resume with:\n  {cmd}",
                cmd,
                len(state.history),
            ) from exc
        except (WorkerError, OSError) as exc:
            exc.resume_command = opts.command_line() + " --resume"  # type: ignore[attr-defined]
            raise
        front = make_front(state.archive, opts, tuple(spec.names), wall, settings)
        if write:
            from ..render.pareto_tables import write_front

            write_front(front, opts.controller, run_dir, figures=figures)
    return front

"""``quadbench study``: every (controller, optimizer, seed) run through the tuner, recorded in
one SQLite database (``db.py``), resumable and extendable.

Each run is an ordinary tuning run (``tune``'s pieces, one process, serial evaluation) whose
checkpoint lives in a scratch folder next to the database (``DB.runs/``) while it runs; once
it is recorded in the database its folder is removed. Runs are spread over a process pool
(``workers`` processes that die with their parent) or, with ``dask_address``, submitted
whole as tasks to a Dask cluster. A rerun skips the recorded runs and resumes the others
from their checkpoints (CMA-ES and DE cannot resume: they start again, and being seeded they
give the same run).
"""

from __future__ import annotations

import datetime
import shutil
from collections.abc import Callable, Sequence
from concurrent.futures import Future, as_completed
from pathlib import Path
from typing import Any, Union

from ..._core import __version__
from ...engine import param_spec
from ...names import controller_label
from ...optim import OPTIMIZERS
from ...parallel import MAX_WORKERS, WorkerError
from ...pools import SerialExecutor, close_executor, task_executor
from ...progress import progress_bar
from ...tuning import GenerationLoop, TuneOptions
from ...tuning.store import CheckpointStore
from .db import RunRecord, StudyDB, StudyError, one_writer

PathLike = Union[str, Path]

#: The IPOP factor: each CMA-ES restart multiplies the population by it (pycma's incpopsize).
INCPOPSIZE = 2.0
#: The engine every trial is flown by, part of the definition: results of another engine
#: (the scalar one, or a kernel of other numerics) differ in the last bits, which sends a
#: chaotic search elsewhere, so they are never mixed into one database.
ENGINE = "pyquad.evaluate engine='auto': the batched SIMD kernel (x86 targets bit-identical)"
MAX_SEEDS = 10_000


def scratch_dir(db_path: PathLike) -> Path:
    """The folder of the runs in progress: ``DB.runs`` next to the database."""
    p = Path(db_path)
    return p.with_name(p.name + ".runs")


def parse_optimizers(value: str | Sequence[str]) -> tuple[str, ...]:
    """Distinct optimizer names from "fpa-ga,cma" or a sequence; ValueError naming the bad one."""
    names = [n.strip() for n in value.split(",")] if isinstance(value, str) else list(value)
    allowed = ", ".join(OPTIMIZERS)
    if not names or any(not n for n in names):
        raise ValueError(f"optimizers: {value!r} is not allowed; allowed: a list of {allowed}")
    for i, n in enumerate(names):
        if n not in OPTIMIZERS:
            raise ValueError(f"optimizers: unknown name {n!r}; allowed: {allowed}")
        if n in names[:i]:
            raise ValueError(f"optimizers: {n!r} is given twice; allowed: distinct names")
    return tuple(names)


def study_definition(
    controller: str,
    scenario: Any,
    budget: int,
    population: int,
    duration: float | None,
    dt: float | None,
    max_rotor_speed: float | None,
    scratch: Path,
) -> tuple[dict[str, Any], TuneOptions]:
    """The study's definition (what the database matches) and the checked tune options of
    its runs; TuningError or ValueError naming a bad setting."""
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 2 * population:
        raise ValueError(
            f"budget: {budget!r} is not allowed; allowed: an integer >= 2 x population "
            f"({2 * population})"
        )
    if budget % population:
        raise ValueError(
            f"budget: {budget} is not a multiple of the population ({population}); allowed: "
            f"a multiple, so that every optimizer spends exactly the budget"
        )
    opts = TuneOptions.build(
        controller,
        scenario=scenario,
        population=population,
        iterations=budget // population - 1,
        duration=duration,
        dt=dt,
        max_rotor_speed=max_rotor_speed,
        workers=1,
        out_dir=scratch,
        progress=False,
    )
    definition = {
        "scenario": list(opts.scenarios),
        "budget": budget,
        "population": opts.population,
        "duration": opts.duration,
        "dt": opts.dt,
        "max_rotor_speed": opts.max_rotor_speed,
        "cma_restart": "ipop",
        "incpopsize": INCPOPSIZE,
        "evaluation": "one trial flown in every scenario; an early-abandoned trial counts one",
        "engine": ENGINE,
    }
    return definition, opts


def _seed_list(seeds: int | Sequence[int]) -> tuple[int, ...]:
    if isinstance(seeds, bool):
        raise ValueError(f"seeds: {seeds!r} is not allowed; allowed: a count >= 1 or seeds")
    if isinstance(seeds, int):
        if not 1 <= seeds <= MAX_SEEDS:
            raise ValueError(f"seeds: {seeds} is not allowed; allowed: 1 to {MAX_SEEDS}")
        return tuple(range(seeds))
    out = tuple(seeds)
    if not out or any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in out):
        raise ValueError(f"seeds: {seeds!r} is not allowed; allowed: integers >= 0")
    return tuple(sorted(set(out)))


def run_one(spec: dict[str, Any]) -> dict[str, Any]:
    """One study run (a worker's task): the tuner's pieces (``TuneOptions``, the optimizer,
    ``CheckpointStore``, ``GenerationLoop``: ``tune`` without its output files, the database
    holds the result) in its scratch folder, resumed from its checkpoint if one is there;
    the record's fields as plain data."""
    settings = {}
    if spec["optimizer"] == "cma":
        settings = {"restart": "ipop", "incpopsize": INCPOPSIZE, "max_evaluations": spec["budget"]}
    opts = TuneOptions.build(
        spec["controller"],
        scenario=spec["scenario"],
        population=spec["population"],
        iterations=spec["budget"] // spec["population"] - 1,
        seed=spec["seed"],
        workers=1,
        optimizer=spec["optimizer"],
        out_dir=spec["out_dir"],
        duration=spec["duration"],
        dt=spec["dt"],
        max_rotor_speed=spec["max_rotor_speed"],
        progress=False,
        optimizer_settings=settings,
    )
    opt = opts.make_optimizer()
    store = CheckpointStore(opts.run_dir)
    resume = store.holds_a_run()
    if resume and not opt.resumable:
        shutil.rmtree(opts.run_dir)  # started again: seeded, it gives the same run
        resume = False
    state = store.start(opts.settings(opt), opt, resume=resume)
    opts.run_dir.mkdir(parents=True, exist_ok=True)
    loop = GenerationLoop(opts, opt, store, state)
    wall = loop.run()
    c = state.counters
    return {
        "controller": spec["controller"],
        "optimizer": spec["optimizer"],
        "seed": spec["seed"],
        "best_cost": float(opt.best_cost),
        "best_gains": [float(g) for g in opt.best_x],
        "evaluations": int(c["evaluations"]),
        "generations": len(state.history),
        "restarts": int(getattr(opt, "restarts", 0)),
        "diverged": int(c["diverged"]),
        "abandoned": int(c["abandoned"]),
        "wall_time": float(wall),
        "settings": {
            "optimizer_settings": loop.settings["optimizer_settings"],
            "command": opts.command_line(None),  # no --out: the scratch folder is gone
        },
        "history": [
            (int(h["generation"]), int(h["evaluations"]), float(h["best"]), float(h["median"]))
            for h in state.history
        ],
    }


def _record(d: dict[str, Any]) -> RunRecord:
    now = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    return RunRecord(
        **{k: v for k, v in d.items() if k not in ("history", "best_gains")},
        best_gains=tuple(d["best_gains"]),
        package_version=__version__,
        finished=now,
        history=tuple(tuple(h) for h in d["history"]),
    )


def run_study(
    db_path: PathLike,
    controllers: Sequence[str],
    optimizers: str | Sequence[str] = OPTIMIZERS,
    seeds: int | Sequence[int] = 15,
    budget: int = 20_000,
    *,
    population: int = 80,
    scenario: Any = "nominal",
    duration: float | None = None,
    dt: float | None = None,
    max_rotor_speed: float | None = None,
    workers: int = 2,
    dask_address: str | None = None,
    progress: bool = True,
    on_run: Callable[[RunRecord], None] | None = None,
) -> dict[str, int]:
    """Run every missing (controller, optimizer, seed) of the study into ``db_path``.

    Returns {"planned", "done_before", "ran"}. StudyError for a database that is unreadable,
    holds another definition or a value that fails its check (``rows.py``), or is being
    written by another process; TuningError/ValueError for a bad setting; nothing is run
    before every check has passed. Ctrl-C keeps every recorded run and the checkpoints.
    """
    opt_names = parse_optimizers(optimizers)
    seed_list = _seed_list(seeds)
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= MAX_WORKERS:
        raise ValueError(f"workers: {workers!r} is not allowed; allowed: 1 to {MAX_WORKERS}")
    if not controllers:
        raise ValueError("controllers: none given; allowed: one or more controller names")
    scratch = scratch_dir(db_path)
    checked = [
        study_definition(c, scenario, budget, population, duration, dt, max_rotor_speed, scratch)
        for c in controllers
    ]
    definition = checked[0][0]
    # One writer at a time; every recorded run checked before any is trusted as done.
    with one_writer(db_path), StudyDB.open(db_path, definition) as db:
        for _, opts in checked:
            spec = param_spec(opts.controller)
            db.check_bounds(opts.controller, list(spec.lower), list(spec.upper))
        done = {r.key for r in db.runs()}
        # Seed by seed: a study stopped part-way holds whole seeds of every optimizer.
        plan = [
            (opts.controller, o, s) for s in seed_list for _, opts in checked for o in opt_names
        ]
        todo = [k for k in plan if k not in done]
        for key in plan:
            if key in done:  # recorded but its folder not yet removed (killed in between)
                shutil.rmtree(_run_out(scratch, *key), ignore_errors=True)
        specs = [
            {
                "controller": c, "optimizer": o, "seed": s, "budget": budget,
                "population": population, "scenario": list(definition["scenario"]),
                "duration": definition["duration"], "dt": definition["dt"],
                "max_rotor_speed": definition["max_rotor_speed"],
                "out_dir": str(_run_out(scratch, c, o, s)),
            }
            for c, o, s in todo
        ]  # fmt: skip
        bar = progress_bar(len(plan), "study", "run", progress, len(plan) - len(todo))
        _run_all(db, specs, workers, dask_address, bar, on_run)
        if scratch.is_dir() and not any(scratch.iterdir()):
            scratch.rmdir()  # still under the lock: no other writer's runs are in it
    return {"planned": len(plan), "done_before": len(plan) - len(todo), "ran": len(todo)}


def _run_out(scratch: Path, controller: str, optimizer: str, seed: int) -> Path:
    return scratch / f"{controller_label(controller)}-{optimizer}-seed{seed}"


def _run_all(db, specs, workers, dask_address, bar, on_run) -> None:
    if not specs:
        bar.close()
        return

    def record(f: Future, spec: dict) -> None:
        try:
            rec = _record(f.result())
        except Exception as exc:
            if type(exc).__name__ in {"BrokenProcessPool", "KilledWorker"}:
                raise WorkerError(
                    f"study: a worker died running {spec['controller']} {spec['optimizer']} "
                    f"seed {spec['seed']}; rerun the same command to go on"
                ) from exc
            raise
        db.add_run(rec)
        shutil.rmtree(spec["out_dir"], ignore_errors=True)
        bar.update(1)
        bar.set_postfix_str(f"{rec.optimizer} seed {rec.seed}: {rec.best_cost:.5g}")
        if on_run is not None:
            on_run(rec)

    pool, client = task_executor(min(workers, len(specs)), dask_address)
    cancel = True
    try:
        if isinstance(pool, SerialExecutor):  # one by one, each recorded as it ends
            for s in specs:
                record(pool.submit(run_one, s), s)
        else:
            futures: dict[Future, dict] = {pool.submit(run_one, s): s for s in specs}
            for f in as_completed(futures):
                record(f, futures[f])
        cancel = False
    finally:
        bar.close()
        close_executor(pool, client, cancel)


__all__ = ["StudyError", "parse_optimizers", "run_one", "run_study", "scratch_dir"]

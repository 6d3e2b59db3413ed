"""``quadbench league``: every (law, tuner seed) tuned under a protocol, then flown on every
held-out test flight, recorded in one SQLite database (``store.py``), resumable and
extendable.

Each tuning is an ordinary tuning run (``tune``'s pieces in one process: ``TuneOptions``
with the protocol's training flights, the optimizer, ``CheckpointStore`` and
``GenerationLoop``) whose checkpoint lives in ``DB.runs/`` while it runs (written at most
once a second, so a kill loses at most that second). Its best gains are then flown on
every test flight the database lacks (``flights.py``), and the tuning and its flights are
recorded in one transaction. Tasks go to a process pool (``workers``) or, with
``dask_address``, to a Dask cluster. A rerun skips what is recorded, resumes what is not,
and flies tests added to the protocol on the tunings already recorded.
"""

from __future__ import annotations

import datetime
import hashlib
import os
import shutil
from collections.abc import Callable, Sequence
from concurrent.futures import Future, as_completed
from pathlib import Path
from typing import Any, Union

from .._core import __version__
from ..engine import CONTROLLERS, param_spec
from ..names import controller_label
from ..parallel import MAX_WORKERS, WorkerError
from ..pools import SerialExecutor, close_executor, task_executor
from ..progress import progress_bar
from .flights import flight_row, fly, step_time_us
from .protocol import Protocol, load_protocol, scenario_digest
from .store import FlightRow, LeagueDB, LeagueError, Tuning, one_writer

PathLike = Union[str, Path]

#: What every tuning and flight is flown by: part of the definition (a database of another
#: engine is refused, as the optimizer study's is).
ENGINE = (
    "tuning: pyquad.evaluate engine='auto' (the batched SIMD kernel where the law and plant "
    "have one, x86 targets bit-identical); test flights: pyquad.simulate (scalar)"
)
#: ``--budget quick``: a smoke run of the same protocol (docs/league.md).
QUICK = {"budget": 800, "population": 40, "tuner_seeds": 3, "test_seeds": 2}
BUDGETS = ("full", "quick")


def scratch_dir(db_path: PathLike) -> Path:
    p = Path(db_path)
    return p.with_name(p.name + ".runs")


def league_protocol(protocol: PathLike | Protocol, budget: str = "full") -> Protocol:
    """The protocol (a name, a file or a Protocol) at ``budget`` ("full": as written,
    "quick": ``QUICK``'s settings)."""
    p = protocol if isinstance(protocol, Protocol) else load_protocol(protocol)
    if budget not in BUDGETS:
        raise ValueError(f"budget: {budget!r} is not allowed; allowed: {', '.join(BUDGETS)}")
    if budget == "quick":
        p = p.with_budget(**QUICK)
    return p


def definition(p: Protocol, budget: str) -> dict[str, Any]:
    return {**p.definition(), "budget_name": budget, "engine": ENGINE}


def law_source(law: str) -> str:
    """A law's source: "built-in", or its Python (or C++ plugin) file and the SHA-256 of its
    bytes (a law edited since its tunings were recorded is refused: its results would no
    longer be its own)."""
    if law in CONTROLLERS:
        return "built-in"
    path = Path(law.rsplit(":", 1)[0])
    try:
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError as exc:
        raise ValueError(f"ctrl: cannot read {str(path)!r} ({exc.strerror})") from None
    kind = "plugin file" if path.suffix == ".so" else "python file"
    return f"{kind} {path.name} sha256 {digest}"


def _stored_scenario(scenario: str, db_path: PathLike) -> str:
    """How the tests table names a scenario: a built-in's name, or a file's path relative to
    the database's folder (the report flies it again from there; no machine's path is kept
    in a database that may be shared)."""
    if "/" not in scenario and not scenario.endswith(".toml"):
        return scenario
    return os.path.relpath(scenario, Path(db_path).resolve().parent)


def tune_one(spec: dict[str, Any]) -> dict[str, Any]:
    """A worker's task: the tuning (resumed from its checkpoint if one is there; skipped if
    ``spec['gains']`` is given), then the listed test flights; plain data back."""
    from ..tuning import GenerationLoop, TuneOptions
    from ..tuning.store import CheckpointStore

    tuning = None
    gains = spec["gains"]
    if gains is None:
        pairs = spec["training"]
        opts = TuneOptions.build(
            spec["law"],
            scenario=[s for s, _ in pairs],
            scenario_seeds=[k for _, k in pairs],
            population=spec["population"],
            iterations=spec["budget"] // spec["population"] - 1,
            seed=spec["tuner_seed"],
            workers=1,
            optimizer=spec["optimizer"],
            out_dir=spec["out_dir"],
            max_effort=spec["max_effort"],
            progress=False,
        )
        opt = opts.make_optimizer()
        store = CheckpointStore(opts.run_dir)
        resume = store.holds_a_run()
        if resume and not opt.resumable:
            shutil.rmtree(opts.run_dir)  # seeded: started again, it gives the same run
            resume = False
        state = store.start(opts.settings(opt), opt, resume=resume)
        opts.run_dir.mkdir(parents=True, exist_ok=True)
        wall = GenerationLoop(opts, opt, store, state).run()
        gains = [float(g) for g in opt.best_x]
        first = pairs[0]
        tuning = {
            "law": spec["law"],
            "tuner_seed": spec["tuner_seed"],
            "train_cost": float(opt.best_cost) / len(pairs),
            "gains": tuple(gains),
            "evaluations": int(state.counters["evaluations"]),
            "generations": len(state.history),
            "wall_time": float(wall),
            "step_us": step_time_us(spec["law"], gains, first[0], first[1]),
        }
    flights = [
        (test, seed, fly(spec["law"], gains, scenario, seed, spec["failure_error"]))
        for test, scenario, seed in spec["flights"]
    ]
    return {"tuning": tuning, "flights": flights}


def run_league(
    db_path: PathLike,
    laws: Sequence[str],
    protocol: PathLike | Protocol = "realistic",
    *,
    budget: str = "full",
    workers: int = 2,
    dask_address: str | None = None,
    progress: bool = True,
    on_task: Callable[[dict], None] | None = None,
) -> dict[str, int]:
    """Tune and test every (law, tuner seed) the database lacks; {"planned", "done_before",
    "ran"} (tunings). Everything is checked (protocol, laws, database) before anything runs.
    Ctrl-C keeps every recorded tuning and the checkpoints of those in flight."""
    p = league_protocol(protocol, budget)
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= MAX_WORKERS:
        raise ValueError(f"workers: {workers!r} is not allowed; allowed: 1 to {MAX_WORKERS}")
    if not laws:
        raise ValueError("ctrl: no law given; allowed: one or more law names, or all")
    if len(set(laws)) != len(laws):
        raise ValueError(f"ctrl: a law is given twice in {list(laws)!r}; allowed: distinct laws")
    specs = {law: param_spec(law) for law in laws}  # an unknown law: ValueError naming it
    sources = {law: law_source(law) for law in laws}
    scratch = scratch_dir(db_path)
    with one_writer(db_path), LeagueDB.open(db_path, definition(p, budget)) as db:
        for law in laws:
            db.check_law(law, sources[law], list(specs[law].lower), list(specs[law].upper))
        db.set_provenance("protocol_sha256", p.text_digest)
        db.set_provenance("protocol_source", Path(p.source).name)
        for t in p.tests:  # a built-in's name, or a file's path from the database's folder
            db.check_test(t.name, _stored_scenario(t.flight.scenario, db_path),
                          scenario_digest(t.flight.scenario), t.training_flight)  # fmt: skip
        tuned = {(t.law, t.tuner_seed): t for t in db.tunings()}
        _, flown = db.done()
        tasks = []
        for seed in p.tuner_seeds:  # seed by seed: a league stopped part-way holds whole seeds
            for law in laws:
                missing = [
                    (t.name, t.flight.scenario, s)
                    for t in p.tests
                    for s in t.flight.seeds
                    if (law, seed, t.name, s) not in flown
                ]
                done = tuned.get((law, seed))
                if done is not None and not missing:
                    continue
                tasks.append({
                    "law": law, "tuner_seed": seed, "training": list(p.training_pairs()),
                    "population": p.population, "budget": p.budget, "optimizer": p.optimizer,
                    "max_effort": None if not p.max_effort else dict(p.max_effort),
                    "out_dir": str(scratch / f"{controller_label(law)}-seed{seed}"),
                    "gains": None if done is None else list(done.gains),
                    "failure_error": p.failure_error, "flights": missing,
                })  # fmt: skip
        planned = len(p.tuner_seeds) * len(laws)
        todo = sum(1 for t in tasks if t["gains"] is None)
        bar = progress_bar(len(tasks), "league", "tuning", progress)
        _run_all(db, tasks, workers, dask_address, bar, on_task)
        if scratch.is_dir() and not any(scratch.iterdir()):
            scratch.rmdir()
    return {"planned": planned, "done_before": planned - todo, "ran": todo}


def _record(db: LeagueDB, spec: dict, result: dict) -> Tuning | None:
    now = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    t = result["tuning"]
    tuning = None if t is None else Tuning(**t, package_version=__version__, finished=now)
    rows: list[FlightRow] = [
        flight_row(spec["law"], spec["tuner_seed"], test, seed, d)
        for test, seed, d in result["flights"]
    ]
    db.add(tuning, rows)
    return tuning


def _run_all(db, tasks, workers, dask_address, bar, on_task) -> None:
    if not tasks:
        bar.close()
        return

    def record(f: Future, spec: dict) -> None:
        try:
            result = f.result()
        except Exception as exc:
            if type(exc).__name__ in {"BrokenProcessPool", "KilledWorker"}:
                raise WorkerError(
                    f"league: a worker died tuning {spec['law']} seed {spec['tuner_seed']}; "
                    "rerun the same command to go on"
                ) from exc
            raise
        tuning = _record(db, spec, result)
        shutil.rmtree(spec["out_dir"], ignore_errors=True)
        bar.update(1)
        if tuning is not None:
            bar.set_postfix_str(
                f"{controller_label(spec['law'])} seed {spec['tuner_seed']}: "
                f"train {tuning.train_cost:.4g}"
            )
        if on_task is not None:
            on_task(result)

    pool, client = task_executor(min(workers, len(tasks)), dask_address)
    cancel = True
    try:
        if isinstance(pool, SerialExecutor):
            for s in tasks:
                record(pool.submit(tune_one, s), s)
        else:
            futures: dict[Future, dict] = {pool.submit(tune_one, s): s for s in tasks}
            for f in as_completed(futures):
                record(f, futures[f])
        cancel = False
    finally:
        bar.close()
        close_executor(pool, client, cancel)


__all__ = ["LeagueError", "run_league", "league_protocol", "scratch_dir", "tune_one"]

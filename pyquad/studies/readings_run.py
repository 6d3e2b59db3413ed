"""``run_readings``: Tables 3 and 4, tuning included, under each reading of ``readings``.

For each reading: its two scenario files in ``OUT/readings/NAME/`` (or the built-in
names for the baseline, whose files are the shipped ones), every law tuned on its nominal
scenario by ``tune`` (a normal tuning run, checkpointed, in ``OUT/readings/OWNER/<law>/``,
OWNER the first reading of the table whose nominal scenario flies the same runs, so a
reading that changes only the disturbance reuses the baseline's tuning), then the tuned
gains flown in its robust scenario over the seeds on the ``Evaluator``, and
``OUT/readings/NAME/reading.json``. A reading whose ``reading.json`` was made with the
same settings is skipped on a rerun; a finished tuning is never run again; an
interrupted one continues with ``resume``.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..engine import CONTROLLERS
from ..fileio import OutputPathError, atomic_write_bytes, check_output_dir
from ..gains_sets import PathLike
from ..names import check_controllers, controller_label
from ..parallel import Evaluator
from ..progress import progress_bar
from ..results import Budget, get_budget
from ..safe_read import MAX_SCENARIO_BYTES, read_text
from ..tuning import CheckpointStore, TuneOptions, tune
from ..tuning.errors import CheckpointError
from ..tuning.store import one_writer
from .montecarlo import seed_list
from .readings import (
    BASELINE,
    READINGS,
    Reading,
    check_readings,
    scenario_toml,
    tuning_owner,
)
from .readings_agreement import LawReading, ReadingResult
from .readings_store import load_reading, save_reading, verified_gains

#: Disturbance seeds 0..K-1 of every robust verdict.
DEFAULT_READING_SEEDS = 10
RESULT_FILE = "reading.json"


@dataclass(frozen=True)
class ReadingsResult:
    """What ``run_readings`` returns: one result per reading, in the table's order."""

    out_dir: Path
    budget: Budget
    seeds: tuple[int, ...]
    controllers: tuple[str, ...]
    results: tuple[ReadingResult, ...]
    wall_time: float
    skipped: tuple[str, ...]  # readings whose reading.json was reused
    tunings_run: int  # tuning runs started or resumed in this session
    command: str | None = None

    def __repr__(self) -> str:
        return (
            f"ReadingsResult({len(self.results)} readings, {self.budget!r}, "
            f"{self.wall_time:.0f} s, {self.out_dir})"
        )


@dataclass(frozen=True)
class _Plan:
    """Where one reading's files go and which scenarios it flies."""

    reading: Reading
    folder: Path  # OUT/readings/NAME
    tune_dir: Path  # OUT/readings/OWNER: the tune runs' --out
    nominal: str  # a built-in name or a scenario file's path
    robust: str


def _scenario_file(reading: Reading, which: str, folder: Path) -> str:
    """The built-in name for the baseline, else the reading's file (written if missing;
    ValueError if one is there with other content, so a checkpoint never resumes on a
    scenario it was not made on)."""
    if reading.name == BASELINE:
        return which
    text = scenario_toml(reading, which)
    path = folder / f"{which}.toml"
    if path.exists():
        try:
            same = read_text(path, what="scenario file", max_bytes=MAX_SCENARIO_BYTES) == text
        except ValueError:  # FileReadError: not a regular file, too big, not UTF-8
            same = False
        if not same:
            raise ValueError(
                f"{path}: not reading {reading.name!r}'s {which} scenario (edited, or made by "
                f"another quadbench); remove it with its folder, or use another --out"
            )
        return str(path.resolve())
    folder.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, text.encode())
    return str(path.resolve())


def _plans(readings: Sequence[Reading], out: Path) -> list[_Plan]:
    plans = []
    for r in readings:
        owner = tuning_owner(r)
        folder = out / "readings" / r.name
        own = out / "readings" / owner.name
        plans.append(
            _Plan(
                r,
                folder,
                own,
                _scenario_file(owner, "nominal", own),
                _scenario_file(r, "robust", folder),
            )
        )
    return plans


def _tune_kw(plan: _Plan, b: Budget, settings: dict[str, Any]) -> dict[str, Any]:
    r = plan.reading
    return dict(
        scenario=plan.nominal,
        population=b.population,
        iterations=b.iterations,
        out_dir=str(plan.tune_dir),
        duration=float(r.duration),
        dt=0.001,
        max_rotor_speed=r.rotor_limit,
        **settings,
    )


def tuning_state(controller: str, **tune_kw: Any) -> str:
    """ "done" (finished: gains.json and a checkpoint of every generation), "partial" (a
    checkpoint to resume) or "none", after checking every option and, if there is one,
    the checkpoint against them (TuningError, CheckpointError)."""
    return _tuning(controller, **tune_kw)[0]


def _tuning(controller: str, **tune_kw: Any) -> tuple[str, TuneOptions, Any]:
    """``tuning_state``, the checked options and the optimizer (holding the checkpoint's
    state if there is one)."""
    opts = TuneOptions.build(controller, **{**tune_kw, "resume": False})
    opt = opts.make_optimizer()
    store = CheckpointStore(opts.run_dir)
    if not store.holds_a_run():
        return "none", opts, opt
    store.resume(opts.settings(opt), opt)
    done = opt.generation >= opts.iterations + 1
    state = "done" if done and (opts.run_dir / "gains.json").is_file() else "partial"
    return state, opts, opt


def _check_tunings(plans: Sequence[_Plan], ctrls, b: Budget, settings, resume: bool) -> int:
    """Every tuning's options and checkpoint checked before the first one runs; the
    number of tunings that will run. CheckpointError for an interrupted one without
    ``resume``."""
    seen: dict[tuple[Path, str], str] = {}
    for p in plans:
        for c in ctrls:
            key = (p.tune_dir, c)
            if key in seen:
                continue
            seen[key] = tuning_state(c, **_tune_kw(p, b, settings))
            if seen[key] == "partial" and not resume:
                run_dir = p.tune_dir / controller_label(c)
                raise CheckpointError(
                    f"{run_dir} holds an interrupted tuning run; pass --resume to continue "
                    f"it, or choose another --out (nothing was overwritten)"
                )
    return sum(1 for s in seen.values() if s != "done")


def _tuned(c: str, p: _Plan, b: Budget, settings, resume: bool, log) -> tuple[dict, Any, int]:
    """The gains.json of law ``c``'s tuning under ``p`` (tuned now unless finished) and its
    gains, verified against the run's checkpoint (``readings_store.verified_gains``), and
    how many tuning runs that started (0 or 1)."""
    kw = _tune_kw(p, b, settings)
    run_dir = p.tune_dir / controller_label(c)
    ran = 0
    if tuning_state(c, **kw) != "done":
        log(f"tuning {c} for {p.tune_dir.name}: {b.population} x {b.iterations}")
        tr = tune(c, **{**kw, "resume": resume and CheckpointStore(run_dir).holds_a_run()})
        log(f"tuned {c} for {p.tune_dir.name}: ITSE {tr.best_itse:.6g} in {tr.wall_time:.1f} s")
        ran = 1
    state, opts, opt = _tuning(c, **kw)
    if state != "done":
        raise CheckpointError(f"{run_dir}: the tuning run did not finish; rerun with --resume")
    doc, gains = verified_gains(run_dir, opts, opt)
    return doc, gains, ran


def robust_runs(
    controller: str,
    gains: np.ndarray,
    scenario: str,
    seeds: Sequence[int],
    duration: float,
    *,
    workers: int = 2,
    dask_address: str | None = None,
    max_rotor_speed: float | None = None,
) -> tuple[tuple[float, ...], tuple[str, ...]]:
    """ITSE and status of ``gains`` in ``scenario`` for every seed, on the Evaluator."""
    itse, status = [], []
    with Evaluator(
        controller,
        scenario,
        duration,
        0.001,
        0,
        workers=workers,
        dask_address=dask_address,
        max_rotor_speed=max_rotor_speed,
    ) as ev:
        # every seed one row (of its own seed), side by side in the batched engine
        seeds = [int(s) for s in seeds]
        if seeds:
            k = len(seeds)
            r = ev.each(np.repeat(gains[None, :], k, axis=0), [scenario] * k, seeds)
            itse = [float(v) for v in r.itse]
            status = ["ok" if st == "ok" else "diverged" for st in r.status]
    return tuple(itse), tuple(status)


def _key(r: Reading, b: Budget, ctrls, seeds, settings) -> dict[str, Any]:
    """What a reading.json must have been made with to be reused."""
    return {
        "reading": {k: v for k, v in r.as_dict().items() if k != "text"},
        "population": b.population,
        "iterations": b.iterations,
        "seed": settings["seed"],
        "optimizer": settings["optimizer"],
        "seeds": list(seeds),
        "controllers": list(ctrls),
    }


def _cached(path: Path, key: dict[str, Any], reading: Reading, log) -> ReadingResult | None:
    """The reading's earlier result if ``path`` holds one made with ``key`` that passes
    every check (``readings_store.load_reading``); None otherwise, logging why a file that
    is there was refused (the reading is then made again)."""
    try:
        return load_reading(path, key, reading, f"readings/{tuning_owner(reading).name}")
    except CheckpointError as exc:
        log(str(exc))
        return None


def _one_reading(p: _Plan, out: Path, ctrls, b, seeds, settings, ev_kw, resume, log):
    t0 = time.perf_counter()
    laws, ran = [], 0
    for c in ctrls:
        doc, gains, n = _tuned(c, p, b, settings, resume, log)
        ran += n
        gfile = p.tune_dir / controller_label(c) / "gains.json"
        itse, status = robust_runs(
            c, gains, p.robust, seeds, p.reading.duration, max_rotor_speed=p.reading.rotor_limit,
            **ev_kw,
        )  # fmt: skip
        laws.append(
            LawReading(
                c,
                float(doc["itse"]),
                "ok" if doc.get("status") == "ok" else "diverged",
                tuple(seeds),
                itse,
                status,
                float(doc.get("wall_time", 0.0)),
                gfile.relative_to(out).as_posix(),
            )
        )
    tuned_in = p.tune_dir.relative_to(out).as_posix()
    return ReadingResult(p.reading, tuple(laws), tuned_in, time.perf_counter() - t0), ran


def _with_earlier(results, skipped, asked, out: Path, b, ctrls, seeds, settings, log):
    """``results`` and the readings not asked for that an earlier run left in ``out`` with
    the same settings, in the table's order: the tables cover everything done there."""
    by_name = {r.reading.name: r for r in results}
    for r in READINGS:
        if r in asked:
            continue
        key = _key(r, b, ctrls, seeds, settings)
        done = _cached(out / "readings" / r.name / RESULT_FILE, key, r, log)
        if done is not None:
            by_name[r.name] = done
            skipped = (*skipped, r.name)
    order = {r.name: i for i, r in enumerate(READINGS)}
    return sorted(by_name.values(), key=lambda x: order.get(x.reading.name, len(order))), skipped


def run_readings(
    readings: Iterable[str] | None = None,
    budget: str | Budget = "quick",
    out_dir: PathLike = "readings",
    *,
    controllers: Iterable[str] = CONTROLLERS,
    seed: int = 0,
    seeds: int | Sequence[int] = DEFAULT_READING_SEEDS,
    workers: int = 2,
    dask_address: str | None = None,
    optimizer: str = "fpa-ga",
    resume: bool = False,
    progress: bool = True,
    command: str | None = None,
    log: Callable[[str], None] = print,
) -> ReadingsResult:
    """Tables 3 and 4 under each reading (all by default): tune every law on the
    reading's nominal scenario with ``budget`` (``tune``), fly the tuned gains in its
    robust scenario for every seed, compare with the paper (``readings_agreement``) and
    write ``OUT/readings/NAME/reading.json``; the tables are written by
    ``readings_tables.write_readings``. Every option and checkpoint is checked before
    the first tuning (ValueError, TuningError, CheckpointError)."""
    rs = check_readings(readings)
    ctrls = check_controllers(controllers)
    b = get_budget(budget)
    seeds = seed_list(seeds)
    out = Path(out_dir)
    try:
        check_output_dir(out, "out_dir")
    except OutputPathError as exc:
        raise ValueError(str(exc)) from None
    t0 = time.perf_counter()
    settings = dict(seed=seed, workers=workers, optimizer=optimizer, progress=progress)
    settings["dask_address"] = dask_address
    # A robust run is a one-row batch per seed, which one worker flies as fast as a pool
    # could; a local pool would only add its start-up (seconds) per law and reading.
    ev_kw = dict(workers=1, dask_address=dask_address)
    with one_writer(out, "readings folder"):  # one writer at a time (flock)
        plans = _plans(rs, out)
        cached = {
            p.reading.name: _cached(
                p.folder / RESULT_FILE, _key(p.reading, b, ctrls, seeds, settings), p.reading, log
            )
            for p in plans
        }
        todo = [p for p in plans if cached[p.reading.name] is None]
        _check_tunings(todo, ctrls, b, settings, resume)
        results, skipped, ran = [], [], 0
        bar = progress_bar(len(plans), "readings", "reading", progress)
        try:
            for p in plans:
                key = _key(p.reading, b, ctrls, seeds, settings)
                done = cached[p.reading.name]
                if done is not None:
                    skipped.append(p.reading.name)
                    log(f"reading {p.reading.name}: done before, skipped")
                else:
                    done, n = _one_reading(p, out, ctrls, b, seeds, settings, ev_kw, resume, log)
                    ran += n
                    save_reading(p.folder / RESULT_FILE, key, done)
                    a = done.agreement
                    log(
                        f"reading {p.reading.name}: Table 3 pairs {a.pairs}/{a.pairs_total}, "
                        f"Table 4 verdicts {a.verdicts}/{a.verdicts_total} ({done.wall_time:.0f} s)"
                    )
                results.append(done)
                bar.update(1)
        finally:
            bar.close()
    results, skipped = _with_earlier(results, skipped, rs, out, b, ctrls, seeds, settings, log)
    wall = time.perf_counter() - t0
    return ReadingsResult(out, b, seeds, ctrls, tuple(results), wall, tuple(skipped), ran, command)

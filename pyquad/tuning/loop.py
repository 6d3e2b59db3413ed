"""The tuning loop: an optimizer's generations evaluated in parallel, checkpointed, resumable.

``tune`` writes into ``out_dir/controller``:

- ``gains.json``: the best gains, loadable by ``quadbench simulate --gains``, with provenance;
- ``history.csv``: generation, evaluations, best and median cost of the population;
- ``convergence.png`` (with ``plot``): best and median cost against evaluations (log scale);
- ``metadata.json``: seed, budget, optimizer settings, version, wall time, speed figures;
- ``checkpoint.json`` + ``checkpoint.npz``: the state after the last full generation
  (JSON with the RNG state, arrays in npz; never pickle), written atomically at most once
  a second and at every stop (``GenerationLoop``).

Generation 0 is the initial population; generations 1..iterations cost ``population``
evaluations each, so a full run costs (iterations + 1) x population evaluations.

Several scenarios (``scenario=("nominal", "robust")``) are tuned at once by summing their
costs, a diverged scenario counting ``k * stable_itse_bound(duration) * (2 - t_end / T)`` for
k scenarios (docs/tuning.md, "Several scenarios at once"); an evaluation is then one trial
flown in every scenario it still needs.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..engine import resolve_scenario, stable_itse_bound
from ..optim import Optimizer
from ..parallel import Evaluator, WorkerError
from ..progress import progress_bar
from .cost import evaluate_generation
from .errors import TuningInterrupted
from .options import TuneOptions
from .outputs import write_outputs
from .store import CheckpointStore, RunState, one_writer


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


class GenerationLoop:
    """Runs ``opt``'s generations up to ``opts.iterations``, checkpointing ``state`` into
    ``store``; ``callback(row)`` follows each generation.

    The state after every generation is snapshotted in memory (a copy, cheap) and written
    at most every ``checkpoint_every`` seconds, and always when the run ends, stops with an
    error or is interrupted (Ctrl-C, a callback's KeyboardInterrupt): a resume always
    starts from the last completed generation, except after a kill (SIGKILL, power loss),
    which loses at most ``checkpoint_every`` seconds of work. A checkpoint's cost grows
    with the history (the JSON holds it all, about 5 ms at 1000 generations), which
    writing one per generation made a third of a paper-budget BSC tune.
    """

    #: Seconds between two checkpoint writes (0: after every generation).
    checkpoint_every = 1.0

    def __init__(
        self,
        opts: TuneOptions,
        opt: Optimizer,
        store: CheckpointStore,
        state: RunState,
        callback: Callable[[dict], None] | None = None,
    ) -> None:
        self.opts, self.opt, self.store, self.state = opts, opt, store, state
        self.callback = callback
        self.settings = opts.settings(opt)
        self.bound = stable_itse_bound(opts.duration)
        # Effort bounds are judged against each scenario's own plant (its weight).
        self.masses = tuple(resolve_scenario(name).data["plant"]["mass"] for name in opts.scenarios)
        self.full_steps = int(round(opts.duration / opts.dt))
        self.t0 = time.perf_counter()
        self.session_evals = 0
        self.bar: Any = None  # the progress bar while ``run`` runs
        self._pending: tuple | None = None  # the snapshot not yet written
        self._written = -math.inf  # time.monotonic() of the last write

    def wall_time(self) -> float:
        """Seconds of the whole run, earlier sessions of a resumed run included."""
        return self.state.wall_before + time.perf_counter() - self.t0

    def checkpoint(self, force: bool = True) -> None:
        """Snapshot the state; write it now if ``force`` or if ``checkpoint_every`` seconds
        have passed since the last write."""
        self._pending = self.store.snapshot(self.settings, self.opt, self.state, self.wall_time())
        if force or time.monotonic() - self._written >= self.checkpoint_every:
            self.flush()

    def flush(self) -> None:
        """Write the snapshot not yet written, if any."""
        if self._pending is not None:
            self.store.write(*self._pending)
            self._pending = None
            self._written = time.monotonic()

    def _evaluator(self) -> Evaluator:
        o = self.opts
        return Evaluator(
            o.controller,
            o.scenarios[0],
            o.duration,
            o.dt,
            o.seed,
            workers=o.workers,
            dask_address=o.dask_address,
            max_rotor_speed=o.max_rotor_speed,
        )

    def step(self, evaluate_batch: Callable[..., Any]) -> bool:
        """One generation: ask, evaluate, tell, record, checkpoint. False if the optimizer
        stopped by itself (scipy's DE) and no generation was run."""
        opt, state = self.opt, self.state
        batch = opt.ask()
        if batch is None:
            return False
        parent = batch.parent_cost if self.opts.early_abandon else None

        def flight(x: np.ndarray, thresholds: Any, pair: tuple[str, int]) -> Any:
            return evaluate_batch(x, thresholds, pair[0], pair[1])

        cost = evaluate_generation(
            flight,
            batch.x,
            self.opts.flights(),
            parent,
            self.bound,
            self.full_steps,
            state.counters,
            dict(self.opts.max_effort) if self.opts.max_effort else None,
            self.masses,
        )
        opt.tell(cost)
        n = len(batch)
        state.counters["evaluations"] += n
        self.session_evals += n
        row = {
            "generation": opt.generation - 1,
            "evaluations": state.counters["evaluations"],
            "best": float(opt.best_cost),
            "median": float(np.median(opt.population_cost())),
        }
        state.history.append(row)
        self.checkpoint(force=False)
        if self.bar is not None:
            elapsed = time.perf_counter() - self.t0
            self.bar.set_postfix_str(
                f"best {opt.best_cost:.5g}, {self.session_evals / max(elapsed, 1e-9):.0f} evals/s"
            )
            self.bar.update(1)
        if self.callback is not None:
            self.callback(dict(row))
        return True

    def run(self) -> float:
        """All remaining generations; the run's wall time (s). Ctrl-C raises
        TuningInterrupted with the command that resumes."""
        o, opt = self.opts, self.opt
        self.bar = progress_bar(
            o.iterations + 1, f"{o.controller} {o.optimizer}", "gen", o.progress, opt.generation
        )
        try:
            with self._evaluator() as evaluate_batch:
                try:
                    if not self.state.history:
                        self.checkpoint()
                    while opt.generation < o.iterations + 1 and self.step(evaluate_batch):
                        pass
                except BaseException:
                    self._flush_quietly()
                    raise
                else:
                    self.flush()
                finally:
                    close = getattr(opt, "close", None)
                    if close is not None:
                        close()
        except KeyboardInterrupt as exc:
            self.bar.close()
            raise self._interrupted() from exc
        except BaseException:
            self.bar.close()
            raise
        self.bar.close()
        return self.wall_time()

    def _flush_quietly(self) -> None:
        """Write the last completed generation's snapshot as the run stops with an
        exception; a failed write does not hide that exception (the old checkpoint stays)."""
        try:
            self.flush()
        except Exception:  # the run's own exception is the one to report
            pass

    def _interrupted(self) -> TuningInterrupted:
        o = self.opts
        cmd = o.command_line(o.out_dir) + " --resume"
        done = len(self.state.history)
        if self.opt.resumable:
            msg = (
                f"interrupted after {max(done - 1, 0)} of {o.iterations} iterations; the "
                f"checkpoint in {o.run_dir} is valid. Resume with:\n  {cmd}"
            )
        else:
            msg = (
                f"interrupted; optimizer {o.optimizer!r} cannot resume, rerun it into another --out"
            )
        return TuningInterrupted(msg, cmd, done)


def tune(
    controller: str,
    *,
    callback: Callable[[dict], None] | None = None,
    **options: Any,
) -> TuneResult:
    """Tune ``controller``'s gains by minimising the ITSE of its scenario (Table 2 defaults).

    ``options`` are those of ``TuneOptions.build``, checked there, with the same names and
    defaults: scenario, population (80), iterations (1000), seed, workers (2), optimizer
    ("fpa-ga"), out_dir ("runs"), resume, duration and dt (the scenario's), max_rotor_speed,
    max_effort, dask_address, early_abandon, progress, plot (write convergence.png; off),
    optimizer_settings, command.

    ``scenario`` is a name, a file or a sequence of distinct ones: several are tuned at once
    by minimising the sum of their costs, each flown with the run's seed; a diverged scenario
    counts ``k * stable_itse_bound(duration) * (2 - t_end / T)`` (k scenarios), so any
    divergence costs more than every candidate stable in all of them. ``early_abandon``
    stops a trial once its running ITSE exceeds its parent's (it would be rejected anyway),
    which changes no result. ``max_rotor_speed`` (rad/s, None for no limit) limits the rotors
    of every evaluation and of the final check run, as in ``pyquad.evaluate``. ``max_effort``
    ({name: bound} or "peak_tw=3,...", names in ``pyquad.tuning.effort.EFFORT_BOUNDS``)
    minimises the ITSE subject to effort bounds (``pyquad.tuning.effort``).
    ``callback(row)`` is called after each generation (a KeyboardInterrupt it raises
    stops the run with that generation checkpointed). Ctrl-C raises
    ``TuningInterrupted`` (a KeyboardInterrupt) with the command that resumes. Raises
    ``TuningError`` for bad options and for checkpoint conflicts (an existing run without
    ``resume``, a mismatched or corrupt checkpoint).
    """
    opts = TuneOptions.build(controller, **options)
    # Everything is checked (options, optimizer settings, any checkpoint) before a write.
    opt = opts.make_optimizer()
    store = CheckpointStore(opts.run_dir)
    state = store.start(opts.settings(opt), opt, resume=opts.resume)
    with one_writer(opts.run_dir, "tuning run"):  # creates run_dir; one writer at a time
        loop = GenerationLoop(opts, opt, store, state, callback)
        try:
            wall = loop.run()
            best_x, best_cost = np.array(opt.best_x), float(opt.best_cost)
            write_outputs(opts, loop.settings, state, (best_x, best_cost), wall)
        except (WorkerError, OSError) as exc:
            # The checkpoint of the last completed generation stays valid: say how to go on.
            if opt.resumable and store.holds_a_run():
                exc.resume_command = opts.command_line(opts.out_dir) + " --resume"  # type: ignore[attr-defined]
            raise
    return TuneResult(
        controller=opts.controller,
        scenario=opts.scenario,
        optimizer=opts.optimizer,
        best_gains=best_x,
        best_itse=best_cost,
        history=state.history,
        out_dir=opts.run_dir,
        wall_time=wall,
    )

"""Evaluation executors: a batch of gains split into one chunk per worker.

Workers receive plain data (controller name, a numpy array of gains, scenario name, duration,
dt, seed, thresholds, rotor-speed limit) and call ``pyquad.evaluate`` themselves; nothing
bound from C++ is pickled. The same ``Evaluator`` runs on a local process pool or on a Dask cluster
(``distributed.Client(address).get_executor()``).

Workers are supervised: a chunk whose worker died (killed, crashed, out of memory) or hung
past the batch's timeout is run again on a fresh worker, at most ``retries`` times, and then
the batch fails with ``WorkerError`` - a clear message, never a raw pool traceback. Local
workers die with their parent (a Linux parent-death signal, and a watchdog thread elsewhere).
On Dask the scheduler itself reschedules a dead worker's task; a task it gives up on
(``KilledWorker``) is retried here, and a cluster left without any worker ends the batch
with ``WorkerError`` after ``Evaluator.NO_WORKER_GRACE`` seconds instead of a wait without end.
"""

from __future__ import annotations

import time
import warnings
from concurrent.futures import (
    CancelledError,
    Executor,
    Future,
    ProcessPoolExecutor,
    ThreadPoolExecutor,
)
from concurrent.futures import TimeoutError as FutureTimeout
from concurrent.futures.process import BrokenProcessPool
from typing import Any

import numpy as np

from . import _core
from .controllers import engine_controller
from .engine import CONTROLLERS, EvalResult
from .pools import SerialExecutor, connect, process_pool, thread_pool
from .rows import (  # noqa: F401
    EACH_PATHS,
    each_path,
    evaluate_calls,
    evaluate_chunk,
    evaluate_rows_chunk,
)
from .values import whole_number

#: The most workers (chunks per batch) an Evaluator takes: a local pool starts that many
#: processes, each with its own interpreter and engine.
MAX_WORKERS = 256


#: How a local batch is spread over ``workers``: threads of this process for the built-in
#: laws and compiled Python laws (the engine releases the GIL for a whole batch, so threads
#: start at no cost and run in parallel) or processes (an interpreted Python law holds the
#: GIL at every step; a C++ plugin's crash then kills a worker, not the caller; and
#: supervision tests that kill workers); "auto" picks by the law (``threads_fly``).
POOLS = ("auto", "threads", "processes")


def threads_fly(controller: Any) -> bool:
    """Whether "auto" flies ``controller`` on threads: a built-in law, or a compiled Python
    law that Numba compiles (compiled here, once, for the threads to share). False for an
    interpreted law, a compiled one running interpreted (``interpreted_fallback``), a C++
    plugin and a law that cannot be loaded (its workers then say why)."""
    if isinstance(controller, str) and controller in CONTROLLERS:
        return True
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a fallback's warning is its workers' to give
            law = engine_controller(controller)
    except Exception:
        return False
    return isinstance(law, _core.PythonController) and bool(law.compiled)


#: The most rows one engine call holds on threads or in one process, so that Ctrl-C (which
#: waits for the running engine calls) is seen within a fraction of a second; results do not
#: depend on the split.
THREAD_CHUNK_ROWS = 256
#: The same for ``Evaluator.each``'s rows, each of its own scenario and seed.
EACH_CHUNK_ROWS = 64


_LOCAL = (ProcessPoolExecutor, ThreadPoolExecutor)  # local pools, which can cancel what is queued


class WorkerError(RuntimeError):
    """Workers kept dying or hanging on a batch: the batch could not be evaluated."""


class Evaluator:
    """Evaluates (k x p) batches of one controller (and, by default, one scenario) on an executor.

    ``workers`` is the number of chunks a batch is split into (contiguous rows), one per
    worker process, or on threads the engine's kernels that share each chunk's rows;
    results are concatenated in order, so they never depend on the worker count.
    ``max_rotor_speed`` (rad/s, None for no limit) is the rotor-speed limit of every run.
    ``pool`` (``POOLS``) says whether local workers are threads or processes; "auto" runs a
    built-in or compiled law on threads, an interpreted Python law or a plugin on processes.
    Use as a context manager: the pool (or Dask client) is created once and closed at exit.

    Supervision: a chunk whose worker dies or does not answer within the batch timeout is
    retried on a fresh pool up to ``retries`` times (then ``WorkerError``). The timeout is
    ``timeout`` seconds if given, else ``max(min_timeout, 20 x`` the chunk's rows ``x`` the
    slowest time per row measured so far``)``, a first guess from the run length until a batch
    has been timed. Errors raised by the engine itself (bad input, a Python law that fails)
    are not worker faults: they propagate at once.
    """

    #: seconds per control step assumed before any batch is timed (the C++ laws take
    #: about 0.3 us; the margin covers slow machines and laws written in Python)
    FIRST_GUESS_PER_STEP = 2e-5

    def __init__(
        self,
        controller: str,
        scenario: str = "nominal",
        duration: float = 20.0,
        dt: float = 0.001,
        seed: int = 0,
        *,
        workers: int = 2,
        dask_address: str | None = None,
        max_rotor_speed: float | None = None,
        retries: int = 2,
        timeout: float | None = None,
        min_timeout: float = 120.0,
        pool: str = "auto",
    ) -> None:
        if pool not in POOLS:
            raise ValueError(f"pool: {pool!r} is not allowed; allowed: {', '.join(POOLS)}")
        workers = whole_number(
            "workers", workers, 1, MAX_WORKERS, f"an integer in [1, {MAX_WORKERS}]"
        )
        retries = whole_number("retries", retries, 0, None, "an integer >= 0")
        for name, value in (("timeout", timeout), ("min_timeout", min_timeout)):
            if value is not None and not (
                isinstance(value, (int, float)) and not isinstance(value, bool) and 0 < value < 1e7
            ):
                raise ValueError(f"{name}: {value!r} is not allowed; allowed: seconds > 0")
        if pool == "auto":  # (on Dask, no local pool: the law is not compiled here)
            local = dask_address is None and threads_fly(controller)
            pool = "threads" if local or controller in CONTROLLERS else "processes"
        self.pool = pool
        self.retries, self.timeout, self.min_timeout = retries, timeout, float(min_timeout)
        self.restarts = 0  # fresh pools started after a worker fault, over this evaluator's life
        self.retried = 0  # chunks submitted again after a worker fault (local pool or Dask)
        self._seconds_per_row: float | None = None
        self.controller, self.scenario = controller, scenario
        self.duration, self.dt, self.seed = float(duration), float(dt), int(seed)
        self.workers = int(workers)
        self.dask_address = dask_address
        self.max_rotor_speed = None if max_rotor_speed is None else float(max_rotor_speed)
        self._executor: Executor | None = None
        self._client: Any = None

    def __enter__(self) -> Evaluator:
        self.open()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close(cancel=exc[0] is not None)

    @property
    def kind(self) -> str:
        if self.dask_address is not None:
            return "dask"
        if self.workers == 1:
            return "serial"
        return "thread pool" if self.pool == "threads" else "process pool"

    def open(self) -> None:
        if self._executor is not None:
            return
        if self.dask_address is not None:
            if self._client is None:  # one connection for the evaluator's life
                self._client = connect(self.dask_address)
            self._executor = self._client.get_executor(pure=False)
        elif self.workers == 1:
            self._executor = SerialExecutor()
        elif self.pool == "threads":
            self._executor = thread_pool(self.workers)
        else:
            self._executor = process_pool(self.workers)

    def worker_pids(self) -> list[int]:
        """The local pool's worker processes (empty for serial and Dask), for supervision tests."""
        procs = getattr(self._executor, "_processes", None) or {}
        return [p.pid for p in list(procs.values()) if p.pid is not None]

    def _kill_pool(self) -> None:
        """Ends a broken or hung pool at once: its workers are killed, not waited for."""
        procs = getattr(self._executor, "_processes", None) or {}
        for p in list(procs.values()):
            try:
                p.kill()
            except (OSError, ValueError, AttributeError):
                pass
        if self._executor is not None:
            try:
                if isinstance(self._executor, _LOCAL):
                    self._executor.shutdown(wait=False, cancel_futures=True)
                else:  # Dask: cancels what is still queued or running on the cluster
                    self._executor.shutdown(wait=False)
            except Exception:  # a broken pool may fail to shut down cleanly; it is gone anyway
                pass
            self._executor = None

    def close(self, cancel: bool = False) -> None:
        """Ends the pool: waits for its workers, or, with ``cancel`` (an error or Ctrl-C is
        on its way), kills them, since one of them may be the reason and never finish."""
        if self._executor is not None:
            if isinstance(self._executor, _LOCAL):
                if cancel:
                    self._kill_pool()
                    return self.close()
                self._executor.shutdown(wait=True)
            else:
                self._executor.shutdown(wait=not cancel)
            self._executor = None
        if self._client is not None:
            self._client.close()
            self._client = None
        return None

    def __call__(
        self,
        gains: np.ndarray,
        thresholds: np.ndarray | None = None,
        scenario: str | None = None,
        seed: int | None = None,
    ) -> EvalResult:
        """ITSE, cost, status, t_end and steps of every row, as ``pyquad.evaluate`` would.

        ``scenario`` (a name; default the evaluator's own) lets one pool serve several
        scenarios, as multi-scenario tuning needs; ``seed`` (default the evaluator's own)
        several disturbance seeds, as ``quadbench readings`` needs.
        """
        self.open()
        scenario = self.scenario if scenario is None else scenario
        seed = self.seed if seed is None else int(seed)
        x = np.ascontiguousarray(gains, dtype=float)
        th = None if thresholds is None else np.asarray(thresholds, dtype=float)
        n, threads = self._chunks(len(x), THREAD_CHUNK_ROWS)
        bounds = np.linspace(0, len(x), n + 1).astype(int)
        chunks = list(zip(bounds[:-1], bounds[1:]))
        per_worker = -(-len(x) // min(self.workers, max(len(x), 1)))  # rows a worker flies
        args = [
            (
                self.controller,
                x[a:b],
                scenario,
                self.duration,
                self.dt,
                seed,
                None if th is None else th[a:b],
                self.max_rotor_speed,
                "auto",
                threads,
            )
            for a, b in chunks
        ]
        parts = self._run_supervised(args, rows=per_worker if len(x) else 0)
        return EvalResult(
            itse=np.concatenate([p["itse"] for p in parts]),
            cost=np.concatenate([p["cost"] for p in parts]),
            status=np.concatenate([p["status"] for p in parts]).astype(object),
            t_end=np.concatenate([p["t_end"] for p in parts]),
            steps=np.concatenate([p["steps"] for p in parts]),
            effort={
                k.split(".", 1)[1]: np.concatenate([p[k] for p in parts])
                for k in parts[0]
                if k.startswith("effort.")
            },
        )

    def each(self, gains: np.ndarray, scenarios: list, seeds: list, thresholds=None) -> EvalResult:
        """Row i of ``gains`` flown on ``scenarios[i]`` (a name or a ``Scenario``) with
        ``seeds[i]`` and threshold i (None: none), as ``pyquad.evaluate`` flies it alone: runs
        that differ in scenario or seed, which one engine call cannot hold. Rows are dealt
        out in turn (row i to chunk i mod workers), so neighbours of similar cost spread
        evenly; results come back in row order, whatever the worker count."""
        x = np.ascontiguousarray(gains, dtype=float)
        th = [None] * len(x) if thresholds is None else list(thresholds)
        if not (len(x) >= 1 and len(scenarios) == len(seeds) == len(th) == len(x)):
            raise ValueError(
                f"each: {len(x)} gains rows (at least 1) need as many scenarios, seeds and "
                f"thresholds; got {len(scenarios)}, {len(seeds)}, {len(th)}"
            )
        calls = each_path() == "calls"
        k, threads = self._chunks(len(x), EACH_CHUNK_ROWS, by_engine=not calls)
        deal = [range(j, len(x), k) for j in range(k)]
        if calls:
            args = [
                (self.controller, [(x[i], scenarios[i], seeds[i], th[i]) for i in rows],
                 self.duration, self.dt, self.max_rotor_speed)
                for rows in deal
            ]  # fmt: skip
            fn = evaluate_calls
        else:
            args = [
                (self.controller, x[list(rows)], [scenarios[i] for i in rows],
                 [seeds[i] for i in rows], [th[i] for i in rows], self.duration, self.dt,
                 self.max_rotor_speed, threads)
                for rows in deal
            ]  # fmt: skip
            fn = evaluate_rows_chunk
        per_worker = -(-len(x) // min(self.workers, len(x)))
        parts = self._run_supervised(args, rows=per_worker, fn=fn)
        where = np.argsort(np.concatenate([list(r) for r in deal]), kind="stable")
        cat = {key: np.concatenate([p[key] for p in parts])[where] for key in parts[0]}
        return EvalResult(
            itse=cat["itse"], cost=cat["cost"], status=cat["status"].astype(object),
            t_end=cat["t_end"], steps=cat["steps"],
            effort={k.split(".", 1)[1]: v for k, v in cat.items() if k.startswith("effort.")},
        )  # fmt: skip

    def _chunks(self, rows: int, most: int, by_engine: bool = True) -> tuple[int, int]:
        """How a batch of ``rows`` is cut: (chunks, engine threads per chunk). On processes
        and Dask, one chunk per worker. On threads, the engine's kernels share each chunk's
        rows (one queue: no kernel's lanes idle while another has rows left), ``workers``
        kernels per chunk of up to ``most`` rows per kernel; ``by_engine`` False: a chunk
        per thread instead. Serial, chunks of ``most``. Ctrl-C is seen between two chunks
        on threads and serially."""
        n = min(self.workers, max(rows, 1))
        if self.kind == "thread pool" and by_engine:
            return max(1, -(-rows // (most * self.workers))), self.workers
        if self.kind in ("thread pool", "serial"):
            n = max(n, -(-rows // most))
        return n, 1

    def batch_timeout(self, rows: int) -> float:
        """Seconds a chunk of ``rows`` runs may take before its worker counts as hung."""
        if self.timeout is not None:
            return float(self.timeout)
        per_row = self._seconds_per_row
        if per_row is None:
            per_row = self.FIRST_GUESS_PER_STEP * self.duration / self.dt
        return max(self.min_timeout, 20.0 * rows * per_row)

    def _run_supervised(self, args: list[tuple], rows: int, fn=evaluate_chunk) -> list[dict]:
        results: dict[int, dict[str, np.ndarray]] = {}
        pending = list(range(len(args)))
        faults: list[str] = []
        rounds = 0
        started = time.monotonic()
        while pending:
            self.open()
            futures = {i: self._executor.submit(fn, *args[i]) for i in pending}
            deadline = time.monotonic() + self.batch_timeout(rows)
            failed: list[int] = []
            for i, f in futures.items():
                try:
                    results[i] = self._result(f, deadline)
                except FutureTimeout:
                    f.cancel()  # on Dask, the task would otherwise stay queued on the cluster
                    failed.append(i)
                    faults.append(f"a worker did not answer within {self.batch_timeout(rows):g} s")
                except Exception as exc:
                    if not _is_worker_fault(exc):
                        raise
                    failed.append(i)
                    faults.append(f"a worker died ({type(exc).__name__})")
            if not failed:
                break
            rounds += 1  # one fault event, however many chunks it took down
            if rounds > self.retries:
                self._kill_pool()
                raise WorkerError(
                    f"evaluation failed: {faults[-1]}, {rounds} time(s) in a row "
                    f"(retries allowed: {self.retries})"
                )
            self.retried += len(failed)
            if self.dask_address is None:
                self._kill_pool()  # a local pool is broken once one worker died
                self.restarts += 1
            pending = failed
        if rows and not faults:
            per_row = (time.monotonic() - started) / rows
            self._seconds_per_row = max(per_row, self._seconds_per_row or 0.0)
        return [results[i] for i in range(len(args))]

    #: seconds a Dask cluster may be without any worker before a batch gives up on it
    NO_WORKER_GRACE = 10.0

    def _result(self, f: Future, deadline: float) -> dict[str, np.ndarray]:
        """``f``'s result by ``deadline`` (FutureTimeout after it). On Dask the wait is
        cut short by ``WorkerError`` once the scheduler has had no worker for
        ``NO_WORKER_GRACE`` seconds (or is gone): a task queued where nothing can run it
        would otherwise wait out every retry's timeout."""
        if self._client is None:
            return f.result(timeout=max(0.0, deadline - time.monotonic()))
        alone_since: float | None = None
        while True:
            try:
                return f.result(timeout=max(0.0, min(1.0, deadline - time.monotonic())))
            except FutureTimeout:
                now = time.monotonic()
                if now >= deadline:
                    raise
            if self._dask_workers() > 0:
                alone_since = None
                continue
            alone_since = now if alone_since is None else alone_since
            if now - alone_since >= min(self.NO_WORKER_GRACE, self.batch_timeout(0) / 2):
                self._kill_pool()
                raise WorkerError(
                    f"evaluation failed: no Dask worker at {self.dask_address} for "
                    f"{now - alone_since:.0f} s (all died, or the scheduler is gone); start "
                    "workers, or evaluate on local processes"
                )

    def _dask_workers(self) -> int:
        """The number of workers the Dask scheduler knows (0 if it does not answer)."""
        if getattr(self._client, "status", "running") != "running":
            return 0  # lost the scheduler: reconnecting, or closed
        try:
            return len(self._client.nthreads(callback_timeout=2))
        except Exception:  # scheduler gone or unreachable: nothing can run the batch
            return 0


def _is_worker_fault(exc: BaseException) -> bool:
    """A dead or lost worker, as opposed to an error of the evaluation itself."""
    if isinstance(exc, (BrokenProcessPool, CancelledError)):
        return True
    name = type(exc).__name__
    return name in {"KilledWorker", "CommClosedError", "FutureCancelledError"}

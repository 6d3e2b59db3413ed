"""Evaluation executors: a batch of gains split into one chunk per worker.

Workers receive plain data (controller name, a numpy array of gains, scenario name, duration,
dt, seed, thresholds, rotor-speed limit) and call ``pyquad.evaluate`` themselves; nothing
bound from C++ is pickled. The same ``Evaluator`` runs on a local process pool or on a Dask cluster
(``distributed.Client(address).get_executor()``).
"""

from __future__ import annotations

import multiprocessing
import signal
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from typing import Any, Callable

import numpy as np

from .engine import EvalResult, evaluate


def evaluate_chunk(
    controller: str,
    gains: np.ndarray,
    scenario: str,
    duration: float,
    dt: float,
    seed: int,
    thresholds: np.ndarray | None,
    max_rotor_speed: float | None = None,
) -> dict[str, np.ndarray]:
    """Worker entry point: one engine call, the result as plain arrays.

    ``max_rotor_speed`` (rad/s, None for no limit) limits the rotors as in ``pyquad.evaluate``.
    """
    r = evaluate(
        controller,
        gains,
        scenario,
        duration,
        dt,
        seed,
        thresholds,
        max_rotor_speed=max_rotor_speed,
    )
    return {
        "itse": r.itse,
        "cost": r.cost,
        "status": np.asarray(r.status, dtype=str),
        "t_end": r.t_end,
        "steps": r.steps,
    }


def _ignore_sigint() -> None:
    # Ctrl-C goes to the whole process group; only the parent handles it, between
    # generations, so workers must not die of it mid-batch.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class SerialExecutor(Executor):
    """Runs each task at submission, in this process: ``workers=1`` without a pool."""

    def submit(self, fn: Callable, /, *args: Any, **kwargs: Any) -> Future:
        f: Future = Future()
        try:
            f.set_result(fn(*args, **kwargs))
        except BaseException as exc:
            if isinstance(exc, KeyboardInterrupt):
                raise
            f.set_exception(exc)
        return f


class Evaluator:
    """Evaluates (k x p) batches of one controller (and, by default, one scenario) on an executor.

    ``workers`` is the number of chunks a batch is split into (contiguous rows), one per
    worker; results are concatenated in order, so they never depend on the worker count.
    ``max_rotor_speed`` (rad/s, None for no limit) is the rotor-speed limit of every run.
    Use as a context manager: the pool (or Dask client) is created once and closed at exit.
    """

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
    ) -> None:
        if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
            raise ValueError(f"workers: {workers!r} is not allowed; allowed: an integer >= 1")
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
        return "serial" if self.workers == 1 else "process pool"

    def open(self) -> None:
        if self._executor is not None:
            return
        if self.dask_address is not None:
            try:
                from distributed import Client
            except ImportError as exc:  # pragma: no cover - a declared dependency
                raise RuntimeError("--dask needs the 'distributed' package") from exc
            try:
                self._client = Client(self.dask_address, timeout=30, set_as_default=False)
            except OSError as exc:
                raise ValueError(
                    f"dask_address: cannot connect to a Dask scheduler at {self.dask_address!r}: "
                    f"{exc}"
                ) from exc
            self._executor = self._client.get_executor(pure=False)
        elif self.workers == 1:
            self._executor = SerialExecutor()
        else:
            # spawn: a clean interpreter per worker, safe even if this process runs threads.
            ctx = multiprocessing.get_context("spawn")
            self._executor = ProcessPoolExecutor(
                self.workers, mp_context=ctx, initializer=_ignore_sigint
            )

    def close(self, cancel: bool = False) -> None:
        if self._executor is not None:
            if isinstance(self._executor, ProcessPoolExecutor):
                self._executor.shutdown(wait=True, cancel_futures=cancel)
            else:
                self._executor.shutdown(wait=not cancel)
            self._executor = None
        if self._client is not None:
            self._client.close()
            self._client = None

    def __call__(
        self,
        gains: np.ndarray,
        thresholds: np.ndarray | None = None,
        scenario: str | None = None,
    ) -> EvalResult:
        """ITSE, cost, status, t_end and steps of every row, as ``pyquad.evaluate`` would.

        ``scenario`` (a name; default the evaluator's own) lets one pool serve several
        scenarios, as multi-scenario tuning needs.
        """
        self.open()
        scenario = self.scenario if scenario is None else scenario
        x = np.ascontiguousarray(gains, dtype=float)
        th = None if thresholds is None else np.asarray(thresholds, dtype=float)
        bounds = np.linspace(0, len(x), min(self.workers, max(len(x), 1)) + 1).astype(int)
        futures = [
            self._executor.submit(
                evaluate_chunk,
                self.controller,
                x[a:b],
                scenario,
                self.duration,
                self.dt,
                self.seed,
                None if th is None else th[a:b],
                self.max_rotor_speed,
            )
            for a, b in zip(bounds[:-1], bounds[1:])
        ]
        parts = [f.result() for f in futures]
        return EvalResult(
            itse=np.concatenate([p["itse"] for p in parts]),
            cost=np.concatenate([p["cost"] for p in parts]),
            status=np.concatenate([p["status"] for p in parts]).astype(object),
            t_end=np.concatenate([p["t_end"] for p in parts]),
            steps=np.concatenate([p["steps"] for p in parts]),
        )

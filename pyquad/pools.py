"""Executors for parallel work: a local process pool whose workers die with their parent,
a thread pool for the built-in laws (the engine releases the GIL for a whole batch), a
serial stand-in for ``workers=1``, and a Dask cluster's executor.

``Evaluator`` (pyquad.parallel) runs its chunks on them, and the studies that submit whole
tasks (margins, the optimizer study) get theirs from ``task_executor``.

A spawned worker starts from this module, never from the parent's ``__main__``:
multiprocessing's spawn re-runs the parent's main module in every worker
(``multiprocessing.spawn.prepare``), which for ``quadbench`` would import the command line
and everything it imports before the first task. Workers need nothing of it - they are
handed module-level functions of pyquad and plain data, a Python law by its file
(``pyquad.controller_key``) - so the main module is hidden while they start, and each
worker imports the engine in its initializer; ``process_pool`` returns once all are ready.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor, ThreadPoolExecutor
from typing import Any, Callable

_PR_SET_PDEATHSIG = 1

#: seconds ``process_pool`` waits for its workers to be ready (a worker that fails to start
#: is then the first batch's supervision's to find)
READY_TIMEOUT = 30.0


def worker_init(parent: int, ready: Any = None) -> None:
    """Pool worker start-up: ignore Ctrl-C, die with the parent process, import the engine,
    then wait at ``ready`` (a barrier shared with the parent) until every worker is up."""
    # Ctrl-C goes to the whole process group; only the parent handles it, between
    # batches or tasks, so workers must not die of it mid-task.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
        except (OSError, AttributeError):  # pragma: no cover - the watchdog still runs
            pass
    # The death signal is tied to the thread that started us; the watchdog is not.
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)
    import pyquad.engine  # noqa: F401 - numpy and the compiled engine, before the first task

    if ready is not None:
        with contextlib.suppress(threading.BrokenBarrierError):
            ready.wait(READY_TIMEOUT)


def _started() -> None:
    """The task that makes a pool start a worker (each submission starts one)."""


@contextlib.contextmanager
def _main_hidden() -> Iterator[None]:
    """While processes are spawned, they are told of no main module to re-run (spawn reads
    ``__main__.__spec__`` and ``__main__.__file__`` when it starts a process)."""
    main = sys.modules["__main__"]
    saved = {k: main.__dict__[k] for k in ("__spec__", "__file__") if k in main.__dict__}
    main.__dict__["__spec__"] = None
    main.__dict__.pop("__file__", None)
    try:
        yield
    finally:
        main.__dict__.pop("__spec__", None)
        main.__dict__.update(saved)


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(0.5)
    os._exit(1)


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


def process_pool(workers: int) -> ProcessPoolExecutor:
    """``workers`` spawned processes (a clean interpreter each, safe even if this process
    runs threads) that ignore Ctrl-C and die with this process, started from this module
    (not the parent's ``__main__``) and all ready to work when this returns."""
    ctx = multiprocessing.get_context("spawn")
    ready = ctx.Barrier(workers + 1)
    pool = ProcessPoolExecutor(
        workers, mp_context=ctx, initializer=worker_init, initargs=(os.getpid(), ready)
    )
    with _main_hidden():
        for _ in range(workers):
            pool.submit(_started)
    with contextlib.suppress(threading.BrokenBarrierError):
        ready.wait(READY_TIMEOUT)
    return pool


def thread_pool(workers: int) -> ThreadPoolExecutor:
    """``workers`` threads of this process: no start-up cost, for work that releases the
    GIL for its whole length (a built-in law's batch in the engine)."""
    return ThreadPoolExecutor(workers, thread_name_prefix="quadbench-worker")


def connect(address: str) -> Any:
    """A ``distributed.Client`` of the scheduler at ``address``; ValueError naming the
    address if it cannot be reached."""
    try:
        from distributed import Client
    except ImportError as exc:  # pragma: no cover - a declared dependency
        raise RuntimeError("--dask needs the 'distributed' package") from exc
    try:
        return Client(address, timeout=30, set_as_default=False)
    except OSError as exc:
        raise ValueError(
            f"dask_address: cannot connect to a Dask scheduler at {address!r}: {exc}"
        ) from exc


def task_executor(workers: int, dask_address: str | None) -> tuple[Executor, Any]:
    """(executor, Dask client or None) for whole tasks: the cluster's executor with
    ``dask_address``, else a ``SerialExecutor`` for one worker or a ``process_pool``."""
    if dask_address is not None:
        client = connect(dask_address)
        return client.get_executor(pure=False), client
    if workers == 1:
        return SerialExecutor(), None
    return process_pool(workers), None


def close_executor(pool: Executor, client: Any, cancel: bool) -> None:
    """Shut down a ``task_executor``'s pool (and its Dask client): with ``cancel`` (Ctrl-C,
    an error) its worker processes are killed at once and queued tasks dropped, otherwise
    it waits for them."""
    if isinstance(pool, ProcessPoolExecutor):
        if cancel:
            for p in list((getattr(pool, "_processes", None) or {}).values()):
                p.kill()
        pool.shutdown(wait=not cancel, cancel_futures=True)
    else:
        pool.shutdown(wait=not cancel)
    if client is not None:
        client.close()

"""Executors for parallel work: a local process pool whose workers die with their parent,
a serial stand-in for ``workers=1``, and a Dask cluster's executor.

``Evaluator`` (pyquad.parallel) runs its chunks on them, and the studies that submit whole
tasks (margins, the optimizer study) get theirs from ``task_executor``.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import multiprocessing
import os
import signal
import sys
import threading
import time
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from typing import Any, Callable

_PR_SET_PDEATHSIG = 1


def worker_init(parent: int) -> None:
    """Pool worker start-up: ignore Ctrl-C, and die with the parent process."""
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
    runs threads) that ignore Ctrl-C and die with this process."""
    ctx = multiprocessing.get_context("spawn")
    return ProcessPoolExecutor(
        workers, mp_context=ctx, initializer=worker_init, initargs=(os.getpid(),)
    )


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

"""A real Dask cluster: a scheduler and two worker processes on 127.0.0.1, started by the
tests themselves. Tuning on it gives the process pool's result; a worker killed mid-batch
leaves the result unchanged; a cluster with no worker left is a clear WorkerError within
the batch timeout, not a hang."""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from quadbench_cli.main import cli
from test_faults import alive, batch, same
from test_tuning import assert_same_run, metadata, small

import pyquad
from pyquad.parallel import Evaluator, WorkerError

distributed = pytest.importorskip("distributed")

START_TIMEOUT = 60.0  # s for the scheduler and both workers to come up


@dataclass
class Cluster:
    address: str
    client: object  # a distributed.Client of the test's own, to watch the cluster
    groups: list[int] = field(default_factory=list)  # process groups: scheduler, workers

    def worker_pids(self) -> dict[str, int]:
        """Worker address -> PID of the process that runs the tasks."""
        return self.client.run(os.getpid)

    def kill_workers(self) -> None:
        """Every worker, nanny and all (its whole process group), with SIGKILL."""
        for pgid in self.groups[1:]:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(pgid, signal.SIGKILL)


def _die_with_parent() -> None:  # in the child, before exec: should pytest itself be killed
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


def _start(args: list[str], log: Path, cwd: Path, env: dict[str, str]) -> subprocess.Popen:
    with open(log, "wb") as fh:  # the child keeps its own descriptor
        return subprocess.Popen(
            [sys.executable, "-m", *args],
            stdout=fh,
            stderr=subprocess.STDOUT,
            cwd=cwd,  # not the source tree: the installed package is imported
            env={**os.environ, **env},
            start_new_session=True,  # a process group of its own, killed as one
            preexec_fn=_die_with_parent,
        )


@contextlib.contextmanager
def dask_cluster(tmp_path: Path, workers: int = 2, allowed_failures: int = 3) -> Iterator[Cluster]:
    """A scheduler and ``workers`` ``dask worker`` processes (one thread each, each with
    its nanny, which restarts a killed worker) on 127.0.0.1; the scheduler gives up on a
    task (KilledWorker) after its worker died under it ``allowed_failures`` + 1 times.
    Everything is killed at exit, whatever happened."""
    env = {"DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": str(allowed_failures)}
    sched_file = tmp_path / "scheduler.json"
    procs: list[subprocess.Popen] = []
    client = None
    try:
        procs.append(
            _start(
                ["distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0"]
                + ["--no-dashboard", "--scheduler-file", str(sched_file)],
                tmp_path / "scheduler.log",
                tmp_path,
                env,
            )
        )
        deadline = time.monotonic() + START_TIMEOUT
        while not sched_file.exists():
            if procs[0].poll() is not None:
                log = (tmp_path / "scheduler.log").read_text()
                pytest.skip(f"distributed's scheduler CLI cannot start here:\n{log[-2000:]}")
            assert time.monotonic() < deadline, "the scheduler did not start"
            time.sleep(0.1)
        for k in range(workers):
            procs.append(
                _start(
                    ["distributed.cli.dask_worker", "--scheduler-file", str(sched_file)]
                    + ["--nthreads", "1", "--nworkers", "1", "--no-dashboard"]
                    + ["--name", f"w{k}", "--host", "127.0.0.1", "--death-timeout", "60"]
                    + ["--local-directory", str(tmp_path / f"w{k}")],
                    tmp_path / f"worker{k}.log",
                    tmp_path,
                    env,
                )
            )
        client = distributed.Client(
            scheduler_file=str(sched_file), timeout=START_TIMEOUT, set_as_default=False
        )
        client.wait_for_workers(workers, timeout=START_TIMEOUT)
        yield Cluster(client.scheduler.address, client, [p.pid for p in procs])
    finally:
        if client is not None:
            with contextlib.suppress(Exception):
                client.close(timeout=5)
        for p in reversed(procs):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGKILL)
        for p in procs:
            p.wait(timeout=30)


def assert_tunes_alike_on_dask(law, tmp_path: Path, **opts) -> None:
    """``law`` tuned serially and on a real cluster (``dask_cluster``, 2 worker processes,
    which load the law themselves) gives the same history and best gains."""
    from pyquad.tuning import tune

    serial = tune(law, workers=1, out_dir=tmp_path / "w1", **opts)
    with dask_cluster(tmp_path) as cluster:
        remote = tune(
            law, workers=2, dask_address=cluster.address, out_dir=tmp_path / "dask", **opts
        )
    assert serial.history == remote.history
    np.testing.assert_array_equal(serial.best_gains, remote.best_gains)


def kill_when_busy(cluster: Cluster, pid: int) -> threading.Thread:
    """Kills ``pid`` with SIGKILL once the scheduler sees every worker running a task."""

    def run() -> None:
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            if all(cluster.client.processing().values()):
                break
            time.sleep(0.02)
        time.sleep(0.1)
        os.kill(pid, signal.SIGKILL)

    killer = threading.Thread(target=run)
    killer.start()
    return killer


def test_tuning_on_a_dask_cluster_gives_the_process_pool_result(tmp_path):
    pool = small(tmp_path, "pool", workers=2)
    with dask_cluster(tmp_path) as cluster:
        remote = small(tmp_path, "dask", workers=2, dask_address=cluster.address)
    assert_same_run(pool, remote)
    assert metadata(remote)["executor"] == "dask"


def test_a_dask_worker_killed_mid_batch_and_then_every_worker(tmp_path, monkeypatch):
    g = batch(3000, seed=4)  # about a second of work per worker
    want = pyquad.evaluate("bsc", g, duration=2.0)
    with dask_cluster(tmp_path) as cluster:
        with Evaluator("bsc", duration=2.0, workers=2, dask_address=cluster.address) as ev:
            ev(g[:4])  # both workers have imported the engine
            victim = cluster.worker_pids()[sorted(cluster.worker_pids())[0]]
            killer = kill_when_busy(cluster, victim)
            got = ev(g)
            killer.join()
            assert not alive(victim)
            assert ev.retried == 0  # Dask rescheduled the chunk; no retry of ours was needed
            same(got, want)
            np.testing.assert_array_equal(got.steps, want.steps)

        # No worker left: a clear error within the timeout, not a wait without end.
        cluster.kill_workers()
        timeout = 8.0
        with Evaluator(
            "bsc", duration=2.0, workers=2, dask_address=cluster.address, timeout=timeout
        ) as ev:
            started = time.monotonic()
            with pytest.raises(WorkerError, match="no Dask worker at"):
                ev(g[:20])
            assert time.monotonic() - started < timeout
        # The same through the CLI, with its default timeout: a short error, exit 1.
        monkeypatch.setattr(Evaluator, "NO_WORKER_GRACE", 2.0)
        args = ["tune", "--ctrl", "bsc", "--population", "6", "--iterations", "1"]
        args += ["--duration", "1", "--no-progress", "--dask", cluster.address]
        started = time.monotonic()
        r = CliRunner().invoke(cli, [*args, "--out", str(tmp_path / "runs")])
        assert time.monotonic() - started < 30.0
        assert r.exit_code == 1 and "Traceback" not in r.output, r.output
        lines = r.output.strip().splitlines()
        assert "no Dask worker at" in lines[0] and len(lines) <= 2  # and how to resume


def test_a_task_dask_gives_up_on_is_retried_by_the_evaluator(tmp_path):
    g = batch(3000, seed=5)
    want = pyquad.evaluate("bsc", g, duration=2.0)
    with dask_cluster(tmp_path, allowed_failures=0) as cluster:
        with Evaluator("bsc", duration=2.0, workers=2, dask_address=cluster.address) as ev:
            ev(g[:4])
            victim = next(iter(cluster.worker_pids().values()))
            killer = kill_when_busy(cluster, victim)
            got = ev(g)  # KilledWorker for the victim's chunk, submitted again by us
            killer.join()
            assert ev.retried == 1
            same(got, want)
            # The scheduler gone (workers still up): a WorkerError, not a wait without end.
            ev.NO_WORKER_GRACE = 2.0
            os.killpg(cluster.groups[0], signal.SIGKILL)
            started = time.monotonic()
            with pytest.raises(WorkerError, match="no Dask worker at"):
                ev(g[:20])
            assert time.monotonic() - started < 15.0

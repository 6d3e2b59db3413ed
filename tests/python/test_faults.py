"""Worker supervision: a dead or hung worker's chunk is retried on a fresh pool and the
result is the one an undisturbed run gives; workers do not outlive their parent."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

import pyquad
from pyquad.parallel import Evaluator, WorkerError


def batch(rows: int, seed: int = 0) -> np.ndarray:
    spec = pyquad.param_spec("bsc")
    rng = np.random.default_rng(seed)
    base = pyquad.example_gains("bsc")
    scale = rng.uniform(0.8, 1.2, (rows, len(spec)))
    return np.clip(base * scale, spec.lower, spec.upper)


def truth(g: np.ndarray) -> pyquad.EvalResult:
    return pyquad.evaluate("bsc", g, duration=5.0)


def alive(pid: int) -> bool:
    """Running or stopped; a zombie or a vanished process counts as dead."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (FileNotFoundError, ProcessLookupError):  # the process went away meanwhile
        return False


def same(a: pyquad.EvalResult, b: pyquad.EvalResult) -> None:
    np.testing.assert_array_equal(a.itse, b.itse)
    np.testing.assert_array_equal(a.status, b.status)
    np.testing.assert_array_equal(a.steps, b.steps)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_worker_killed_at_a_random_moment_is_replaced(seed):
    g = batch(9000, seed)  # about 1 s of work for two workers (batched engine)
    with Evaluator("bsc", duration=5.0, workers=2, pool="processes") as ev:
        ev(g[:4])  # starts the pool
        victim = random.Random(seed).choice(ev.worker_pids())
        delay = random.Random(seed).uniform(0.05, 0.3)
        killer = threading.Timer(delay, os.kill, (victim, signal.SIGKILL))
        killer.start()
        got = ev(g)
        killer.join()
        assert ev.restarts == 1
    same(got, truth(g))
    assert not alive(victim)


def test_a_stopped_worker_times_out_and_its_chunk_is_rerun():
    g = batch(200)
    with Evaluator("bsc", duration=5.0, workers=2, pool="processes", timeout=3.0) as ev:
        ev(g[:4])
        victims = ev.worker_pids()
        for pid in victims:  # every worker, so that none can take the stopped one's chunk
            os.kill(pid, signal.SIGSTOP)
        started = time.monotonic()
        got = ev(g)
        assert ev.restarts == 1
        assert time.monotonic() - started >= 3.0
    same(got, truth(g))
    assert not any(alive(p) for p in victims)


def test_closing_after_an_error_does_not_wait_for_a_stopped_worker():
    ev = Evaluator("bsc", duration=5.0, workers=2, pool="processes")
    ev(batch(4))
    victims = ev.worker_pids()
    os.kill(victims[0], signal.SIGSTOP)
    started = time.monotonic()
    ev.close(cancel=True)
    assert time.monotonic() - started < 5.0
    deadline = time.monotonic() + 5.0
    while any(alive(p) for p in victims) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(alive(p) for p in victims)


def test_out_of_retries_is_a_clear_error():
    g = batch(1500)
    with Evaluator("bsc", duration=5.0, workers=2, pool="processes", retries=0) as ev:
        ev(g[:4])
        threading.Timer(0.05, os.kill, (ev.worker_pids()[0], signal.SIGKILL)).start()
        with pytest.raises(WorkerError, match=r"a worker died .*retries allowed: 0"):
            ev(g)
        # The evaluator recovers for the next batch.
        same(ev(g[:10]), truth(g[:10]))


def test_engine_errors_are_not_worker_faults():
    bad = batch(4)
    bad[0, 0] = -1.0  # outside Table 2's bounds
    with Evaluator("bsc", duration=5.0, workers=2, pool="processes") as ev:
        with pytest.raises(ValueError, match="x.a1"):
            ev(bad)
        assert ev.restarts == 0


def test_timeout_follows_the_measured_time_per_run():
    with Evaluator("bsc", duration=5.0, workers=2, pool="processes", min_timeout=0.001) as ev:
        first = ev.batch_timeout(100)
        ev(batch(100))
        measured = ev.batch_timeout(100)
    assert measured < first  # the first guess is generous, the measured one tighter
    assert measured > 0.0


@pytest.mark.parametrize("kwargs", [{"retries": -1}, {"timeout": 0}, {"min_timeout": float("nan")}])
def test_bad_supervision_options(kwargs):
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        Evaluator("bsc", **kwargs)


PARENT = textwrap.dedent(
    """
    import numpy as np
    from multiprocessing import resource_tracker
    import pyquad
    from pyquad.parallel import Evaluator

    ev = Evaluator("bsc", workers=2, pool="processes")
    g = np.tile(pyquad.example_gains("bsc"), (4, 1))
    ev(g)
    tracker = resource_tracker._resource_tracker._pid
    print(*ev.worker_pids(), tracker or "", flush=True)
    while True:
        ev(np.tile(g, (200, 1)))
    """
)


def test_workers_and_resource_tracker_die_with_their_parent(tmp_path):
    proc = subprocess.Popen(
        [sys.executable, "-c", PARENT], stdout=subprocess.PIPE, text=True, cwd=tmp_path
    )
    try:
        pids = [int(p) for p in proc.stdout.readline().split()]
        assert len(pids) >= 2
        assert all(alive(p) for p in pids)
        time.sleep(0.3)
    finally:
        proc.kill()
        proc.wait()
        proc.stdout.close()
    deadline = time.monotonic() + 10.0
    while any(alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert [p for p in pids if alive(p)] == []

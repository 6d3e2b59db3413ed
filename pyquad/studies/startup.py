"""What a short command pays before and around its work (``quadbench bench --startup``):
the command line's start against Python's own, the worker pool's start, a short tune on one
and on two workers, and a one-row evaluation in each engine. Wall times of whole commands
run as subprocesses, best of ``repeat``; compare the ratios, not the seconds, across machines.
"""

from __future__ import annotations

import itertools
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..engine import evaluate
from ..gains import example_gains
from ..pools import process_pool

#: The short tune the issue measured: 8 generations of 80 (720 evaluations), BSC nominal.
SHORT_TUNE = ["--ctrl", "bsc", "--population", "80", "--iterations", "8", "--seed", "2"]


def _best(fn: Callable[[], Any], repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def _command_line() -> list[str]:
    """``quadbench`` as installed beside this interpreter, else the module run by it."""
    script = Path(sys.executable).with_name("quadbench")
    return [str(script)] if script.is_file() else [sys.executable, "-P", "-m", "quadbench_cli.main"]


def _run(args: list[str]) -> None:
    env = dict(os.environ, MPLBACKEND="Agg")
    subprocess.run(args, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)


def startup_bench(repeat: int = 5, workers: int = 2) -> dict[str, float]:
    """Start-up figures, in seconds (best of ``repeat``) and as ratios:

    - ``import_numpy``: ``python -c "import numpy"``; ``help``: ``quadbench --help``;
      ``help_over_numpy`` their ratio (the goal: at most 2);
    - ``pool_ready``: ``workers`` spawned processes started and ready (built-in laws use
      threads, which start at no cost);
    - ``tune_1_worker``, ``tune_2_workers``: the whole ``quadbench tune`` of ``SHORT_TUNE``,
      and ``tune_2_over_1`` (the goal: at most 1);
    - ``one_row_auto``, ``one_row_scalar``: one 20 s BSC run through ``evaluate``, and
      ``one_row_auto_over_scalar`` (the goal: at most 1).
    """
    if isinstance(repeat, bool) or not isinstance(repeat, int) or not 1 <= repeat <= 100:
        raise ValueError(f"repeat: {repeat!r} is not allowed; allowed: an integer in [1, 100]")
    cli = _command_line()
    out: dict[str, float] = {}
    out["import_numpy"] = _best(lambda: _run([sys.executable, "-c", "import numpy"]), repeat)
    out["help"] = _best(lambda: _run([*cli, "--help"]), repeat)
    out["help_over_numpy"] = out["help"] / out["import_numpy"]

    def pool() -> None:
        with process_pool(workers):
            pass

    out["pool_ready"] = _best(pool, repeat)
    with tempfile.TemporaryDirectory(prefix="quadbench-startup-") as tmp:
        runs = itertools.count()  # a new output directory each time: tune never overwrites
        for w, key in ((1, "tune_1_worker"), (2, "tune_2_workers")):
            args = [*cli, "tune", *SHORT_TUNE, "--workers", str(w), "--no-progress"]
            out[key] = _best(lambda a=args: _run([*a, "--out", f"{tmp}/{next(runs)}"]), repeat)
    out["tune_2_over_1"] = out["tune_2_workers"] / out["tune_1_worker"]
    one = example_gains("bsc")[None, :]
    for engine in ("auto", "scalar"):
        out[f"one_row_{engine}"] = _best(lambda e=engine: evaluate("bsc", one, engine=e), repeat)
    out["one_row_auto_over_scalar"] = out["one_row_auto"] / out["one_row_scalar"]
    assert np.isfinite(list(out.values())).all()
    return out

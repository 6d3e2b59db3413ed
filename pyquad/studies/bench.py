"""Engine speed: whole 20 s simulations on one core, per controller, in the scalar
reference engine and the batched SIMD engine side by side."""

from __future__ import annotations

import time

import numpy as np

from .. import _core
from ..controllers import resolve_controller
from ..engine import CONTROLLERS, evaluate
from ..gains import example_gains
from ..jit import interpreted, is_compiled_law
from ..names import controller_label
from ..values import thread_count

#: The most runs ``run_bench`` times per controller (``repeat``) and compares in one batch
#: (``batch``): both are held as arrays of gains, so a larger count would exhaust memory.
MAX_REPEAT = 100_000
MAX_BATCH = 100_000


def _timed(fn, repeat: int = 3) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


#: Runs per engine call. A call runs with the GIL released, where Ctrl-C is not seen, so
#: the runs are timed in slices of this many (about 0.3 s of scalar 20 s runs; a multiple
#: of every SIMD width) and Ctrl-C stops a bench between two slices.
SLICE = 64


def _path(ctrl) -> str:
    """How the batched engine flies a law it flies (see run_bench)."""
    return "lanes" if isinstance(ctrl, str) and ctrl in _core.batched_controllers() else "by lane"


def _engine_row(ctrl, scenario, duration, dt, repeat: int, engine: str, threads=1) -> dict | None:
    """Runs per second of ``repeat`` identical runs (no early abandon) in one engine (the
    batched one on ``threads`` kernels)."""
    many = np.repeat(example_gains(ctrl)[None, :], repeat, axis=0)

    def run(gains: np.ndarray):
        return evaluate(ctrl, gains, scenario, duration=duration, dt=dt, engine=engine,
                        threads=threads)  # fmt: skip

    def run_all() -> tuple[int, str]:
        """Every run, a slice at a time: the steps flown and the first run's status."""
        steps, status = 0, ""
        for a in range(0, repeat, SLICE):
            res = run(many[a : a + SLICE])
            steps += int(res.steps.sum())
            status = status or str(res.status[0])
        return steps, status

    try:
        run(many[:1])  # warm-up (and: is this engine available for this law?)
    except ValueError:
        return None
    steps, status = run_all()
    seconds = _timed(run_all)
    return {
        "sims_per_s": repeat / seconds,
        "ms_per_sim": 1e3 * seconds / repeat,
        "ns_per_step": 1e9 * seconds / steps,
        "status": status,
    }


def _forms(controllers: tuple) -> list[tuple]:
    """(law, row label) per controller; a compiled law (pyquad.jit) twice, compiled and
    interpreted ("pd_jit/interpreted", its step run over NumPy arrays), side by side."""
    out = []
    for ctrl in controllers:
        label = controller_label(ctrl)
        out.append((ctrl, label))
        resolved = resolve_controller(ctrl)
        if is_compiled_law(resolved):
            out.append((interpreted(resolved), f"{label}/interpreted"))
    return out


def run_bench(
    repeat: int = 32,
    batch: int = 80,
    duration: float = 20.0,
    dt: float = 0.001,
    controllers: tuple = CONTROLLERS,
    scenario: str = "nominal",
    simd: str = "auto",
    threads: int = 1,
) -> list[dict]:
    """Per controller, on one core: 20 s runs per second of the example gains (``repeat``
    runs, no early abandon, best of 3 timings) in the scalar engine and in the batched
    SIMD one (``simd``: "auto", the CPU's best, or a narrower target such as "avx2"), and
    the speed-up. ``batched_path`` says how the batched engine flies the law: "lanes" (its
    lane code, cpp/batch/lanes/), "by lane" (the batched engine stepping each lane's scalar
    law: mpc, compiled Python laws, C++ plugins) or None (an interpreted Python law, whose
    batched columns are None). A compiled law (pyquad.jit) is timed compiled and
    interpreted, side by side.
    ``batch`` is kept for the command line's sake: the batched engine's own batch is
    ``repeat``. ``scenario`` (a name or file) times its features: compare ns per step,
    since a run that diverges stops early. ``threads`` > 1 flies the batched engine's runs
    on that many kernels at once (``pyquad.evaluate``'s threads; the scalar engine stays on
    one core), to measure how it scales: its ns per step are then wall time per step."""
    threads = thread_count(threads)
    for name, value, most in (("repeat", repeat, MAX_REPEAT), ("batch", batch, MAX_BATCH)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise ValueError(
                f"{name}: {value!r} is not allowed; allowed: an integer in [1, {most}]"
            )
        if not 1 <= value <= most:
            raise ValueError(f"{name}: {value} is not allowed; allowed: an integer in [1, {most}]")
    before = _core.simd_target()
    _core.set_simd_target(simd)
    try:
        target, lanes = _core.simd_target(), _core.simd_lanes()
        rows = []
        for ctrl, label in _forms(controllers):
            scalar = _engine_row(ctrl, scenario, duration, dt, repeat, "scalar")
            fast = _engine_row(ctrl, scenario, duration, dt, repeat, "batched", threads)
            assert scalar is not None
            rows.append(
                {
                    "controller": label,
                    "scenario": scenario,
                    "simd": target if fast else "scalar",
                    "lanes": lanes if fast else 1,
                    "threads": threads if fast else 1,
                    "batched_path": None if not fast else _path(ctrl),
                    **scalar,
                    "batched_sims_per_s": fast["sims_per_s"] if fast else None,
                    "batched_ns_per_step": fast["ns_per_step"] if fast else None,
                    "speedup": fast["sims_per_s"] / scalar["sims_per_s"] if fast else None,
                }
            )
    finally:
        _core.set_simd_target(before)
    return rows

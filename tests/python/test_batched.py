"""The batched SIMD engine against the scalar reference engine.

The two engines share their arithmetic to the last operation: the scalar engine computes
sin, cos, atan, atan2 and tanh as one lane of the kernel's xsimd functions
(cpp/model/kmath.hpp), divides by constants as the kernel does (products with
reciprocals) and clamps, sums and multiplies in the kernel's order. So every run gives
bit for bit the same status, steps, stop reason, t_end, ITSE, cost and effort in both,
random gains in chaotic or diverging runs included - which is what these tests demand.
"""

from __future__ import annotations

import numpy as np
import pytest

from pyquad import _core
from pyquad.engine import evaluate, param_spec
from pyquad.gains import example_gains
from pyquad.scenarios import builtin_scenarios, load_scenario
from pyquad.shipped import tuned_gains

LAWS = tuple(_core.batched_controllers())  # every law with a lane (cpp/batch/lanes/list.hpp)
FIELDS = ("itse", "cost", "t_end")  # compared bit for bit between batches
EFFORTS = ("peak_thrust", "peak_rotor_speed", "thrust_rms_deviation", "rotor_energy")


def random_gains(ctrl: str, n: int, seed: int) -> np.ndarray:
    spec = param_spec(ctrl)
    lo, hi = np.asarray(spec.lower), np.asarray(spec.upper)
    rng = np.random.default_rng(seed)
    rows = lo + (hi - lo) * rng.random((n, len(lo)))
    return np.vstack([example_gains(ctrl), tuned_gains(ctrl), rows])


def assert_identical(ref, fast, what) -> None:
    """Every field of two results equal to the last bit (NaN where NaN)."""
    np.testing.assert_array_equal(fast.status, ref.status, err_msg=str(what))
    np.testing.assert_array_equal(fast.steps, ref.steps, err_msg=str(what))
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(fast, f), getattr(ref, f), err_msg=f"{what} {f}")
    for f in EFFORTS:
        np.testing.assert_array_equal(fast.effort[f], ref.effort[f], err_msg=f"{what} {f}")


def batched_scenarios() -> list[str]:
    """The shipped scenarios on the paper's plant (test_rigid_batched.py holds the
    rigid-body ones)."""
    return [
        s for s in sorted(builtin_scenarios()) if load_scenario(s).data["plant"]["model"] == "paper"
    ]


@pytest.mark.parametrize("scenario", batched_scenarios())
def test_batched_equals_scalar_bit_for_bit(scenario):
    """Example, tuned and uniformly random gains of every law, in every shipped scenario:
    the random rows include chaotic limit cycles, saturated rotors and diverging runs, which
    amplify any last-bit difference, so only identical arithmetic passes."""
    statuses = set()
    for ctrl in LAWS:
        gains = random_gains(ctrl, 30, seed=LAWS.index(ctrl))
        ref = evaluate(ctrl, gains, scenario, engine="scalar")
        fast = evaluate(ctrl, gains, scenario, engine="batched")
        assert_identical(ref, fast, (ctrl, scenario))
        statuses |= set(ref.status)
    assert "diverged" in statuses and "ok" in statuses, statuses  # runs that blow up and fly


def test_batched_equals_scalar_with_caps_seeds_and_thresholds():
    for ctrl in ("pid", "ismc", "geo"):
        gains = random_gains(ctrl, 20, seed=5)
        tuned = evaluate(ctrl, gains[1:2], "robust").itse[0]
        thresholds = np.where(np.arange(len(gains)) % 2 == 0, 3.0 * tuned, np.inf)
        kw = dict(seed=4, thresholds=thresholds, max_rotor_speed=1277.0)
        ref = evaluate(ctrl, gains, "robust", engine="scalar", **kw)
        fast = evaluate(ctrl, gains, "robust", engine="batched", **kw)
        assert "abandoned" in set(ref.status), ctrl
        assert_identical(ref, fast, ctrl)


def test_a_row_does_not_depend_on_its_batch():
    """Chunks of any size give every row bit for bit the same result: the lanes never
    mix (so 1 or 2 workers, which cut a batch differently, agree exactly)."""
    for ctrl in ("bsc", "geo", "smc"):
        gains = random_gains(ctrl, 21, seed=7)
        thresholds = np.where(np.arange(len(gains)) % 3 == 0, 0.05, np.inf)
        whole = evaluate(ctrl, gains, "robust", thresholds=thresholds, engine="batched")
        for size in (1, 3, 5):
            for start in range(0, len(gains), size):
                part = slice(start, start + size)
                got = evaluate(ctrl, gains[part], "robust", thresholds=thresholds[part])
                for f in FIELDS:
                    np.testing.assert_array_equal(getattr(got, f), getattr(whole, f)[part])
                np.testing.assert_array_equal(got.steps, whole.steps[part])
                np.testing.assert_array_equal(got.status, whole.status[part])


@pytest.mark.parametrize("scenario", ["robust", "realistic-gusty", "realistic-step"])
def test_kernels_on_threads_sharing_the_rows_give_the_same_bits(scenario):
    """threads > 1: kernels on threads of their own take rows from one queue (and make,
    extend and let go of the scenario's tables as they get there); each row flies the same
    run whichever kernel and lane it lands in."""
    for ctrl in ("bsc", "geo", "mpc"):
        gains = random_gains(ctrl, 23, seed=11)
        thresholds = np.where(np.arange(len(gains)) % 4 == 0, 0.05, np.inf)
        kw = dict(duration=2.0, seed=2, thresholds=thresholds)
        ref = evaluate(ctrl, gains, scenario, engine="scalar", **kw)
        for threads in (2, 3, 8):
            fast = evaluate(ctrl, gains, scenario, engine="batched", threads=threads, **kw)
            assert_identical(ref, fast, (ctrl, scenario, threads))
    for bad in (0, 257, True, 2.0, "2", None):
        with pytest.raises(ValueError, match="threads: .* not allowed; allowed: an integer from 1"):
            evaluate("bsc", example_gains("bsc")[None, :], threads=bad)


def test_abandon_and_divergence_as_the_scalar_engine():
    gains = random_gains("bsc", 30, seed=3)
    tuned = evaluate("bsc", gains[1:2], "nominal").itse[0]
    thresholds = np.full(len(gains), 50.0 * tuned)
    ref = evaluate("bsc", gains, "nominal", thresholds=thresholds, engine="scalar")
    fast = evaluate("bsc", gains, "nominal", thresholds=thresholds, engine="batched")
    assert {"ok", "abandoned", "diverged"} <= set(ref.status)
    assert_identical(ref, fast, "bsc")


def test_every_target_agrees_bit_for_bit():
    """Every instruction set of this CPU gives the same results to the last bit (no target
    uses fused multiply-adds), so a result tuned on AVX-512 reproduces on AVX2 or SSE2."""
    gains = random_gains("ibsc", 6, seed=11)
    ref = evaluate("ibsc", gains, "robust", engine="scalar")
    best = _core.simd_target()
    try:
        first = None
        for target in _core.simd_targets():
            _core.set_simd_target(target)
            assert _core.simd_target() == target
            got = evaluate("ibsc", gains, "robust", engine="batched")
            assert_identical(ref, got, target)
            first = first or got
            np.testing.assert_array_equal(got.itse, first.itse)
            np.testing.assert_array_equal(got.effort["peak_thrust"], first.effort["peak_thrust"])
        _core.set_simd_target("scalar")
        with pytest.raises(ValueError, match="batched.*not available"):
            evaluate("ibsc", gains, "robust", engine="batched")
        got = evaluate("ibsc", gains, "robust")  # auto: the scalar engine
        np.testing.assert_array_equal(got.itse, ref.itse)
    finally:
        _core.set_simd_target(best)


def test_bad_engine_and_target_names():
    with pytest.raises(ValueError, match="engine: 'fast' is not allowed; allowed: auto"):
        evaluate("bsc", example_gains("bsc")[None, :], engine="fast")
    with pytest.raises(ValueError, match="'mmx' is not available; allowed: auto, scalar"):
        _core.set_simd_target("mmx")
    assert _core.simd_lanes() >= 1


def test_python_laws_keep_the_scalar_engine():
    from python_laws import Hover

    gains = np.zeros((1, len(param_spec(Hover))))
    assert evaluate(Hover, gains).status[0] in ("ok", "diverged")
    with pytest.raises(ValueError, match="'batched' is not available"):
        evaluate(Hover, gains, engine="batched")

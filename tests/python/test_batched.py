"""The batched SIMD engine against the scalar reference engine.

The two differ only in the last bits of sin, cos, atan and tanh, so a run agrees to
the extent that it does not amplify last-bit differences. The scalar engine's own
sensitivity measures that: the same run with every gain moved by one unit in the last
place (last-bit changes in the law's output at every step, as the engines' are).

- Every run that this change does not move to another status or step count must end
  the same in both engines: same status, steps, stop reason, t_end and so cost.
- A run that flies the whole time (ok) or is abandoned must agree to 1e-9 in ITSE and
  in each effort measure that the 1-ulp change moves by at most 1e-10 (well-conditioned).
  A run it moves more (the chaotic bounded limit cycle of a badly tuned law, saturated
  rotors) may differ by what the run itself amplifies: within 1e3 times that effect.
- A diverged run's partial ITSE and effort are those of a blow-up and are not compared.
"""

from __future__ import annotations

import numpy as np
import pytest

from pyquad import _core
from pyquad.engine import evaluate, param_spec
from pyquad.gains import example_gains
from pyquad.scenarios import builtin_scenarios
from pyquad.shipped import tuned_gains

LAWS = ("pid", "bsc", "ibsc", "smc", "ismc", "geo")
FIELDS = ("itse", "cost", "t_end")  # compared bit for bit between batches
EFFORTS = ("peak_thrust", "peak_rotor_speed", "thrust_rms_deviation", "rotor_energy")


def random_gains(ctrl: str, n: int, seed: int) -> np.ndarray:
    spec = param_spec(ctrl)
    lo, hi = np.asarray(spec.lower), np.asarray(spec.upper)
    rng = np.random.default_rng(seed)
    rows = lo + (hi - lo) * rng.random((n, len(lo)))
    return np.vstack([example_gains(ctrl), tuned_gains(ctrl), rows])


def ulp_moved(ctrl: str, gains: np.ndarray) -> np.ndarray:
    """Every gain one unit in the last place towards the middle of its range."""
    spec = param_spec(ctrl)
    middle = (np.asarray(spec.lower) + np.asarray(spec.upper)) / 2
    return np.nextafter(gains, np.broadcast_to(middle, gains.shape))


def rel(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a - b) / np.maximum(np.abs(a), 1e-300)


@pytest.mark.parametrize("scenario", sorted(builtin_scenarios()))
def test_batched_agrees_with_scalar_on_well_conditioned_runs(scenario):
    for ctrl in LAWS:
        gains = random_gains(ctrl, 14, seed=LAWS.index(ctrl))
        ref = evaluate(ctrl, gains, scenario, engine="scalar")
        again = evaluate(ctrl, ulp_moved(ctrl, gains), scenario, engine="scalar")
        fast = evaluate(ctrl, gains, scenario, engine="batched")
        same = (ref.status == again.status) & (ref.steps == again.steps)
        assert same.sum() >= len(same) // 2, (ctrl, scenario, same.sum())
        np.testing.assert_array_equal(fast.status[same], ref.status[same])
        np.testing.assert_array_equal(fast.steps[same], ref.steps[same])
        np.testing.assert_allclose(fast.t_end[same], ref.t_end[same], rtol=0, atol=1e-12)
        np.testing.assert_allclose(
            fast.cost[same & (ref.status == "diverged")],
            ref.cost[same & (ref.status == "diverged")],
            rtol=1e-12,
        )
        flew = same & (ref.status != "diverged")
        pairs = [("itse", ref.itse, again.itse, fast.itse)]
        pairs += [(f, ref.effort[f], again.effort[f], fast.effort[f]) for f in EFFORTS]
        for f, a, b, c in pairs:
            nudge, gap = rel(a, b), rel(a, c)
            steady = flew & (nudge <= 1e-10)
            assert gap[steady].max(initial=0.0) <= 1e-9, (ctrl, scenario, f, gap[steady].max())
            loose = flew & ~steady
            assert (gap[loose] <= 1e3 * nudge[loose]).all(), (ctrl, scenario, f)
        # The example and the tuned gains fly well-conditioned runs in the paper's scenarios.
        if scenario in ("nominal", "robust"):
            assert (rel(ref.itse, fast.itse)[:2] <= 1e-9).all(), (ctrl, scenario)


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


def test_abandon_and_divergence_as_the_scalar_engine():
    gains = random_gains("bsc", 30, seed=3)
    tuned = evaluate("bsc", gains[1:2], "nominal").itse[0]
    thresholds = np.full(len(gains), 50.0 * tuned)
    ref = evaluate("bsc", gains, "nominal", thresholds=thresholds, engine="scalar")
    fast = evaluate("bsc", gains, "nominal", thresholds=thresholds, engine="batched")
    assert {"ok", "abandoned", "diverged"} <= set(ref.status)
    np.testing.assert_array_equal(ref.status, fast.status)
    np.testing.assert_array_equal(ref.steps, fast.steps)
    np.testing.assert_allclose(fast.t_end, ref.t_end, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.cost, ref.cost, rtol=1e-9)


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
            np.testing.assert_allclose(got.itse[:2], ref.itse[:2], rtol=1e-9)
            np.testing.assert_array_equal(got.status[:2], ref.status[:2])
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

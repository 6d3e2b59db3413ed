"""The batched SIMD engine on the rigid-body plant (docs/model.md, "The rigid-body plant")
against the scalar reference engine: the shipped `realistic` scenarios (a 5.2 kg rigid
airframe, rotor lag, rotor cap, noisy motion capture and IMU at their own rates and
delays) and variants with gusts, drag and no lag, every law, a few hundred random gains
rows inside each law's bounds. Both engines share the rigid body's arithmetic
(cpp/batch/kernel_rigid.hpp, cpp/model/rigid_body.cpp), so every field agrees bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from pyquad import _core
from pyquad.engine import evaluate, param_spec
from pyquad.gains import example_gains
from pyquad.shipped import tuned_gains

LAWS = tuple(_core.batched_controllers())  # every law with a lane (cpp/batch/lanes/list.hpp)
FIELDS = ("itse", "cost", "t_end", "steps", "status")
EFFORTS = ("peak_thrust", "peak_rotor_speed", "thrust_rms_deviation", "rotor_energy")


def rows(ctrl: str, n: int, seed: int) -> np.ndarray:
    """The example and tuned gains, n uniform rows inside the bounds (most diverge) and
    n // 4 rows around the example gains (most fly for a while)."""
    spec = param_spec(ctrl)
    lo, hi = np.asarray(spec.lower), np.asarray(spec.upper)
    rng = np.random.default_rng(seed)
    uniform = lo + (hi - lo) * rng.random((n, len(lo)))
    near = np.clip(example_gains(ctrl) * rng.uniform(0.7, 1.3, (n // 4, len(lo))), lo, hi)
    return np.vstack([example_gains(ctrl), tuned_gains(ctrl), uniform, near])


def assert_identical(ref, fast, what) -> None:
    """Every field equal to the last bit (NaN where NaN)."""
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(fast, f), getattr(ref, f), err_msg=f"{what} {f}")
    for f in EFFORTS:
        np.testing.assert_array_equal(fast.effort[f], ref.effort[f], err_msg=f"{what} {f}")


@pytest.mark.parametrize("ctrl", LAWS)
def test_realistic_batched_equals_scalar_bit_for_bit(ctrl):
    gains = rows(ctrl, 240, seed=LAWS.index(ctrl))
    ref = evaluate(ctrl, gains, "realistic", engine="scalar")
    fast = evaluate(ctrl, gains, "realistic", engine="batched")
    assert_identical(ref, fast, ctrl)
    assert len(set(ref.t_end)) > 20  # the runs end at many different steps


@pytest.mark.parametrize("ctrl", LAWS)
def test_realistic_tw25_with_thresholds_and_a_seed(ctrl):
    gains = rows(ctrl, 60, seed=100 + LAWS.index(ctrl))
    first = evaluate(ctrl, gains[:1], "realistic-tw25", engine="scalar").itse[0]
    thresholds = np.where(np.arange(len(gains)) % 3 == 0, 0.5 * first, np.inf)
    kw = dict(seed=9, thresholds=thresholds)
    ref = evaluate(ctrl, gains, "realistic-tw25", engine="scalar", **kw)
    fast = evaluate(ctrl, gains, "realistic-tw25", engine="batched", **kw)
    assert "abandoned" in set(ref.status) and "diverged" in set(ref.status)
    assert_identical(ref, fast, ctrl)


GUSTY = {
    "description": "the paper's vehicle as a rigid body in gusts, drag, no rotor lag",
    "plant": {"model": "rigid_body", "linear_drag": [0.2, 0.2, 0.4]},
    "disturbance": [
        {
            "kind": "gust",
            "intensity": [1.0, 1.0, 0.5],
            "length_scale": [50.0, 50.0, 20.0],
            "mean_wind": [2.0, 0.0, 0.0],
        },
    ],
    "sensors": {"position_noise": 1e-4, "attitude_bias": 0.002, "imu": {"sample_rate": 500.0}},
}


@pytest.fixture(scope="module")
def gusty_file(tmp_path_factory):
    import tomli_w

    path = tmp_path_factory.mktemp("rigid") / "gusty.toml"
    path.write_bytes(tomli_w.dumps(GUSTY).encode())
    return str(path)


@pytest.mark.parametrize("ctrl", ("bsc", "ismc", "geo"))
def test_rigid_body_in_gusts_without_lag(ctrl, gusty_file):
    gains = rows(ctrl, 40, seed=200 + LAWS.index(ctrl))
    ref = evaluate(ctrl, gains, gusty_file, duration=5.0, engine="scalar")
    fast = evaluate(ctrl, gains, gusty_file, duration=5.0, engine="batched")
    assert "ok" in set(ref.status) and "diverged" in set(ref.status)
    assert_identical(ref, fast, ctrl)


def test_every_target_flies_the_rigid_body_alike():
    gains = rows("geo", 12, seed=300)
    ref = evaluate("geo", gains, "realistic", engine="scalar")
    best = _core.simd_target()
    try:
        for target in _core.simd_targets():
            _core.set_simd_target(target)
            assert_identical(ref, evaluate("geo", gains, "realistic", engine="batched"), target)
    finally:
        _core.set_simd_target(best)

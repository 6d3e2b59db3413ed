"""Property-based tests over the engine face's argument space: every input is either
refused with a ValueError naming the argument, or accepted and gives finite numbers.
No input may crash, hang, be silently coerced (booleans, complex numbers, strings
passing as numbers) or put a non-finite number into a result."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pyquad

# Derandomized: the same examples on every run, so CI never meets a case first.
FAST = settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)

JUNK = st.one_of(
    st.none(),
    st.booleans(),
    st.complex_numbers(allow_nan=False, allow_infinity=False).filter(lambda z: z.imag != 0),
    st.text(max_size=5),
    st.just("1.5"),
    st.just([1.0]),
    st.just({"a": 1}),
    st.floats(allow_nan=True, allow_infinity=True).filter(lambda x: not math.isfinite(x)),
)


def refused(fn, name: str) -> None:
    with pytest.raises(ValueError) as err:
        fn()
    assert name in str(err.value), f"the error does not name {name!r}: {err.value}"


@FAST
@given(seed=st.one_of(JUNK, st.integers(min_value=-(2**70), max_value=2**70)))
def test_seeds_are_integers_in_range_or_refused(seed):
    gains = pyquad.example_gains("bsc")
    # None: the scenario file's seed.
    valid = (
        seed is None or isinstance(seed, int) and not isinstance(seed, bool) and 0 <= seed < 2**64
    )
    call = lambda: pyquad.evaluate("bsc", [gains], "robust", duration=0.05, seed=seed)  # noqa: E731
    if valid:
        assert np.isfinite(call().itse).all()
    else:
        refused(call, "seed")


@FAST
@given(value=JUNK)
def test_non_real_gains_are_refused(value):
    gains = list(pyquad.example_gains("bsc"))
    gains[4] = value
    refused(lambda: pyquad.simulate("bsc", gains, duration=0.05), "gains")
    refused(lambda: pyquad.evaluate("bsc", [gains], duration=0.05), "gains")


@FAST
@given(value=JUNK, which=st.sampled_from(["duration", "dt", "itse_threshold", "max_rotor_speed"]))
def test_non_real_settings_are_refused(value, which):
    if value is None:
        return  # None: no threshold, or the scenario file's value
    if which in ("itse_threshold", "max_rotor_speed") and value == math.inf:
        return  # inf: explicitly no threshold / no limit (documented, as for evaluate)
    kwargs = {"duration": 0.05, which: value}
    refused(lambda: pyquad.simulate("bsc", pyquad.example_gains("bsc"), **kwargs), which)


@FAST
@given(
    duration=st.floats(1e-4, 5.0),
    dt=st.sampled_from([1e-4, 5e-4, 1e-3, 2e-3, 5e-3]),
    limit=st.one_of(st.none(), st.floats(300.0, 5000.0)),
    scenario=st.sampled_from(["nominal", "robust"]),
)
def test_accepted_runs_give_finite_numbers(duration, dt, limit, scenario):
    gains = pyquad.example_gains("smc")
    try:
        res = pyquad.simulate(
            "smc", gains, scenario, duration=duration, dt=dt, max_rotor_speed=limit
        )
    except ValueError as exc:
        assert "dt" in str(exc) or "duration" in str(exc)
        return
    assert math.isfinite(res.itse) and math.isfinite(res.cost) and math.isfinite(res.t_end)
    for arr in (res.state, res.U, res.errors, res.rotor_speeds):
        assert np.isfinite(arr).all()


@FAST
@given(bad=st.sampled_from([np.nan, np.inf, -np.inf]), where=st.sampled_from(["s0", "U", "d"]))
def test_integrate_plant_refuses_non_finite_inputs(bad, where):
    s0 = np.zeros(12)
    U = np.tile([5.2 * 9.81, 0, 0, 0], (5, 1)).astype(float)
    d = np.zeros((5, 3))
    {"s0": s0, "U": U, "d": d}[where].flat[0] = bad
    refused(lambda: pyquad.integrate_plant(s0, U, disturbance=d), "")


def test_simulate_refuses_a_recording_too_large_for_memory():
    with pytest.raises(ValueError, match="recording") as err:
        pyquad.simulate("bsc", pyquad.example_gains("bsc"), duration=3600.0, dt=1e-5)
    assert "GB" in str(err.value)


@FAST
@given(value=st.one_of(JUNK, st.floats(-1e6, 1e6)))
def test_save_gains_writes_only_valid_gains(tmp_path_factory, value):
    path = tmp_path_factory.mktemp("g") / "g.json"
    gains = list(pyquad.example_gains("bsc"))
    gains[0] = value
    spec = pyquad.param_spec("bsc")
    ok = (
        isinstance(value, float)
        and math.isfinite(value)
        and spec.lower[0] <= value <= spec.upper[0]
    )
    if ok:
        pyquad.save_gains(path, "bsc", gains)
        assert pyquad.load_gains(path)[1][0] == value
    else:
        refused(lambda: pyquad.save_gains(path, "bsc", gains), "x.a1")
        assert not path.exists()


def test_deeply_nested_gains_file_is_a_clear_error(tmp_path):
    path = tmp_path / "deep.json"
    path.write_text("[" * 100000 + "]" * 100000)
    with pytest.raises(ValueError, match=str(path.name)):
        pyquad.load_gains(path)


def test_results_serialise_as_strict_json():
    res = pyquad.simulate("bsc", pyquad.example_gains("bsc"), duration=0.1)
    json.dumps({"itse": res.itse, "t_end": res.t_end}, allow_nan=False)

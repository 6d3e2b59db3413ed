"""Every kind of bad input raises ValueError naming the parameter and what is allowed."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pyquad

G = pyquad.example_gains("bsc")


def _with(i, value):
    g = G.copy()
    g[i] = value
    return g


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"controller": "nolaw"}, ["controller", "nolaw", "pid, bsc, ibsc, smc, ismc"]),
        ({"scenario": "windy"}, ["scenario", "windy", "nominal, robust"]),
        ({"gains": G[:-1]}, ["gains", "18", "got shape (17,)"]),
        ({"gains": np.append(G, 1.0)}, ["gains", "18"]),
        ({"gains": _with(0, math.nan)}, ["x.a1", "nan", "[0, 100]"]),
        ({"gains": _with(2, 5.0)}, ["x.N", "5", "[10, 100]"]),
        ({"gains": _with(10, -1.0)}, ["phi.a2", "-1", "[0, 100]"]),
        ({"gains": _with(4, math.inf)}, ["y.a2", "inf"]),
        ({"gains": {"x.a1": 1.0}}, ["missing", "x.a2"]),
        ({"gains": {**pyquad.gains_dict("bsc", G), "x.kp": 1.0}}, ["unknown", "x.kp", "x.a1"]),
        ({"gains": ["a"] * 18}, ["gains", "numbers"]),
        ({"duration": 0.0}, ["duration", "0 < duration"]),
        ({"duration": -1.0}, ["duration"]),
        ({"duration": math.nan}, ["duration"]),
        ({"dt": 0.0}, ["dt", "0 < dt"]),
        ({"dt": 0.0007}, ["dt", "whole number of steps"]),
        ({"dt": 0.5}, ["dt", "0.01"]),
        ({"seed": -1}, ["seed", ">= 0"]),
        ({"seed": 1.5}, ["seed"]),
        ({"itse_threshold": math.nan}, ["itse_threshold", "> 0"]),
        ({"itse_threshold": -2.0}, ["itse_threshold"]),
        ({"max_rotor_speed": 0.0}, ["max_rotor_speed", "> 0"]),
    ],
)
def test_simulate_rejects(kwargs, words):
    args = {"controller": "bsc", "gains": G, **kwargs}
    if args["controller"] != "bsc":
        args["gains"] = G
    with pytest.raises(ValueError) as err:
        pyquad.simulate(**args)
    for w in words:
        assert w in str(err.value), (w, str(err.value))


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"gains_batch": np.ones((3, 17))}, ["gains_batch", "(k x 18)", "(3, 17)"]),
        ({"gains_batch": np.ones(18)}, ["gains_batch", "1-D"]),
        ({"gains_batch": np.array([G, _with(1, 200.0)])}, ["gains_batch[1]", "x.a2", "200"]),
        ({"thresholds": [1.0]}, ["thresholds", "2 values"]),
        ({"thresholds": [1.0, math.nan]}, ["thresholds[1]", "> 0"]),
        ({"thresholds": [1.0, 0.0]}, ["thresholds[1]"]),
        ({"scenario": "Robust"}, ["scenario", "nominal, robust"]),
        ({"dt": 0.003}, ["dt", "whole number"]),
    ],
)
def test_evaluate_rejects(kwargs, words):
    args = {"controller": "bsc", "gains_batch": np.array([G, G]), **kwargs}
    with pytest.raises(ValueError) as err:
        pyquad.evaluate(**args)
    for w in words:
        assert w in str(err.value), (w, str(err.value))


def test_nothing_runs_before_validation_fails():
    # A bad last row must fail the whole batch before any simulation: fast, no partial result.
    batch = np.repeat(G[None, :], 500, axis=0)
    batch[-1, 0] = math.nan
    with pytest.raises(ValueError, match=r"gains_batch\[499\]"):
        pyquad.evaluate("bsc", batch)


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"state0": np.zeros(11)}, ["state0", "12"]),
        ({"state0": np.full(12, math.nan)}, ["state0", "finite"]),
        ({"inputs": np.zeros((5, 3))}, ["inputs", "n x 4"]),
        ({"inputs": np.full((5, 4), math.inf)}, ["inputs", "finite"]),
        ({"dt": -1e-3}, ["dt", "> 0"]),
        ({"mass": 0.0}, ["mass", "> 0"]),
        ({"disturbance": np.zeros((4, 3))}, ["disturbance", "n = 5"]),
    ],
)
def test_integrate_plant_rejects(kwargs, words):
    args = {"state0": np.zeros(12), "inputs": np.zeros((5, 4)), **kwargs}
    with pytest.raises(ValueError) as err:
        pyquad.integrate_plant(**args)
    for w in words:
        assert w in str(err.value), (w, str(err.value))


def test_param_spec_rejects_unknown_controller():
    with pytest.raises(ValueError, match="allowed: pid, bsc, ibsc, smc, ismc"):
        pyquad.param_spec("nolaw")


def test_gains_files(tmp_path):
    good = tmp_path / "g.json"
    pyquad.save_gains(good, "bsc", G, note="x")
    assert pyquad.load_gains(good)[0] == "bsc"
    np.testing.assert_array_equal(pyquad.load_gains(good)[1], G)
    cases = {
        "missing.json": None,
        "broken.json": "{not json",
        "shape.json": "[1, 2]",
        "ctrl.json": '{"controller": "nolaw", "gains": {}}',
        "names.json": '{"controller": "bsc", "gains": {"x.a1": 1}}',
    }
    for name, text in cases.items():
        p = tmp_path / name
        if text is not None:
            p.write_text(text)
        with pytest.raises(ValueError) as err:
            pyquad.load_gains(p)
        assert name in str(err.value)

"""Effort-bounded tuning: the bounds parse or are refused clearly, the feasibility rule
ranks feasible < infeasible (nearer misses first) < diverged, a bounded tune returns gains
within the bound where the unbounded one exceeds it, and it resumes exactly."""

from __future__ import annotations

import json

import numpy as np
import pytest

import pyquad
from pyquad.tuning import TuningError, tune
from pyquad.tuning.effort import bounded_cost, parse_max_effort


def test_bounds_parse_from_text_and_mappings():
    assert parse_max_effort("peak_tw=3, rotor_energy=2e4") == {
        "peak_tw": 3.0,
        "rotor_energy": 2e4,
    }
    assert parse_max_effort({"thrust_rms": 10}) == {"thrust_rms": 10.0}
    assert parse_max_effort(None) is None


@pytest.mark.parametrize(
    "bad,words",
    [
        ("thrust=3", "unknown name 'thrust'"),
        ("peak_tw", "NAME=BOUND"),
        ("peak_tw=0", "a finite number > 0"),
        ("peak_tw=nan", "a finite number > 0"),
        ({"peak_tw": True}, "a finite number > 0"),
        (3.0, "NAME=BOUND"),
    ],
)
def test_bad_bounds_are_refused_by_name(bad, words):
    with pytest.raises(TuningError, match=words):
        parse_max_effort(bad)


def test_the_feasibility_rule_orders_feasible_infeasible_diverged():
    kb = 10.0
    itse = np.array([9.9, 0.1, 0.1, 0.1, 15.0, 11.0])
    diverged = np.array([False, False, False, False, True, False])
    abandoned = np.array([False, False, False, False, False, True])
    excess = np.array([0.0, 0.0, 0.5, 2.0, 0.0, 1.0])
    c = bounded_cost(itse, diverged, abandoned, excess, kb)
    assert c[1] < c[0] < kb  # feasible: by ITSE
    assert kb < c[2] < c[3] < 2 * kb  # infeasible: behind every feasible, nearer first
    assert c[4] > 2 * kb + 15.0 - 1e-12  # diverged: behind every infeasible
    assert c[5] == 11.0  # abandoned: its partial ITSE, already above its parent


def small(tmp_path, name, **kw):
    args = dict(population=20, iterations=14, duration=3.0, workers=1, progress=False)
    args.update(kw)
    return tune("bsc", out_dir=tmp_path / name, **args)


def peak_tw(gains, duration=3.0):
    res = pyquad.simulate("bsc", gains, duration=duration)
    return res.effort["peak_thrust"] / (5.2 * 9.81)


def test_a_bounded_tune_keeps_its_bound_and_resumes_exactly(tmp_path):
    free = small(tmp_path, "free")
    bounded = small(tmp_path, "bounded", max_effort="peak_tw=4")
    assert peak_tw(free.best_gains) > 4.0  # the bound binds on this budget
    assert pyquad.simulate("bsc", bounded.best_gains, duration=3.0).status == "ok"
    assert peak_tw(bounded.best_gains) <= 4.0
    assert bounded.best_itse >= free.best_itse
    # The same run in two sessions: identical gains; a resume with other bounds is refused.
    small(tmp_path, "halves", max_effort="peak_tw=4", iterations=7)
    with pytest.raises(TuningError, match="max_effort"):
        small(tmp_path, "halves", max_effort="peak_tw=5", resume=True)
    again = small(tmp_path, "halves", max_effort="peak_tw=4", resume=True)
    np.testing.assert_array_equal(again.best_gains, bounded.best_gains)
    doc = json.loads((tmp_path / "halves" / "bsc" / "checkpoint.json").read_text())
    assert doc["settings"]["max_effort"] == {"peak_tw": 4.0}
    gains_doc = json.loads((tmp_path / "bounded" / "bsc" / "gains.json").read_text())
    assert "--max-effort peak_tw=4" in gains_doc["command"]

"""Random scenario documents (hypothesis): every one is either refused by the file check
(the schema, then the engine's own setup: ``load_scenario``) with a ScenarioError naming the
file, or accepted and then flown by the engine without any further error - no value passes
the file check to fail later in Python or C++ (issue 24, class 1). A small sample by
default, a large one with ``-m slow``; the schema alone let through, and this test found,
``tilt_limit = 5e-324`` (0 rad) and a lemniscate's ``omega = 9e307`` (an infinite speed)."""

from __future__ import annotations

import math
import tempfile
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w
from conftest import record_fault
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pyquad
from pyquad.scenario_schema import DISTURBANCES, SECTIONS, SENSOR_GROUPS, TRAJECTORIES
from pyquad.scenarios import Scenario, ScenarioError, engine_check, validate_scenario

SPECIAL = [0.0, 1.0, -1.0, 0.001, 0.002, 0.01, 20.0, 45.0, 89.999, 90.0, 1e-9, 5e-324, 1e308]
SPECIAL += [2**63, 2**64, -(2**63), int("9" * 400), "none", "filtered", "exact", "rad/s", "Hz"]
SPECIAL += ["paper", "once", "shared-step", "per-axis-step", ""]

leaf = st.one_of(
    st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=0.0, max_value=50.0),
    st.sampled_from(SPECIAL),
    st.text(max_size=6),
)
value = st.recursive(
    leaf,
    lambda inner: st.one_of(
        st.lists(inner, max_size=13),
        st.dictionaries(st.text(min_size=1, max_size=4), inner, max_size=3),
    ),
    max_leaves=16,
)


def near_valid(check: Any) -> st.SearchStrategy:
    """Values on and inside the rule ``check`` carries (scenario_schema's tags), extremes
    included: most are allowed, so that the engine is reached with them."""
    kind = getattr(check, "kind", None)
    if kind == "optional":
        return st.one_of(st.just(check.word), near_valid(check.inner))
    if kind == "real":
        lo, hi = max(check.lo, -1e308), min(check.hi, 1e308)
        edges = [lo, hi, math.nextafter(lo, math.inf), math.nextafter(hi, -math.inf)]
        return st.one_of(st.floats(lo, hi), st.sampled_from(edges))
    if kind == "integer":
        return st.integers(check.lo, check.hi)
    if kind == "choice":
        return st.sampled_from(check.names)
    if kind == "vector":
        return st.lists(near_valid(check.element), min_size=check.n, max_size=check.n)
    return value


def table(keys: dict[str, Any]) -> st.SearchStrategy[dict[str, Any]]:
    """Some of a section's keys (and now and then an unknown one), each a random value or,
    more often, one on or inside its rule."""
    key = st.sampled_from([*keys, "unknown_key"])

    def one(k: str) -> st.SearchStrategy:
        rule = getattr(keys.get(k), "check", None)
        return st.one_of(value, near_valid(rule), near_valid(rule)) if rule else value

    return st.lists(key, max_size=3, unique=True).flatmap(
        lambda ks: st.fixed_dictionaries({k: one(k) for k in ks})
    )


def kinded(kinds: dict[str, dict[str, Any]]) -> st.SearchStrategy[dict[str, Any]]:
    return st.sampled_from(sorted(kinds)).flatmap(
        lambda k: table(kinds[k]).map(lambda body: {"kind": k, **body})
    )


def _with_groups(pair: tuple[dict[str, Any], dict[str, Any]]) -> dict[str, Any]:
    """A document with [sensors.position] and [sensors.imu] (SENSOR_GROUPS) merged into its
    [sensors] (or as a value that is not a table, now and then)."""
    doc, groups = pair
    if groups:
        sensors = doc.get("sensors")
        doc = {**doc, "sensors": {**sensors, **groups} if isinstance(sensors, dict) else groups}
    return doc


document = st.tuples(
    st.fixed_dictionaries(
        {},
        optional={
            **{section: table(keys) for section, keys in SECTIONS.items()},
            "disturbance": st.lists(kinded(DISTURBANCES), max_size=2),
            "trajectory": kinded(TRAJECTORIES),
            "name": value,
        },
    ),
    st.fixed_dictionaries(
        {}, optional={g: st.one_of(table(keys), value) for g, keys in SENSOR_GROUPS.items()}
    ),
).map(_with_groups)


def filled(keys: dict[str, Any]) -> st.SearchStrategy[dict[str, Any]]:
    """A kind's body: its required keys and any of the others, each on or inside its rule;
    steps and waypoints as valid structures of extreme numbers."""
    near = {k: near_valid(spec.check) for k, spec in keys.items()}
    near["steps"], near["points"] = steps, waypoints
    # Of a pair that takes one key or the other (scenario_schema.ONE_OF), the first: a
    # waypoint file and a circle's speed are tested on their own (test_ramp.py).
    skip = ("file", "speed")
    required = {k: near[k] for k, spec in keys.items() if spec.default is None and k not in skip}
    return st.fixed_dictionaries(
        required,
        optional={
            k: v for k, v in near.items() if k in keys and k not in required and k not in skip
        },
    )


far = st.one_of(st.floats(-1e308, 1e308), st.sampled_from([0.0, 5e-324, -1e308, 1e308]))
gap = st.one_of(st.floats(1e-6, 1e3), st.sampled_from([5e-324, 1e-300, 1e300]))


def _cumulative(rows: list[tuple]) -> list[list[float]]:
    t, out = 0.0, []
    for dt_, *rest in rows:
        t += dt_
        out.append([t, *rest])
    return out


waypoints = st.lists(st.tuples(gap, far, far, far, far), min_size=2, max_size=5).map(_cumulative)
steps = st.lists(st.tuples(gap, far, far, far, far), min_size=1, max_size=4).map(
    lambda rows: [{"t": r[0], "position": r[1:4], "yaw": r[4]} for r in _cumulative(rows)]
)
extreme = st.one_of(
    st.sampled_from(sorted(SECTIONS)).flatmap(
        lambda s: st.sampled_from(sorted(SECTIONS[s])).flatmap(
            lambda k: near_valid(SECTIONS[s][k].check).map(lambda v: {s: {k: v}})
        )
    ),
    st.sampled_from(sorted(SENSOR_GROUPS)).flatmap(
        lambda g: st.sampled_from(sorted(SENSOR_GROUPS[g])).flatmap(
            lambda k: near_valid(SENSOR_GROUPS[g][k].check).map(lambda v: {"sensors": {g: {k: v}}})
        )
    ),
    st.sampled_from(sorted(DISTURBANCES)).flatmap(
        lambda k: filled(DISTURBANCES[k]).map(
            lambda b: {"plant": {"linear_drag": 0.1}, "disturbance": [{"kind": k, **b}]}
        )
    ),
    st.sampled_from(sorted(TRAJECTORIES)).flatmap(
        lambda k: filled(TRAJECTORIES[k]).map(lambda b: {"trajectory": {"kind": k, **b}})
    ),
)


def check(doc: dict[str, Any], base: Path) -> str:
    """'refused' or 'flown'; fails on anything else."""
    try:
        text = tomli_w.dumps(doc)
    except (TypeError, ValueError):
        return "not TOML"  # tomli_w cannot write it (e.g. a table inside an inline array)
    raw = tomllib.loads(text)
    try:
        data = validate_scenario(raw, "fuzz.toml", base)
        engine_check(data, "fuzz.toml")  # as load_scenario does after the schema
    except ScenarioError as exc:
        assert str(exc).startswith("fuzz.toml: "), exc
        assert len(str(exc)) < 1000 and "\n" not in str(exc), exc
        record_fault("scenario value (random documents)", "clean error")
        return "refused"
    sc = Scenario("fuzz", "fuzz.toml", data)
    gains = pyquad.example_gains("bsc")[None, :]
    try:
        res = pyquad.evaluate("bsc", gains, sc, thresholds=[1e-300], engine="scalar")
    except ValueError as exc:
        raise AssertionError(f"accepted, then refused by the engine: {exc}\n{text}") from exc
    assert res.status[0] in ("ok", "diverged", "abandoned")
    assert not math.isnan(float(np.asarray(res.itse)[0])) or res.status[0] != "ok"
    return "flown"  # a valid document: not a fault, not counted


@settings(max_examples=100, deadline=None, suppress_health_check=list(HealthCheck))
@given(doc=document)
def test_random_scenarios_are_refused_or_flown(doc):
    with tempfile.TemporaryDirectory() as base:
        check(doc, Path(base))


@pytest.mark.slow
@settings(max_examples=3000, deadline=None, suppress_health_check=list(HealthCheck))
@given(doc=document)
def test_many_random_scenarios_are_refused_or_flown(doc, request):
    if "slow" not in (request.config.getoption("markexpr") or ""):
        pytest.skip("a larger sample: run with -m slow")
    with tempfile.TemporaryDirectory() as base:
        check(doc, Path(base))


@settings(max_examples=100, deadline=None, suppress_health_check=list(HealthCheck))
@given(doc=extreme)
def test_extreme_allowed_values_are_refused_or_flown(doc):
    """One key at a time on or inside its rule (most allowed): the engine gets extremes."""
    with tempfile.TemporaryDirectory() as base:
        check(doc, Path(base))


@pytest.mark.slow
@settings(max_examples=3000, deadline=None, suppress_health_check=list(HealthCheck))
@given(doc=extreme)
def test_many_extreme_allowed_values_are_refused_or_flown(doc, request):
    if "slow" not in (request.config.getoption("markexpr") or ""):
        pytest.skip("a larger sample: run with -m slow")
    with tempfile.TemporaryDirectory() as base:
        check(doc, Path(base))

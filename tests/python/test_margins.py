"""Robustness margins: the bracketing and bisection against known thresholds, the axes'
scenarios, a derived bound of the engine (no rotor cap below hover is stable), option
errors, and ``quadbench margins`` end to end."""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np
import pytest
from click.testing import CliRunner
from quadbench_cli.main import cli

import pyquad
from pyquad.gains_sets import load_gains_set
from pyquad.render.margin_tables import load_margins, margins_table, write_margins
from pyquad.render.tables import to_csv, to_latex, to_markdown
from pyquad.results import MarginResult
from pyquad.scenarios import load_scenario
from pyquad.studies import margin_axes as ax
from pyquad.studies.margin_search import ABOVE, BASE_UNSTABLE, BELOW, FOUND, find_margin
from pyquad.studies.margins import fly, margins

SHORT = 1.0  # s


def _counted(pred):
    calls = []

    def stable(v: float) -> bool:
        calls.append(v)
        return pred(v)

    return stable, calls


# --------------------------------------------------------------------------- the search


@pytest.mark.parametrize("threshold", [0.137, 1.0 + 1e-3, 3.7, 55.5, 99.0])
@pytest.mark.parametrize("tol", [0.005, 0.05])
def test_bisection_finds_a_known_upper_threshold_to_the_tolerance(threshold, tol):
    stable, calls = _counted(lambda v: v <= threshold)
    r = find_margin(stable, 0.0, 0.0, 100.0, "up", tolerance=tol, first_step=0.25)
    assert r.status == FOUND
    assert r.value <= threshold < r.unstable
    assert r.unstable - r.value <= tol * r.unstable
    assert threshold - r.value <= tol * threshold
    assert r.value in calls and r.unstable in calls  # both flown, neither invented
    assert r.points == len(calls)


@pytest.mark.parametrize("threshold", [0.1234, 0.5, 0.97])
def test_bisection_finds_a_known_lower_threshold(threshold):
    stable, calls = _counted(lambda v: v >= threshold)
    r = find_margin(stable, 1.0, 0.1, 10.0, "down", tolerance=0.005)
    assert r.status == FOUND
    assert r.unstable < threshold <= r.value
    assert r.value - threshold <= 0.005 * threshold
    assert all(0.1 <= v <= 1.0 for v in calls)


def test_a_quantised_axis_ends_one_step_apart():
    r = find_margin(lambda v: v <= 17.3, 0.0, 0.0, 200.0, "up", tolerance=1e-6, quantum=1.0)
    assert (r.status, r.value, r.unstable) == (FOUND, 17.0, 18.0)


def test_never_failing_in_range_is_reported_beyond_the_limit():
    up = find_margin(lambda v: True, 1.0, 0.0, 100.0, "up")
    down = find_margin(lambda v: True, 1.0, 0.1, 10.0, "down")
    assert (up.status, up.value, up.unstable) == (ABOVE, 100.0, None)
    assert (down.status, down.value, down.unstable) == (BELOW, 0.1, None)


def test_an_unlimited_base_unstable_at_the_top_of_the_range_is_above_it():
    r = find_margin(lambda v: v > 8000, math.inf, 700.0, 7000.0, "down", base_known=True)
    assert (r.status, r.value) == (ABOVE, 7000.0)


def test_a_derived_floor_is_never_flown_nor_reported():
    stable, calls = _counted(lambda v: True)
    r = find_margin(stable, math.inf, 700.0, 7000.0, "down", floor_unstable=True, base_known=True)
    assert r.status == FOUND and r.unstable == 700.0 and 700.0 < r.value <= 700.0 * 1.005
    assert min(calls) > 700.0


def test_an_unstable_base_is_reported_as_such():
    stable, calls = _counted(lambda v: False)
    assert find_margin(stable, 1.0, 0.0, 10.0, "up").status == BASE_UNSTABLE
    assert calls == [1.0]


def test_a_margin_at_zero_ends():
    r = find_margin(lambda v: v <= 0.0, 0.0, 0.0, 100.0, "up", first_step=0.25)
    assert r.status == FOUND and r.value == 0.0 and r.unstable <= 0.25 * 0.01 * 0.005 * 1.01


# --------------------------------------------------------------------------- the axes


def test_axes_change_one_value_and_keep_the_scenario_valid():
    nominal, robust = load_scenario("nominal"), load_scenario("robust")
    d = dict(ax.with_value(nominal, "disturbance", 3.0).data)
    assert [(x["kind"], x["amplitude"]) for x in d["disturbance"]] == [("paper", 6.0)]
    assert ax.with_value(robust, "disturbance", 0.5).data["disturbance"][0]["amplitude"] == 1.0
    ref = load_scenario("realistic").data["sensors"]
    s = ax.with_value(nominal, "noise", 2.0).data["sensors"]
    assert s["rate_noise"] == [2 * v for v in ref["rate_noise"]]
    assert ax.with_value(robust, "delay", 7.4).data["sensors"]["delay"] == pytest.approx(0.007)
    assert ax.with_value(robust, "mass", 0.5).data["plant"]["mass"] == pytest.approx(3.12)
    assert ax.with_value(robust, "cap", 900.0).data["plant"]["max_rotor_speed"] == 900.0
    assert ax.with_value(robust, "tau", 20.0).data["plant"]["motor_time_constant"] == 0.02
    assert dict(ax.with_value(robust, "mass", 1.0).data) == dict(robust.data)


def test_the_delay_axis_moves_every_sensor_groups_delay():
    # The engine flies the groups' delays; [sensors].delay is only their default, so the axis
    # must move the groups (it once set [sensors].delay alone and changed nothing).
    robust, realistic = load_scenario("robust"), load_scenario("realistic-circle-2")
    s = ax.with_value(robust, "delay", 7.4).data["sensors"]
    assert s["position"]["delay"] == s["imu"]["delay"] == pytest.approx(0.007)
    r = realistic.data["sensors"]
    assert (r["position"]["delay"], r["imu"]["delay"]) == (0.005, 0.001)
    assert ax.base_value("delay", dict(realistic.data)) == pytest.approx(5.0)
    s = ax.with_value(realistic, "delay", 12.0).data["sensors"]
    assert (s["position"]["delay"], s["imu"]["delay"]) == pytest.approx((0.012, 0.008))
    s = ax.with_value(realistic, "delay", 2.0).data["sensors"]
    assert (s["position"]["delay"], s["imu"]["delay"]) == pytest.approx((0.002, 0.0))
    assert dict(ax.with_value(realistic, "delay", 5.0).data) == dict(realistic.data)


def test_a_delay_reaches_the_engine():
    # PX4's default cascade (the example gains) holds 10 ms of measurement delay and not
    # 100 ms (its rate loop's crossover is near 20 rad/s): the flights must say so.
    robust = ax.with_run(load_scenario("robust"), 5.0, None)
    g = pyquad.example_gains("cascade")[None, :]
    base = pyquad.evaluate("cascade", g, robust, engine="scalar")
    late = pyquad.evaluate("cascade", g, ax.with_value(robust, "delay", 10.0), engine="scalar")
    lost = pyquad.evaluate("cascade", g, ax.with_value(robust, "delay", 100.0), engine="scalar")
    assert base.status[0] == late.status[0] == "ok"
    assert late.itse[0] != base.itse[0]
    assert lost.status[0] == "diverged"


# --------------------------------------------------------------------------- the engine


@pytest.mark.parametrize("mass", [3.0, 6.24, 9.0])
def test_no_rotor_cap_below_the_plants_hover_speed_is_reported_stable(mass):
    robust = load_scenario("robust")
    sc = ax.with_run(ax.with_value(robust, "mass", mass / 6.24), SHORT, None)
    hover = math.sqrt(mass * pyquad.PARAMS["g"] / (4 * pyquad.PARAMS["kt"]))
    assert ax.hover_speed(dict(sc.data)) == pytest.approx(hover)
    gs = load_gains_set(controllers=["bsc", "geo"], example=True)
    # A short run at 0.95x hover does not diverge: the floor has to be derived, not flown.
    assert fly("bsc", gs["bsc"].gains, ax.with_value(sc, "cap", 0.95 * hover), [0])[0]
    res = margins(gs, sc, axes=["cap"], seeds=1, workers=1, ranges={"cap": (0.5 * hover, 3e4)})
    for m in res.margins:
        assert m.lo == pytest.approx(hover)
        assert m.status in (FOUND, ABOVE, BASE_UNSTABLE)
        if m.status == FOUND:
            assert m.value > hover and m.unstable >= hover


def test_a_performance_margin_is_inside_the_stability_margin():
    gs = load_gains_set(controllers=["bsc"], example=True)
    kw = dict(axes=["disturbance"], seeds=2, duration=SHORT, workers=1)
    plain = margins(gs, "robust", **kw).margin("bsc", "disturbance", "high")
    perf = margins(gs, "robust", performance=1.5, **kw).margin("bsc", "disturbance", "high")
    assert perf.status == FOUND and perf.value <= (plain.value or math.inf)
    assert perf.value >= 1.0  # the base meets its own bound


def test_bad_options_give_clear_errors():
    gs = load_gains_set(controllers=["bsc"], example=True)
    cases = [
        (dict(axes=["wind"]), "unknown axis 'wind'"),
        (dict(ranges={"mass": (2.0, 5.0)}), "does not contain the base value 1"),
        (dict(ranges={"delay": (0.0, 5000.0)}), "sensors.delay"),
        (dict(seeds=0), "seeds: 0 is not allowed"),
        (dict(tolerance=-0.01), "tolerance: -0.01 is not allowed"),
        (dict(performance=0.5), "performance: 0.5 is not allowed"),
    ]
    for kw, words in cases:
        with pytest.raises(ValueError, match=words):
            margins(gs, "robust", duration=SHORT, workers=1, **kw)
    with pytest.raises(ValueError, match="AXIS=LO:HI"):
        ax.parse_range("mass=3")


def _run(args):
    return CliRunner().invoke(cli, args)


@pytest.mark.parametrize(
    "args, words",
    [
        (["--axis", "wind"], "'wind' is not one of"),
        (["--range", "mass=2:5"], "does not contain the base value"),
        (["--range", "mass=5"], "AXIS=LO:HI"),
        (["--seeds", "0"], "0 is not in the range x>=1"),
        (["--tolerance", "-0.5"], "0 < tolerance < 1"),
    ],
)
def test_cli_bad_options_exit_2_with_a_clear_message(tmp_path, args, words):
    r = _run(["margins", "--ctrl", "bsc", "--duration", "1", "--out", str(tmp_path), *args])
    assert r.exit_code == 2, r.output
    assert words in r.output
    assert not any(tmp_path.iterdir())


def test_cli_runs_end_to_end_and_writes_every_format(tmp_path):
    args = ["margins", "--ctrl", "bsc", "--duration", "1", "--seeds", "2", "--out", str(tmp_path)]
    r = _run(args + ["--axis", "mass", "--axis", "delay", "--axis", "noise", "--no-progress"])
    assert r.exit_code == 0, r.output
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [
        "margins.csv", "margins.json", "margins.md", "margins.tex",
        "margins_chart.pdf", "margins_chart.png",
    ]  # fmt: skip
    assert (tmp_path / "margins_chart.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    res = load_margins(tmp_path / "margins.json")
    assert isinstance(res, MarginResult) and res.controllers == ("bsc",)
    assert [(m.axis, m.side) for m in res.margins] == [
        ("mass", "low"), ("mass", "high"), ("delay", "high"), ("noise", "high"),
    ]  # fmt: skip
    prov = json.loads((tmp_path / "margins.json").read_text())["provenance"]
    assert prov["command"].startswith("quadbench margins --ctrl bsc --duration 1.0")
    assert prov["seeds"] == [0, 1] and "--seeds 2" in prov["command"]
    rows = list(csv.DictReader(io.StringIO((tmp_path / "margins.csv").read_text())))
    assert {r["axis"] for r in rows} == {"mass", "delay", "noise"}
    assert "BSC" in (tmp_path / "margins.md").read_text() and "BSC" in r.output
    assert "realistic scenario's noise" in r.output  # the robust base has no noise
    assert MarginResult.from_dict(res.as_dict()) == res


def test_rendering_reads_only_the_result(tmp_path):
    gs = load_gains_set(controllers=["bsc", "geo"], example=True)
    res = margins(gs, "nominal", axes=["disturbance", "cap"], seeds=1, duration=0.5, workers=1)
    t = margins_table(res)
    assert [r[0] for r in t.rows] == ["BSC", "GEO \u2020"]
    assert len(t.csv_rows) == 4 and all(len(r) == len(t.csv_columns) for r in t.csv_rows)
    assert "paper disturbance" in to_markdown(t) and r"\begin{tabular}" in to_latex(t)
    assert to_csv(t).count("\n") == 5
    paths = write_margins(res, tmp_path, figures=False)
    assert sorted(p.suffix for p in paths) == [".csv", ".json", ".md", ".tex"]
    assert np.isfinite([b.worst_itse for b in res.bases]).all()


def test_values_below_what_the_engine_resolves_are_never_flown():
    stable, calls = _counted(lambda v: v == 0.0 or v >= 5.0)
    r = find_margin(stable, 0.0, 0.0, 500.0, "up", first_step=2.0, lowest=1.0)
    assert (r.status, r.value, r.unstable) == (BELOW, 1.0, 1.0)
    assert not [v for v in calls if 0.0 < v < 1.0]
    r = find_margin(lambda v: v <= 1.37, 0.0, 0.0, 500.0, "up", first_step=2.0, lowest=1.0)
    assert r.status == FOUND and r.value <= 1.37 < r.unstable


def test_pool_serial_and_dask_give_the_same_margins():
    import distributed

    gs = load_gains_set(controllers=["bsc", "smc"], example=True)
    kw = dict(axes=["mass", "disturbance"], seeds=2, duration=0.5)
    serial = margins(gs, "robust", workers=1, **kw)
    pool = margins(gs, "robust", workers=2, **kw)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster:
        remote = margins(gs, "robust", dask_address=cluster.scheduler_address, **kw)
    assert serial.margins == pool.margins == remote.margins
    assert serial.bases == pool.bases == remote.bases

"""The robustness map: a margin lies on the map's boundary for the same gains, a monotone
predicate gives the monotone map it defines (cell by cell), a resume after an interruption
gives the uninterrupted map, Evaluator.each equals one engine call per run (pool, serial,
a real Dask cluster), the checkpoint refuses what it must, bad options give clear errors,
and ``quadbench map`` end to end."""

from __future__ import annotations

import csv
import io
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
from click.testing import CliRunner
from quadbench_cli.main import cli

import pyquad
from pyquad.gains_sets import load_gains_set
from pyquad.parallel import Evaluator
from pyquad.render.map_tables import load_map
from pyquad.scenarios import load_scenario
from pyquad.studies import map_grid as mg
from pyquad.studies.map_store import CHECKPOINT
from pyquad.studies.maps import robustness_map
from pyquad.studies.margins import margins
from pyquad.tuning.errors import CheckpointError

SHORT = 1.0  # s
ROBUST_MASS = 6.24  # kg, the robust scenario's plant (independent of the code's reading)


def _same(a, b) -> None:
    assert a.controllers == b.controllers
    for ma, mb in zip(a.maps, b.maps):
        assert np.array_equal(ma.stable, mb.stable)
        assert np.array_equal(ma.itse, mb.itse, equal_nan=True)
        assert ma.runs == mb.runs
    assert a.x == b.x and a.y == b.y


# --------------------------------------------------------------------- margins vs map


@pytest.mark.parametrize(
    "axis, side, x_range, y, y_range",
    [
        ("disturbance", "high", (0.0, 10.0), "mass", (0.8, 1.25)),
        ("mass", "low", None, "disturbance", (0.0, 2.0)),
    ],
)
def test_a_margin_lies_on_the_maps_boundary_for_the_same_gains(axis, side, x_range, y, y_range):
    """BSC's margin (margins: bracketing and bisection, run by run, no ITSE threshold) lies
    between the last stable and the first unstable cell, going out from the base, of the
    map's row through the base (Evaluator batches, early abandon)."""
    gs = load_gains_set(None, ["bsc"])
    kw = dict(seeds=2, duration=3.0, workers=1)
    m = margins(gs, "robust", axes=[axis], **kw).margin("bsc", axis, side)
    assert m.status == "found"
    res = robustness_map(
        gs, "robust", x=axis, y=y, x_range=x_range, y_range=y_range, points=(41, 3), **kw
    )
    x = np.asarray(res.x.values)
    row = res.map("bsc").stable[res.y.values.index(res.y.base)]
    out = [i for i in range(len(x)) if (x[i] >= 1.0 if side == "high" else x[i] <= 1.0)]
    out = out if side == "high" else out[::-1]  # outward from the base
    first_bad = next(i for i in out if not row[i])
    assert all(row[i] for i in out[: out.index(first_bad)])
    last_good = out[out.index(first_bad) - 1]
    # The edge lies in [last good, first bad] cell and in [margin, its unstable neighbour]:
    # the two intervals overlap (each value in them was flown and has its verdict).
    sign = 1.0 if side == "high" else -1.0
    assert sign * m.value < sign * x[first_bad] and sign * m.unstable > sign * x[last_good]
    assert abs(m.unstable - m.value) <= 0.005 * abs(m.unstable) * 1.0001


# --------------------------------------------------------------------- a known predicate


class PredicateEvaluator:
    """Stands in for the Evaluator: a run is "ok" iff m (1 + a) < 3 - 0.1 seed, with m
    the plant mass over the robust plant's and a the disturbance amplitude over 2 m/s^2,
    read from the scenario each run is given; its ITSE is m + a + seed."""

    calls: list[int] = []

    def __init__(self, controller, scenario, duration, dt, **kw):
        self.duration = duration

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return None

    def each(self, gains, scenarios, seeds, thresholds=None):
        PredicateEvaluator.calls.append(len(scenarios))
        status, itse = [], []
        for sc, s in zip(scenarios, seeds):
            m = sc.data["plant"]["mass"] / ROBUST_MASS
            a = sum(d["amplitude"] for d in sc.data["disturbance"]) / 2.0
            status.append("ok" if m * (1 + a) < 3 - 0.1 * s else "diverged")
            itse.append(m + a + s)
        return SimpleNamespace(status=np.array(status, dtype=object), itse=np.array(itse))


def test_a_monotone_predicate_gives_the_monotone_map_it_defines():
    PredicateEvaluator.calls = []
    gs = load_gains_set(None, ["bsc"])
    k = 4
    res = robustness_map(
        gs, "robust", points=15, seeds=k, make_evaluator=PredicateEvaluator, duration=SHORT,
    )  # fmt: skip
    mx, ay = np.meshgrid(res.x.values, res.y.values)
    want = mx * (1 + ay) < 3 - 0.1 * (k - 1)  # the worst seed decides
    got = res.map("bsc")
    assert np.array_equal(got.stable, want)
    assert np.allclose(got.itse[want], (mx + ay + k - 1)[want], rtol=1e-12)
    assert np.isnan(got.itse[~want]).all()
    # monotone: a cell stable implies every cell of lower mass and lower disturbance stable
    s = got.stable
    assert not (s[:, 1:] & ~s[:, :-1]).any() and not (s[1:, :] & ~s[:-1, :]).any()
    assert 0 < s.sum() < s.size
    # an unstable first seed costs one run: K for the cells that pass it, 1 for the others
    pass_first = mx * (1 + ay) < 3
    assert got.runs == sum(PredicateEvaluator.calls) == pass_first.sum() * k + (~pass_first).sum()


def test_the_grid_holds_the_base_and_the_paper_point_and_the_ends():
    sc = load_scenario("robust")
    a = mg.plan_axis(sc, "mass", None, 41, "x_range")
    assert a.log and a.values[0] == 0.25 and a.values[-1] == 4.0 and 1.0 in a.values
    ratios = np.diff(np.log(a.values))
    assert np.allclose(ratios, math.log(16.0) / 40)
    d = mg.plan_axis(sc, "disturbance", None, 41, "y_range")
    assert not d.log and np.allclose(np.diff(d.values), 0.25) and d.paper == 1.0
    nominal = load_scenario("nominal")  # 5.2 kg, no disturbance: paper at 1.2 x, 1 x
    assert mg.paper_value("mass", dict(nominal.data)) == pytest.approx(ROBUST_MASS / 5.2)
    assert mg.paper_value("disturbance", dict(nominal.data)) == 1.0
    cell = mg.cell_scenario(sc, "mass", 2.0, "disturbance", 3.0)
    assert cell.data["plant"]["mass"] == pytest.approx(2 * ROBUST_MASS)
    assert [d["amplitude"] for d in cell.data["disturbance"]] == [6.0]
    delay = mg.plan_axis(sc, "delay", (0.0, 7.5), 4, "x_range")
    assert delay.values == (0.0, 3.0, 5.0, 8.0) or all(v == round(v) for v in delay.values)


# --------------------------------------------------------------------- Evaluator.each


def test_evaluator_each_equals_one_engine_call_per_run():
    sc = load_scenario("robust")
    g = np.asarray(load_gains_set(None, ["smc"])["smc"].gains, float)
    cells = [mg.cell_scenario(sc, "mass", m, "disturbance", d) for m, d in
             [(1.0, 1.0), (0.5, 3.0), (2.0, 0.0), (1.3, 8.0), (0.9, 2.0)]]  # fmt: skip
    seeds = [0, 3, 1, 2, 5]
    # each flies one-row calls in the scalar engine (their engine: parallel.evaluate_calls)
    want = [pyquad.evaluate("smc", g[None, :], c, SHORT, 0.001, s, engine="scalar")
            for c, s in zip(cells, seeds)]  # fmt: skip
    for workers in (1, 2, 3):
        with Evaluator("smc", sc, SHORT, 0.001, workers=workers) as ev:
            r = ev.each(np.repeat(g[None, :], 5, axis=0), cells, seeds)
        assert list(r.status) == [w.status[0] for w in want]
        assert np.array_equal(r.itse, [w.itse[0] for w in want])
    with pytest.raises(ValueError, match="as many scenarios"):
        Evaluator("smc", sc, SHORT, workers=1).each(g[None, :], cells, seeds)


def test_the_map_on_a_real_dask_cluster_equals_the_pool(tmp_path):
    pytest.importorskip("distributed")
    from test_dask_cluster import dask_cluster

    gs = load_gains_set(None, ["pid"])
    kw = dict(points=3, seeds=2, duration=SHORT)
    pool = robustness_map(gs, workers=2, **kw)
    with dask_cluster(tmp_path) as cluster:
        remote = robustness_map(gs, dask_address=cluster.address, **kw)
    _same(pool, remote)


# --------------------------------------------------------------------- checkpoint, resume


class Stop(Exception):
    pass


def _stop_after(k: int):
    seen = []

    def hook(controller: str, row: int) -> None:
        seen.append((controller, row))
        if len(seen) == k:
            raise Stop

    return hook, seen


def test_rows_flown_in_blocks_of_any_size_give_the_same_map(monkeypatch):
    """ROW_BLOCK rows share their batches; each row's verdicts, worst ITSE and run count
    do not depend on the block."""
    from pyquad.studies import maps

    gs = load_gains_set(None, ["pid", "geo"])
    kw = dict(points=5, seeds=3, duration=2.0, workers=1)
    got = []
    for block in (1, 2, 3, 8):
        monkeypatch.setattr(maps, "ROW_BLOCK", block)
        got.append(robustness_map(gs, **kw))
    for m in got[:-1]:
        _same(m, got[-1])
    # cells that die at their first seed and cells flown on: both passes matter
    assert any(m.stable.any() and not m.stable.all() for m in got[-1].maps)


def test_a_resume_after_an_interruption_gives_the_uninterrupted_map(tmp_path, monkeypatch):
    from pyquad.studies import maps

    monkeypatch.setattr(maps, "ROW_BLOCK", 2)  # checkpoints after rows 1, 3 and 4
    gs = load_gains_set(None, ["pid", "bsc"])
    kw = dict(points=5, seeds=2, duration=2.0, workers=1)
    whole = robustness_map(gs, checkpoint_dir=tmp_path / "a", **kw)
    hook, seen = _stop_after(7)  # in the second controller's third row
    with pytest.raises(Stop):
        robustness_map(gs, checkpoint_dir=tmp_path / "b", on_row=hook, **kw)
    saved = json.loads((tmp_path / "b" / CHECKPOINT).read_text())["rows"]
    assert [len(saved[c]) for c in ("pid", "bsc")] == [5, 2]
    hook2, seen2 = _stop_after(10**6)
    resumed = robustness_map(gs, checkpoint_dir=tmp_path / "b", resume=True, on_row=hook2, **kw)
    assert seen2 == [("bsc", j) for j in range(2, 5)]  # only the rows not done
    _same(whole, resumed)


def test_the_checkpoint_refuses_a_second_map_other_settings_and_a_corrupt_file(tmp_path):
    gs = load_gains_set(None, ["geo"])
    kw = dict(points=2, seeds=1, duration=0.5, workers=1, checkpoint_dir=tmp_path)
    robustness_map(gs, **kw)
    with pytest.raises(CheckpointError, match="already holds a map; pass --resume"):
        robustness_map(gs, **kw)
    with pytest.raises(CheckpointError, match="made with seeds=\\[0\\], this run asks for seeds"):
        robustness_map(gs, **{**kw, "seeds": 2}, resume=True)
    with pytest.raises(CheckpointError, match="no map_checkpoint.json"):
        robustness_map(gs, **{**kw, "checkpoint_dir": tmp_path / "none"}, resume=True)
    p = tmp_path / CHECKPOINT
    p.write_text(p.read_text().replace("true", "false", 1))
    with pytest.raises(CheckpointError, match="corrupt checkpoint"):
        robustness_map(gs, **kw, resume=True)
    p.write_text(p.read_text()[:100])
    with pytest.raises(CheckpointError, match="unreadable checkpoint"):
        robustness_map(gs, **kw, resume=True)


# --------------------------------------------------------------------- bad options


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(x="speed"), "x: unknown axis 'speed'; allowed: mass, disturbance"),
        (dict(x_range=(2.0, 4.0)), "x_range: mass range: 2..4 does not contain the base value 1"),
        (dict(y_range=(1.5, 3.0)), "y_range: disturbance range: 1.5..3 does not contain"),
        (dict(x_range=(math.nan, 2.0)), "x_range: mass range: nan..2 is not allowed"),
        (dict(x_range=(-1.0, 2.0)), "x_range: mass range: mass = -1"),
        (dict(seeds=0), "seeds: 0 is not allowed; allowed: an integer in \\[1"),
        (dict(points=1), "points: 1 is not allowed; allowed: an integer in \\[2, 401\\]"),
        (dict(y="mass"), "y: 'mass' is the x axis too"),
        (dict(workers=0), "workers: 0 is not allowed"),
    ],
)
def test_bad_options_are_clear_errors_before_anything_runs(kw, match):
    gs = load_gains_set(None, ["pid"])
    with pytest.raises(ValueError, match=match):
        robustness_map(gs, make_evaluator=None, **kw)  # would fail if anything ran


@pytest.mark.parametrize(
    "args, match",
    [
        (["--x", "speed"], "Invalid value for '--x'"),
        (["--x-range", "2:4"], "--x-range: mass range: 2..4 does not contain the base value 1"),
        (["--y-range", "abc"], "--y-range: 'abc' is not allowed; allowed: LO:HI"),
        (["--seeds", "0"], "Invalid value for '--seeds': 0 is not in the range x>=1"),
        (["--y", "mass"], "'mass' is the x axis too"),
        (["--points", "1"], "Invalid value for '--points'"),
    ],
)
def test_bad_options_exit_2_naming_the_option(tmp_path, args, match):
    r = CliRunner().invoke(cli, ["map", "--out", str(tmp_path / "o"), *args])
    assert r.exit_code == 2, r.output
    assert match in r.output.replace("\n", " ")
    assert not (tmp_path / "o" / CHECKPOINT).exists()


# --------------------------------------------------------------------- end to end


def test_quadbench_map_writes_its_files_and_resumes_a_finished_map(tmp_path):
    out = tmp_path / "o"
    args = ["map", "--ctrl", "bsc", "--ctrl", "ismc", "--points", "3", "--seeds", "1",
            "--duration", "1", "--workers", "1", "--out", str(out)]  # fmt: skip
    r = CliRunner().invoke(cli, args)
    assert r.exit_code == 0, r.output
    assert "| BSC |" in r.output and "Paper's point" in r.output
    names = {p.name for p in out.iterdir()}
    for c in ("bsc", "ismc"):
        assert {f"map_{c}.json", f"map_{c}.csv", f"map_{c}.png", f"map_{c}.pdf"} <= names
    assert {"map_overlay.png", "map_overlay.pdf", "map_summary.md", CHECKPOINT} <= names
    res = load_map(out / "map_bsc.json")
    assert res.controllers == ("bsc",) and res.x.values == (0.25, 1.0, 4.0)
    assert res.provenance["command"].startswith("quadbench map --ctrl bsc")
    rows = list(csv.DictReader(io.StringIO((out / "map_bsc.csv").read_text())))
    assert len(rows) == 9 and {r["x_axis"] for r in rows} == {"mass"}
    cell = next(r for r in rows if float(r["x"]) == 1.0 and float(r["y"]) == 0.0)
    m = res.map("bsc")
    assert bool(int(cell["stable"])) == bool(m.stable[0, 1])
    again = CliRunner().invoke(cli, args)
    assert again.exit_code == 1 and "already holds a map; pass --resume" in again.output
    before = (out / "map_bsc.json").read_text()
    resumed = CliRunner().invoke(cli, [*args, "--resume"])
    assert resumed.exit_code == 0, resumed.output
    a, b = json.loads(before), json.loads((out / "map_bsc.json").read_text())
    assert a["maps"] == b["maps"]


def test_ctrl_c_names_the_command_that_resumes(tmp_path, monkeypatch):
    import quadbench_cli.map_commands as mc

    def interrupted(*a, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(mc, "robustness_map", interrupted)
    r = CliRunner().invoke(cli, ["map", "--ctrl", "pid", "--seeds", "3", "--out", str(tmp_path)])
    assert r.exit_code == 130
    assert f"resume with: quadbench map --ctrl pid --out {tmp_path} --seeds 3 --resume" in r.output

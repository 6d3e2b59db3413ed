"""quadbench readings: the readings as scenarios, the agreement with the paper against
hand-made tables, the study end to end (CLI), skip on rerun, resume, errors, Dask."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from quadbench_cli.main import cli

import pyquad
from pyquad.parallel import Evaluator
from pyquad.scenarios import load_scenario
from pyquad.studies.readings import (
    READING_NAMES,
    READINGS,
    check_readings,
    get_reading,
    same_flight,
    scenario_data,
    scenario_toml,
    tuning_owner,
)
from pyquad.studies.readings_agreement import (
    LawReading,
    ReadingResult,
    agreement,
    itse_ratio,
    majority_verdict,
    paper_nominal,
    paper_verdicts,
)
from pyquad.studies.readings_run import run_readings
from pyquad.tuning import tune

# The paper, typed in by hand from its Tables 3 and 4 (not read from pyquad.results).
TABLE3 = {"pid": 0.1564, "bsc": 0.1253, "ibsc": 0.1355, "smc": 0.6579, "ismc": 0.2896}
TABLE4 = {"pid": "unstable", "bsc": "stable", "ibsc": "unstable", "smc": "stable"}
TABLE4["ismc"] = "unstable"
FLIP = {"stable": "unstable", "unstable": "stable"}
TINY = ["--population", "5", "--iterations", "1", "--seeds", "2", "--workers", "1", "--quiet"]


def _run(args: list[str]):
    return CliRunner().invoke(cli, args, catch_exceptions=False)


# --------------------------------------------------------------------------- agreement


def test_the_paper_values_are_the_papers():
    assert paper_nominal() == TABLE3
    assert paper_verdicts() == TABLE4


def test_results_equal_to_the_paper_agree_fully():
    a = agreement(dict(TABLE3, geo=1e-9), dict(TABLE4, geo="unstable"))
    assert (a.pairs, a.pairs_total, a.verdicts, a.verdicts_total) == (10, 10, 5, 5)
    assert a.tau == pytest.approx(1.0) and a.score == pytest.approx(2.0)


def test_a_reversed_ranking_and_flipped_verdicts_agree_least():
    order = ["bsc", "ibsc", "pid", "ismc", "smc"]  # the paper's, best first
    reversed_itse = {c: float(10 - i) for i, c in enumerate(order)}
    a = agreement(reversed_itse, {c: FLIP[v] for c, v in TABLE4.items()})
    assert (a.pairs, a.verdicts) == (0, 0)
    assert a.tau == pytest.approx(-1.0) and a.score == 0.0


def test_one_swap_one_tie_and_one_verdict():
    ours = dict(TABLE3, bsc=0.14)  # BSC now behind IBSC: one pair of ten lost
    a = agreement(ours, dict(TABLE4, pid="stable"))
    assert (a.pairs, a.verdicts) == (9, 4)
    assert a.tau == pytest.approx(0.8)  # (9 - 1) / 10
    tied = dict(TABLE3, ibsc=0.1253)  # a tie never reproduces an ordered pair
    assert agreement(tied, TABLE4).pairs == 9


def test_only_the_laws_given_count_and_geo_never():
    a = agreement({"bsc": 1.0, "smc": 2.0, "geo": 0.1}, {"bsc": "stable", "geo": "stable"})
    assert (a.pairs, a.pairs_total, a.verdicts, a.verdicts_total) == (1, 1, 1, 1)
    with pytest.raises(ValueError, match="verdict of bsc"):
        agreement(TABLE3, {"bsc": "maybe"})
    with pytest.raises(ValueError, match="nominal ITSE of bsc"):
        agreement(dict(TABLE3, bsc=math.nan), TABLE4)


def test_laws_that_diverge_nominally_rank_last_and_tie():
    def law(c, itse, status):
        return LawReading(c, itse, status, (0,), (1.0,), ("ok",), 0.0, "")

    laws = (law("bsc", 5e6, "diverged"), law("ibsc", 3e6, "diverged"), law("pid", 9.0, "ok"))
    r = ReadingResult(get_reading("baseline"), laws, "readings/baseline", 0.0)
    # Table 3 orders BSC < IBSC < PID: only the two diverged laws could be ordered, and
    # their penalties are no ITSE, so no pair is reproduced.
    assert r.agreement.pairs == 0 and r.agreement.pairs_total == 3
    assert r.ranking().startswith("PID <")


def test_itse_ratio_is_the_median_over_the_paper():
    assert itse_ratio(TABLE3) == pytest.approx(1.0)
    assert itse_ratio({c: 2 * v for c, v in TABLE3.items()}) == pytest.approx(2.0)
    # one law 1e5 times off does not move the median; geo is not the paper's
    far = {"bsc": 4 * 0.1253, "smc": 0.6579 / 4, "pid": 1e5 * 0.1564, "geo": 1.0}
    assert itse_ratio(far) == pytest.approx(4.0)
    assert itse_ratio({"bsc": 0.1253, "smc": 0.6579 / 4, "pid": 0.1564 * 3}) == pytest.approx(1.0)
    assert math.isnan(itse_ratio({"geo": 1.0}))


def test_majority_verdict():
    assert majority_verdict(["ok", "diverged"]) == "unstable"
    assert majority_verdict(["ok", "ok", "diverged"]) == "stable"
    assert majority_verdict(["ok"]) == "stable"
    with pytest.raises(ValueError):
        majority_verdict([])


# --------------------------------------------------------------------------- readings


def test_the_baseline_flies_the_shipped_scenarios():
    base = get_reading("baseline")
    assert base.differences() == {}
    for which in ("nominal", "robust"):
        assert same_flight(scenario_data(base, which), dict(load_scenario(which).data))


def test_each_reading_changes_what_it_says_and_nothing_else():
    robust = dict(load_scenario("robust").data)
    for r in READINGS[1:]:
        assert r.differences(), r.name
        data = scenario_data(r, "robust")
        assert not same_flight(data, robust), r.name
    force = scenario_data(get_reading("force"), "robust")
    assert force["disturbance"][0]["amplitude"] == pytest.approx(2.0 / 6.24)
    capped = scenario_data(get_reading("rotors-2x"), "nominal")
    hover = math.sqrt(5.2 * 9.81 / (4 * 3.13e-5))  # Table 1's mass, g and kt
    assert capped["plant"]["max_rotor_speed"] == pytest.approx(2 * hover)
    assert scenario_data(get_reading("run-30s"), "nominal")["run"]["duration"] == 30.0
    once = scenario_data(get_reading("draw-once"), "robust")["disturbance"][0]
    assert once["draw"] == "once"


def test_a_readings_file_reads_back_as_its_scenario(tmp_path):
    for name in ("force", "rotors-2x-run-30s", "corner-hz"):
        r = get_reading(name)
        for which in ("nominal", "robust"):
            path = tmp_path / f"{name}-{which}.toml"
            path.write_text(scenario_toml(r, which))
            assert same_flight(dict(load_scenario(path).data), scenario_data(r, which))


def test_a_disturbance_only_reading_shares_the_baselines_tuning():
    for name in ("force", "draw-shared", "draw-once"):
        assert tuning_owner(get_reading(name)).name == "baseline"
    for name in ("tilt-30", "corner-hz", "rotors-2x", "run-10s"):
        assert tuning_owner(get_reading(name)).name == name


def test_unknown_readings_are_refused_naming_the_allowed():
    with pytest.raises(ValueError, match="unknown name 'nope'; allowed: baseline, run-10s"):
        get_reading("nope")
    assert check_readings(None) == READINGS
    assert [r.name for r in check_readings(["tilt-30", "baseline"])] == ["baseline", "tilt-30"]


def test_a_reading_changes_the_flight():
    # The example gains flown under a reading and under the project's own reading differ.
    g = pyquad.example_gains("bsc")
    base = pyquad.simulate("bsc", g, "nominal", duration=2.0).itse
    for name in ("corner-hz", "derivative-exact", "tilt-30"):
        sc = load_scenario("nominal")
        sc = type(sc)(name, "test", scenario_data(get_reading(name), "nominal"))
        assert pyquad.simulate("bsc", g, sc, duration=2.0).itse != base, name


def test_the_evaluator_flies_each_seed_as_evaluate_does():
    g = pyquad.example_gains("bsc")[None, :]
    with Evaluator("bsc", "robust", 2.0, 0.001, 0, workers=1) as ev:
        per_seed = [ev(g, seed=s).itse[0] for s in (0, 1, 2)]
        default = ev(g).itse[0]
    truth = [pyquad.evaluate("bsc", g, "robust", 2.0, 0.001, s).itse[0] for s in (0, 1, 2)]
    assert per_seed == truth and default == truth[0]
    assert len(set(per_seed)) == 3


# --------------------------------------------------------------------------- the study


def _mtimes(folder: Path) -> dict[str, int]:
    return {str(p): p.stat().st_mtime_ns for p in sorted(folder.rglob("*")) if p.is_file()}


def test_two_readings_end_to_end_then_skipped_on_rerun(tmp_path):
    out = tmp_path / "r"
    laws = ["--ctrl", "pid", "--ctrl", "bsc", "--ctrl", "geo"]
    args = ["readings", "--reading", "force", "--reading", "run-10s", *laws, *TINY]
    args += ["--out", str(out)]
    r = _run(args)
    assert r.exit_code == 0, r.output
    for name in ("force", "run-10s"):
        assert f"| {name} |" in r.output
    doc = json.loads((out / "readings.json").read_text())
    assert {d["reading"]["name"] for d in doc["readings"]} == {"force", "run-10s"}
    assert doc["command"].startswith("quadbench readings --reading force")
    # force changes only the disturbance: tuned once, in the baseline's folder.
    for c in ("pid", "bsc", "geo"):
        assert (out / "readings" / "baseline" / c / "gains.json").is_file()
        assert (out / "readings" / "run-10s" / c / "checkpoint.json").is_file()
        assert not (out / "readings" / "force" / c).exists()
        meta = json.loads((out / "readings" / "run-10s" / c / "metadata.json").read_text())
        assert meta["duration"] == 10.0 and meta["population"] == 5
    force = json.loads((out / "readings" / "force" / "reading.json").read_text())["result"]
    assert force["tuned_in"] == "readings/baseline"
    for law in force["laws"]:
        g = json.loads((out / law["gains_file"]).read_text())
        assert law["tuned_itse"] == g["itse"]
        assert len(law["robust_status"]) == 2
    # the table's counts are the agreement of the numbers it holds
    for d in doc["readings"]:
        laws = {x["controller"]: x for x in d["laws"] if x["controller"] in TABLE3}
        assert set(laws) == {"pid", "bsc"}  # geo is not counted
        bad = {c: sum(s != "ok" for s in x["robust_status"]) for c, x in laws.items()}
        verdicts = sum((2 * bad[c] >= 2) == (TABLE4[c] == "unstable") for c in laws)
        assert d["agreement"]["table4_verdicts"] == verdicts
        ok = {c: x["tuned_status"] == "ok" for c, x in laws.items()}
        # BSC is ahead of PID in Table 3: reproduced if ours is ahead, or only PID diverged
        itse = {c: x["tuned_itse"] for c, x in laws.items()}
        ahead = ok["bsc"] and (not ok["pid"] or itse["bsc"] < itse["pid"])
        assert d["agreement"]["table3_pairs"] == int(ahead)
    for ext in ("md", "csv", "tex"):
        assert (out / f"readings.{ext}").is_file() and (out / f"readings_detail.{ext}").is_file()
    before = _mtimes(out / "readings")
    again = _run(args)
    assert again.exit_code == 0, again.output
    assert "0 tuning runs, 2 readings reused" in again.output
    assert _mtimes(out / "readings") == before  # nothing tuned, flown or written again


def test_an_interrupted_tuning_needs_resume_and_continues(tmp_path):
    out = str(tmp_path / "r")
    base = ["readings", "--reading", "tilt-30", "--ctrl", "bsc", "--seeds", "1"]
    base += ["--population", "5", "--workers", "1", "--quiet", "--out", out]
    assert _run([*base, "--iterations", "1"]).exit_code == 0
    # A longer budget finds the finished 1-iteration run as one to continue.
    r = _run([*base, "--iterations", "2"])
    assert r.exit_code == 1 and "pass --resume" in r.output
    r = _run([*base, "--iterations", "2", "--resume"])
    assert r.exit_code == 0, r.output
    ck = json.loads((Path(out) / "readings" / "tilt-30" / "bsc" / "checkpoint.json").read_text())
    assert ck["generation"] == 3 and len(ck["history"]) == 3
    fresh = tune(
        "bsc",
        scenario=str(Path(out) / "readings" / "tilt-30" / "nominal.toml"),
        population=5,
        iterations=2,
        workers=1,
        out_dir=str(tmp_path / "fresh"),
        progress=False,
    )
    assert ck["history"] == fresh.history  # the resumed run is the uninterrupted one


def test_unknown_reading_exits_2_with_the_list():
    r = CliRunner().invoke(cli, ["readings", "--reading", "nope"])
    assert r.exit_code == 2
    for name in READING_NAMES:
        assert name in r.output


def test_list_prints_every_reading():
    r = _run(["readings", "--list"])
    assert r.exit_code == 0
    for name in READING_NAMES:
        assert f"| {name} |" in r.output


def test_an_edited_scenario_file_is_refused(tmp_path):
    out = tmp_path / "r"
    folder = out / "readings" / "tilt-60"
    folder.mkdir(parents=True)
    (folder / "nominal.toml").write_text("[readings]\ntilt_limit = 50.0\n")
    r = CliRunner().invoke(cli, ["readings", "--reading", "tilt-60", *TINY, "--out", str(out)])
    assert r.exit_code == 2 and "nominal.toml" in r.output and "tilt-60" in r.output


def test_a_reading_not_in_the_table_is_refused_by_name():
    with pytest.raises(ValueError, match="reading: unknown name"):
        run_readings(["baseline", "tilt-45"])


def test_readings_on_a_dask_cluster_equal_the_local_run(tmp_path):
    pytest.importorskip("distributed")
    from test_dask_cluster import dask_cluster

    kw = dict(controllers=["bsc"], seeds=2, progress=False, log=lambda m: None)
    budget = pyquad.results.get_budget("quick", 5, 1)
    local = run_readings(["tilt-30"], budget, tmp_path / "local", workers=1, **kw)
    with dask_cluster(tmp_path) as cluster:
        remote = run_readings(
            ["tilt-30"], budget, tmp_path / "dask", workers=2, dask_address=cluster.address, **kw
        )
    a, b = local.results[0].law("bsc"), remote.results[0].law("bsc")
    assert a.tuned_itse == b.tuned_itse and a.robust_itse == b.robust_itse
    assert np.isfinite(a.tuned_itse)
    assert os.path.isfile(tmp_path / "dask" / "readings" / "tilt-30" / "bsc" / "gains.json")

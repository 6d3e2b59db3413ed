"""The league (docs/league.md): protocols, the runner, its database, its flights' figures."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import pyquad
from pyquad.league.analysis import analyse
from pyquad.league.protocol import ProtocolError, builtin_protocols, load_protocol
from pyquad.league.runner import run_league
from pyquad.league.store import LeagueDB, LeagueError
from pyquad.tuning import tune

SMALL = """\
name = "small"
description = "a small league for the tests"
[tuning]
flights = [{ scenario = "nominal", seeds = [0] }, { scenario = "figure8", seeds = [3] }]
population = 10
budget = 40
tuner_seeds = 2
[[test]]
name = "robust"
scenario = "robust"
seeds = 2
[[test]]
name = "figure eight, unseen"
scenario = "figure8"
seeds = 1
"""
STEP_TEST = '[[test]]\nname = "step"\nscenario = "step"\nseeds = [4]\n'


def protocol(tmp_path: Path, text: str = SMALL, name: str = "p.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def db_rows(path: Path) -> tuple[list, list]:
    with LeagueDB.read(path) as db:
        tunings = sorted((t.law, t.tuner_seed, t.gains, t.train_cost) for t in db.tunings())
        flights = [
            (f.law, f.tuner_seed, f.test, f.seed, f.status, f.itse, f.rmse, f.failed)
            for f in db.flights()
        ]
    return tunings, flights


# ---------------------------------------------------------------------- protocols
def test_the_shipped_protocols_load_and_hold_the_conditions_they_promise():
    assert set(builtin_protocols()) == {"paper", "realistic", "agile"}
    realistic = load_protocol("realistic")
    assert realistic.budget == 20_000 and len(realistic.tuner_seeds) == 10
    scenarios = {t.flight.label for t in realistic.tests}
    for needed in ("realistic-ramp", "realistic-gusty", "realistic-light", "realistic-heavy",
                   "realistic-circle-2", "realistic-circle-5", "realistic-lemniscate",
                   "realistic-step", "realistic-hover-gusty", "realistic-tw25-ramp"):  # fmt: skip
        assert needed in scenarios
    for name in builtin_protocols():
        p = load_protocol(name)
        train = set(p.training_pairs())
        for t in p.tests:
            assert t.training_flight or not train & set(t.flight.pairs()), (name, t.name)
    paper = load_protocol("paper")
    assert paper.budget == 80 * 1001 and paper.rank == "itse"


BAD = [
    (SMALL.replace("budget = 40", "budget = 40\nbudgett = 3"), ["unknown key", "tuning.budgett"]),
    (SMALL.replace('"robust"\nseeds = 2', '"robust"\nseeds = 0'),
     ["test[0].seeds", "0", "1 .. 1000"]),
    (SMALL.replace('seeds = 1\n', 'seeds = [3]\n'),
     ["test[1]", "repeats the training flight", "figure8", "seed 3"]),
    (SMALL.replace('"robust"\nseeds', '"no-such"\nseeds'), ["test[0].scenario", "no-such"]),
    (SMALL.replace("budget = 40", "budget = 45"), ["tuning.budget", "45", "multiple"]),
    (SMALL.replace("tuner_seeds = 2", "tuner_seeds = [1, 1]"), ["tuning.tuner_seeds", "distinct"]),
    (SMALL.replace("population = 10", "population = 10\noptimizer = \"sgd\""),
     ["tuning.optimizer", "sgd", "fpa-ga"]),
    (SMALL + "[metrics]\nrank = \"speed\"\n", ["metrics.rank", "speed", "rmse"]),
    (SMALL + "[metrics]\nfailure_error = nan\n", ["metrics.failure_error", "nan"]),
    (SMALL.replace("[tuning]", "[tunings]"), ["unknown key", "tunings"]),
    (SMALL + STEP_TEST.replace('"step"\nscenario', '"robust"\nscenario'),
     ["test[2].name", "robust", "no other test"]),
    ("[tuning\n", ["malformed TOML"]),
]  # fmt: skip


@pytest.mark.parametrize("text, words", BAD)
def test_a_bad_protocol_is_refused_naming_the_file_key_and_value(tmp_path, text, words):
    path = protocol(tmp_path, text)
    with pytest.raises(ProtocolError) as err:
        load_protocol(path)
    message = str(err.value)
    assert str(path) in message
    for w in words:
        assert w in message, (w, message)


def test_an_unknown_protocol_name_lists_the_shipped_ones():
    with pytest.raises(ProtocolError, match="agile, paper, realistic"):
        load_protocol("nope")


# ---------------------------------------------------------------------- the runner
@pytest.fixture(scope="module")
def small_league(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("league")
    db = tmp / "l.sqlite"
    counts = run_league(db, ["pid", "bsc"], protocol(tmp), workers=2, progress=False)
    return tmp, db, counts


def test_each_tuning_is_the_tuners_own_run(small_league, tmp_path):
    tmp, db, counts = small_league
    assert counts == {"planned": 4, "done_before": 0, "ran": 4}
    with LeagueDB.read(db) as store:
        tunings = {(t.law, t.tuner_seed): t for t in store.tunings()}
    for (law, seed), t in tunings.items():
        direct = tune(
            law, scenario=["nominal", "figure8"], scenario_seeds=[0, 3], population=10,
            iterations=3, seed=seed, workers=1, out_dir=tmp_path / f"{law}{seed}", progress=False,
        )  # fmt: skip
        np.testing.assert_array_equal(direct.best_gains, t.gains)
        assert t.train_cost == direct.best_itse / 2
        assert t.evaluations == 40 and t.generations == 4
        assert 0 < t.step_us < 50


def test_every_flight_is_measured_against_an_independent_recomputation(small_league):
    _, db, _ = small_league
    with LeagueDB.read(db) as store:
        gains = {(t.law, t.tuner_seed): t.gains for t in store.tunings()}
        flights = store.flights()
    assert len(flights) == 4 * 3
    scenario = {"robust": "robust", "figure eight, unseen": "figure8"}
    for f in flights:
        res = pyquad.simulate(f.law, gains[(f.law, f.tuner_seed)], scenario[f.test], seed=f.seed)
        e = np.sqrt(((res.reference[:, :3] - res.state[:, :3]) ** 2).sum(axis=1))
        assert f.rmse == pytest.approx(math.sqrt(np.mean(e * e)), rel=1e-12)
        assert f.max_error == pytest.approx(e.max(), rel=1e-12)
        assert f.itse == res.itse and f.status == res.status
        assert f.failed == int(res.status != "ok" or e.max() > 2.0)
        mass = 6.24 if f.test == "robust" else 5.2
        assert f.peak_tw == pytest.approx(res.U[:, 0].max() / (mass * 9.81), rel=1e-12)
        tilt = np.degrees(np.abs(res.state[:, 3:5]).max(axis=1))
        assert f.tilt_time == pytest.approx(0.001 * np.count_nonzero(tilt > 45.0), abs=1e-12)
        assert f.saturation_time == 0.0  # no cap in these scenarios


def test_a_rerun_does_nothing_and_an_added_test_flies_on_the_recorded_tunings(tmp_path):
    db = tmp_path / "l.sqlite"
    run_league(db, ["pid", "bsc"], protocol(tmp_path), workers=2, progress=False)
    before = db_rows(db)
    assert run_league(db, ["pid", "bsc"], protocol(tmp_path), progress=False)["ran"] == 0
    assert db_rows(db) == before
    extended = protocol(tmp_path, SMALL + STEP_TEST, "extended.toml")
    assert run_league(db, ["pid", "bsc"], extended, workers=1, progress=False)["ran"] == 0
    tunings, flights = db_rows(db)
    assert tunings == before[0]  # no tuning again
    assert len(flights) == len(before[1]) + 4 and set(before[1]) < set(flights)
    with LeagueDB.read(db) as store:
        result = analyse(store.definition(), store.tunings(), store.flights(), store.tests())
    assert {s.law for s in result.laws} == {"pid", "bsc"} and len(result.tests) == 3


def test_another_protocol_setting_is_refused_naming_it(small_league):
    tmp, db, _ = small_league
    other = protocol(tmp, SMALL.replace("budget = 40", "budget = 50"), "other.toml")
    with pytest.raises(LeagueError, match="budget: the database has 40, this league 50"):
        run_league(db, ["pid"], other, progress=False)
    edited = protocol(tmp, SMALL.replace('"robust"\nseeds', '"payload"\nseeds'), "edited.toml")
    with pytest.raises(LeagueError, match="test 'robust' was flown on scenario"):
        run_league(db, ["pid"], edited, progress=False)


def test_an_unknown_law_is_refused_before_anything_runs(tmp_path):
    db = tmp_path / "l.sqlite"
    with pytest.raises(ValueError, match="nope"):
        run_league(db, ["pid", "nope"], protocol(tmp_path), progress=False)
    assert not db.exists() or db.stat().st_size == 0


def test_ctrl_c_keeps_what_is_recorded_and_a_rerun_ends_as_one_run_would(tmp_path, small_league):
    _, whole, _ = small_league
    db = tmp_path / "l.sqlite"

    def stop(_):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_league(db, ["pid", "bsc"], protocol(tmp_path), workers=1, progress=False, on_task=stop)
    assert len(db_rows(db)[0]) == 1
    run_league(db, ["pid", "bsc"], protocol(tmp_path), workers=1, progress=False)
    assert db_rows(db) == db_rows(whole)


KILLED = """\
import sys
from pyquad.league.runner import run_league
run_league(sys.argv[1], ["bsc"], sys.argv[2], workers=1, progress=False)
"""


def test_kill_9_mid_tuning_loses_nothing_but_the_tuning_in_flight(tmp_path):
    text = SMALL.replace("budget = 40", "budget = 3000").replace(
        "tuner_seeds = 2", "tuner_seeds = 1"
    )
    p = protocol(tmp_path, text)
    whole = tmp_path / "whole.sqlite"
    run_league(whole, ["bsc"], p, workers=1, progress=False)
    db = tmp_path / "killed.sqlite"
    script = tmp_path / "run.py"
    script.write_text(KILLED)
    env = {**os.environ, "PYTHONPATH": ""}
    proc = subprocess.Popen([sys.executable, "-P", str(script), str(db), str(p)], env=env)
    checkpoint = tmp_path / "killed.sqlite.runs" / "bsc-seed0" / "bsc" / "checkpoint.json"
    deadline = time.monotonic() + 120
    while not checkpoint.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(1.2)  # a later checkpoint than the first
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert checkpoint.exists()
    run_league(db, ["bsc"], p, workers=1, progress=False)
    assert db_rows(db) == db_rows(whole)


LAW = """\
import math

class YawShy:
    '''Hover's z PD and attitude levelling; raises once the reference asks for yaw.'''
    name = "yaw_shy"
    params = [("z.kp", 0.0, 50.0), ("z.kd", 0.0, 50.0),
              ("phi.kp", 0.0, 1e4), ("phi.kd", 0.0, 200.0)]

    def __init__(self, gains):
        self.kp, self.kd, self.ka, self.kw = (float(v) for v in gains)

    def update(self, t, state, reference):
        if reference[0, 3] != 0.0:
            raise RuntimeError("yaw_shy cannot yaw")
        s = state.tolist()
        uz = (reference[2, 2] + self.kp * (reference[0, 2] - s[2])
              + self.kd * (reference[1, 2] - s[8]))
        u1 = (uz + 9.81) * 5.2 / (math.cos(s[3]) * math.cos(s[4]))
        return [u1, 3.8e-3 * (-self.ka * s[3] - self.kw * s[9]),
                3.8e-3 * (-self.ka * s[4] - self.kw * s[10]), 0.0]
"""


def test_a_python_law_joins_and_a_flight_it_fails_is_recorded_with_its_message(tmp_path):
    law_file = tmp_path / "yaw_shy.py"
    law_file.write_text(LAW)
    text = SMALL.replace("population = 10\nbudget = 40", "population = 5\nbudget = 10")
    text = text.replace("tuner_seeds = 2", "tuner_seeds = 1") + STEP_TEST
    db = tmp_path / "l.sqlite"
    law = f"{law_file}:YawShy"
    run_league(db, [law, "pid"], protocol(tmp_path, text), workers=1, progress=False)
    with LeagueDB.read(db) as store:
        flights = store.flights()
        assert "sha256" in store.laws()[law]
    step = [f for f in flights if f.law == law and f.test == "step"]
    assert len(step) == 1 and step[0].status == "error" and step[0].failed == 1
    assert "yaw_shy cannot yaw" in step[0].message and math.isnan(step[0].rmse)
    others = [f for f in flights if f.law == law and f.test != "step"]
    assert others and all(f.status != "error" for f in others)
    law_file.write_text(LAW + "\n# edited\n")
    with pytest.raises(LeagueError, match="another source"):
        run_league(db, [law], protocol(tmp_path, text), progress=False)


def test_a_league_on_a_real_dask_cluster_gives_the_process_pool_result(tmp_path, small_league):
    from test_dask_cluster import dask_cluster

    _, whole, _ = small_league
    db = tmp_path / "dask.sqlite"
    with dask_cluster(tmp_path) as cluster:
        run_league(
            db, ["pid", "bsc"], protocol(tmp_path), dask_address=cluster.address, progress=False
        )
    assert db_rows(db) == db_rows(whole)


PAPERLIKE = """\
name = "paperlike"
[tuning]
flights = [{ scenario = "nominal", seeds = [0] }]
population = 10
budget = 40
tuner_seeds = 3
[[test]]
name = "Table 3: nominal"
scenario = "nominal"
seeds = [0]
training_flight = true
[[test]]
name = "Table 4: robust"
scenario = "robust"
seeds = 3
[metrics]
rank = "itse"
"""


def test_the_paper_check_counts_pairs_and_verdicts_as_the_flights_say(tmp_path):
    from itertools import combinations

    from pyquad.league.paper_check import check_paper
    from pyquad.league.report import league_report
    from pyquad.studies.readings_agreement import paper_nominal, paper_verdicts

    db = tmp_path / "p.sqlite"
    laws = ["pid", "bsc", "ibsc", "smc", "ismc"]
    run_league(db, laws, protocol(tmp_path, PAPERLIKE), workers=2, progress=False)
    with LeagueDB.read(db) as store:
        flights = store.flights()
    check = check_paper(flights, [0, 1, 2])
    paper, verdicts = paper_nominal(), paper_verdicts()
    for s in check.seeds:
        nominal = {
            f.law: (1e300 if f.status != "ok" else f.itse)
            for f in flights
            if f.tuner_seed == s.tuner_seed and f.test == "Table 3: nominal"
        }
        agree = sum(
            (nominal[a] - nominal[b]) * (paper[a] - paper[b]) > 0 for a, b in combinations(laws, 2)
        )
        assert s.pairs == agree
        for law in laws:
            key = (law, s.tuner_seed, "Table 4: robust")
            fails = [f.status != "ok" for f in flights if (f.law, f.tuner_seed, f.test) == key]
            assert s.verdict[law] == ("unstable" if 2 * sum(fails) >= len(fails) else "stable")
        assert s.verdicts == sum(s.verdict[c] == verdicts[c] for c in laws)
    assert not any(p.reproduced for p in check.pairs)  # 3 seeds can never separate a pair
    paths = league_report(db, tmp_path / "report", figures=False)
    assert {"paper_pairs.md", "paper_verdicts.md", "paper_seeds.csv"} <= {p.name for p in paths}
    assert "pairs over tuner seeds" in (tmp_path / "report" / "index.html").read_text()


def test_the_cli_runs_reports_exports_and_lists(tmp_path):
    from click.testing import CliRunner
    from quadbench_cli.main import cli

    runner = CliRunner()
    listed = runner.invoke(cli, ["protocols"])
    assert listed.exit_code == 0 and "realistic" in listed.output and "agile" in listed.output
    shown = runner.invoke(cli, ["protocols", "show", "paper"])
    assert shown.exit_code == 0
    assert shown.output == Path(load_protocol("paper").source).read_text()
    p = protocol(tmp_path)
    db = tmp_path / "l.sqlite"
    ran = runner.invoke(cli, ["league", "--protocol", str(p), "--db", str(db), "--ctrl", "pid",
                              "--ctrl", "bsc", "--workers", "1", "--no-progress"])  # fmt: skip
    assert ran.exit_code == 0, ran.output
    assert "4 tunings planned, 0 already done, 4 run now" in ran.output
    again = runner.invoke(cli, ["league", "--protocol", str(p), "--db", str(db), "--ctrl", "pid",
                                "--ctrl", "bsc", "--no-progress"])  # fmt: skip
    assert "4 already done, 0 run now" in again.output
    out = tmp_path / "report"
    rep = runner.invoke(
        cli, ["league", "report", "--db", str(db), "--out", str(out), "--no-figures"]
    )
    assert rep.exit_code == 0, rep.output
    assert (out / "index.html").is_file() and (out / "leaderboard.csv").is_file()
    exp = runner.invoke(cli, ["league", "export", "--db", str(db), "--out", str(tmp_path / "g")])
    assert exp.exit_code == 0 and sorted(x.name for x in (tmp_path / "g").iterdir()) == [
        "bsc.json", "pid.json"]  # fmt: skip
    bad = runner.invoke(cli, ["league", "--protocol", "nope", "--db", str(db)])
    assert bad.exit_code == 2 and "unknown name 'nope'" in bad.output
    law = runner.invoke(cli, ["league", "--protocol", str(p), "--db", str(db), "--ctrl", "lqrx"])
    assert law.exit_code == 2 and "lqrx" in law.output


def test_readings_over_tuner_seeds_run_each_reading_as_a_league(tmp_path):
    from click.testing import CliRunner
    from quadbench_cli.main import cli

    out = tmp_path / "r"
    args = ["readings", "--reading", "rotors-2x-tilt-30", "--tuner-seeds", "2", "--population",
            "5", "--iterations", "1", "--seeds", "2", "--out", str(out), "--quiet"]  # fmt: skip
    for law in ("pid", "bsc", "ibsc", "smc", "ismc"):
        args += ["--ctrl", law]
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0, res.output
    assert "rotors-2x-tilt-30 | 2 |" in res.output
    db = out / "readings" / "rotors-2x-tilt-30" / "league.sqlite"
    with LeagueDB.read(db) as store:
        assert len(store.tunings()) == 10
        assert store.definition()["budget"] == 10
    assert "## rotors-2x-tilt-30" in (out / "readings_seeds.md").read_text()


LEAGUES = Path(__file__).resolve().parents[2] / "docs" / "league" / "data"


@pytest.mark.parametrize("db", sorted(LEAGUES.glob("*.sqlite")), ids=lambda p: p.stem)
def test_the_shipped_league_gains_are_each_laws_median_seed(db):
    from click.testing import CliRunner
    from quadbench_cli.main import cli

    from pyquad.gains_sets import gains_set_names, load_gains_set, load_one

    name = "paper-league" if db.stem == "paper" else db.stem
    assert name in gains_set_names()
    with LeagueDB.read(db) as store:
        result = analyse(store.definition(), store.tunings(), store.flights(), store.tests())
    shipped = load_gains_set(gains_set=name, controllers=[s.law for s in result.laws])
    for s in result.laws:
        median = result.gains[(s.law, s.median_seed)]
        np.testing.assert_array_equal(load_one(s.law, tuned=name), median)
        np.testing.assert_array_equal(shipped[s.law].gains, median)
    law = result.laws[0].law
    res = CliRunner().invoke(cli, ["simulate", "--ctrl", law, "--tuned", name, "--json"])
    assert res.exit_code == 0, res.output
    import json

    flown = pyquad.simulate(law, result.gains[(law, result.laws[0].median_seed)], "nominal")
    assert json.loads(res.output)["itse"] == flown.itse

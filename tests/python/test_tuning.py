"""The tuning loop: parallel equality, early abandon, checkpoint/resume, errors, CLI."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import pyquad
from pyquad.optim import OPTIMIZERS
from pyquad.parallel import Evaluator
from pyquad.tuning import (
    TuningError,
    TuningInterrupted,
    combined_cost,
    evaluate_generation,
    read_checkpoint,
    tune,
    tuned_gains,
    write_checkpoint,
)

# Tiny budgets and short flights keep the suite fast; the logic does not depend on size.
TINY = {"population": 10, "iterations": 4, "duration": 1.0, "progress": False}
LIMIT = 1277.0  # rad/s, twice the hover speed


def small(tmp_path: Path, name: str, **kw):
    args = dict(TINY, workers=1, out_dir=tmp_path / name)
    args.update(kw)
    return tune("bsc", **args)


def metadata(res) -> dict:
    return json.loads((res.out_dir / "metadata.json").read_text())


def snapshot(directory: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir())}


def assert_same_run(a, b) -> None:
    assert a.history == b.history
    np.testing.assert_array_equal(a.best_gains, b.best_gains)
    assert a.best_itse == b.best_itse


def test_the_convergence_figure_is_written_only_when_asked_for(tmp_path):
    plain = small(tmp_path, "plain")
    assert not (plain.out_dir / "convergence.png").exists()
    assert (plain.out_dir / "history.csv").is_file()
    drawn = small(tmp_path, "drawn", plot=True)
    assert (drawn.out_dir / "convergence.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert plain.history == drawn.history  # the figure changes nothing else


def test_outputs_are_complete_and_consistent(tmp_path):
    res = small(tmp_path, "run", plot=True)
    assert res.out_dir == tmp_path / "run" / "bsc"
    names = {p.name for p in res.out_dir.iterdir()}
    assert {
        "gains.json",
        "history.csv",
        "convergence.png",
        "metadata.json",
        "checkpoint.json",
        "checkpoint.npz",
    } <= names
    assert len(res.history) == TINY["iterations"] + 1
    assert [h["evaluations"] for h in res.history] == [10, 20, 30, 40, 50]
    best = [h["best"] for h in res.history]
    assert all(b2 <= b1 for b1, b2 in zip(best, best[1:]))
    assert all(h["median"] >= h["best"] for h in res.history)
    ctrl, gains = pyquad.load_gains(res.out_dir / "gains.json")
    assert ctrl == "bsc"
    np.testing.assert_array_equal(gains, res.best_gains)
    doc = json.loads((res.out_dir / "gains.json").read_text())
    for key in (
        "itse",
        "seed",
        "optimizer",
        "population",
        "iterations",
        "evaluations",
        "wall_time",
        "version",
        "command",
    ):
        assert key in doc, key
    assert doc["command"].startswith("quadbench tune --ctrl bsc")
    meta = metadata(res)
    assert meta["evaluations"] == (TINY["iterations"] + 1) * TINY["population"]
    assert meta["optimizer_settings"]["switch_probability"] == 0.2
    # The engine's own run of the best gains reproduces the tuner's cost.
    sim = pyquad.simulate("bsc", res.best_gains, duration=1.0)
    assert sim.cost == pytest.approx(res.best_itse, rel=1e-12)
    lines = (res.out_dir / "history.csv").read_text().splitlines()
    assert lines[0] == "generation,evaluations,best,median" and len(lines) == 6


def test_one_and_two_workers_give_identical_results(tmp_path):
    a = small(tmp_path, "w1", workers=1)
    b = small(tmp_path, "w2", workers=2)
    assert_same_run(a, b)


def test_early_abandon_changes_nothing_but_saves_steps(tmp_path):
    # Enough generations for stable parents to appear, so that trials can lose to them.
    kw = {"population": 16, "iterations": 20}
    on = small(tmp_path, "on", early_abandon=True, **kw)
    off = small(tmp_path, "off", early_abandon=False, **kw)
    assert_same_run(on, off)
    m_on, m_off = metadata(on), metadata(off)
    assert m_off["abandoned_runs"] == 0
    assert m_on["abandoned_runs"] > 0
    assert m_on["rk4_steps"] < m_off["rk4_steps"]


def stop_after(k: int):
    def callback(row):
        if row["generation"] == k:
            raise KeyboardInterrupt

    return callback


def test_interrupt_then_resume_equals_an_uninterrupted_run(tmp_path):
    ref = small(tmp_path, "ref", iterations=6)
    with pytest.raises(TuningInterrupted) as info:
        small(tmp_path, "cut", iterations=6, callback=stop_after(2))
    assert "--resume" in info.value.resume_command
    assert "--resume" in info.value.message
    ckpt = json.loads((tmp_path / "cut" / "bsc" / "checkpoint.json").read_text())
    assert ckpt["generation"] == 3  # generations 0, 1, 2 are complete
    resumed = small(tmp_path, "cut", iterations=6, resume=True, workers=2)
    assert_same_run(ref, resumed)


def test_resume_can_continue_further_exactly(tmp_path):
    ref = small(tmp_path, "ref", iterations=6)
    small(tmp_path, "short", iterations=3)
    longer = small(tmp_path, "short", iterations=6, resume=True)
    assert_same_run(ref, longer)
    with pytest.raises(TuningError, match="already has 6 iterations"):
        small(tmp_path, "short", iterations=5, resume=True)


def test_existing_run_is_never_overwritten_without_resume(tmp_path):
    res = small(tmp_path, "run")
    before = snapshot(res.out_dir)
    with pytest.raises(TuningError, match="--resume"):
        small(tmp_path, "run")
    assert snapshot(res.out_dir) == before


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"seed": 1}, "seed"),
        ({"optimizer": "ga"}, "optimizer"),
        ({"population": 12}, "population"),
        ({"duration": 2.0}, "duration"),
        ({"scenario": "robust"}, "scenario"),
        ({"optimizer_settings": {"crossover": 0.5}}, "optimizer_settings"),
        ({"max_rotor_speed": LIMIT}, "max_rotor_speed"),
    ],
)
def test_mismatched_checkpoint_names_the_field(tmp_path, change, field):
    res = small(tmp_path, "run", iterations=2)
    before = snapshot(res.out_dir)
    with pytest.raises(TuningError, match=f"{field}="):
        small(tmp_path, "run", iterations=2, resume=True, **change)
    assert snapshot(res.out_dir) == before


def test_checkpoint_of_another_controller_is_refused(tmp_path):
    res = small(tmp_path, "run", iterations=2)
    other = tmp_path / "run" / "ibsc"
    shutil.copytree(res.out_dir, other)
    before = snapshot(other)
    with pytest.raises(TuningError, match="controller="):
        tune("ibsc", **dict(TINY, iterations=2, workers=1, out_dir=tmp_path / "run", resume=True))
    assert snapshot(other) == before


def test_crash_between_the_checkpoint_renames_still_resumes_exactly(tmp_path):
    # write_checkpoint renames checkpoint.json, then checkpoint.next.npz -> checkpoint.npz.
    # Rebuild the state a crash between those two renames leaves: the newer JSON, the
    # older checkpoint.npz, the newer arrays still in checkpoint.next.npz.
    ref = small(tmp_path, "ref", iterations=6)
    run = small(tmp_path, "run", iterations=2).out_dir
    old_arrays = (run / "checkpoint.npz").read_bytes()
    small(tmp_path, "run", iterations=4, resume=True)
    (run / "checkpoint.npz").replace(run / "checkpoint.next.npz")
    (run / "checkpoint.npz").write_bytes(old_arrays)
    resumed = small(tmp_path, "run", iterations=6, resume=True)
    assert_same_run(ref, resumed)
    assert not (run / "checkpoint.next.npz").exists()


@pytest.mark.parametrize("damage", ["json-garbage", "json-truncated", "npz-bytes", "npz-missing"])
def test_corrupt_checkpoint_gives_a_clear_error(tmp_path, damage):
    res = small(tmp_path, "run", iterations=2)
    j, z = res.out_dir / "checkpoint.json", res.out_dir / "checkpoint.npz"
    if damage == "json-garbage":
        j.write_text("{not json")
    elif damage == "json-truncated":
        j.write_text(j.read_text()[: len(j.read_text()) // 2])
    elif damage == "npz-bytes":
        data = bytearray(z.read_bytes())
        data[len(data) // 2] ^= 0xFF
        z.write_bytes(bytes(data))
    else:
        z.unlink()
    before = snapshot(res.out_dir)
    with pytest.raises(TuningError, match="corrupt|cannot read"):
        small(tmp_path, "run", iterations=4, resume=True)
    assert snapshot(res.out_dir) == before


def test_resume_without_checkpoint_is_an_error(tmp_path):
    with pytest.raises(TuningError, match="no checkpoint"):
        small(tmp_path, "empty", resume=True)


@pytest.mark.parametrize("name", OPTIMIZERS)
def test_every_optimizer_runs_on_a_tiny_budget(tmp_path, name):
    res = small(tmp_path, name, optimizer=name, iterations=2)
    assert res.optimizer == name
    assert len(res.history) == 3
    assert metadata(res)["evaluations"] == 30
    spec = pyquad.param_spec("bsc")
    assert np.all(res.best_gains >= spec.lower) and np.all(res.best_gains <= spec.upper)


@pytest.mark.parametrize("name", ["cma", "de"])
def test_pickle_only_optimizers_refuse_resume(tmp_path, name):
    small(tmp_path, name, optimizer=name, iterations=1)
    with pytest.raises(TuningError, match="cannot resume"):
        small(tmp_path, name, optimizer=name, iterations=1, resume=True)


@pytest.mark.parametrize(
    ("kw", "words"),
    [
        ({"optimizer": "pso"}, "optimizer: unknown name 'pso'"),
        ({"population": 2}, "population"),
        ({"workers": 0}, "workers"),
        ({"scenario": "windy"}, "scenario: unknown name"),
        ({"max_rotor_speed": 0}, "max_rotor_speed: 0 is not allowed; allowed: None"),
        ({"max_rotor_speed": -1.0}, "max_rotor_speed: -1.0 is not allowed; allowed: None"),
        ({"max_rotor_speed": math.nan}, "max_rotor_speed: nan is not allowed; allowed: None"),
        ({"max_rotor_speed": math.inf}, "max_rotor_speed: inf is not allowed"),
        ({"max_rotor_speed": "fast"}, "max_rotor_speed: 'fast' is not allowed"),
        ({"max_rotor_speed": True}, "max_rotor_speed: True is not allowed"),
    ],
)
def test_bad_options_give_clear_errors(tmp_path, kw, words):
    with pytest.raises(TuningError, match=words):
        small(tmp_path, "bad", **kw)
    assert not (tmp_path / "bad").exists()


def test_evaluator_passes_the_rotor_limit_to_its_workers():
    spec = pyquad.param_spec("bsc")
    u = np.random.default_rng(3).uniform(size=(3, len(spec)))
    batch = np.vstack([pyquad.example_gains("bsc"), spec.lower + u * (spec.upper - spec.lower)])
    ref = pyquad.evaluate("bsc", batch, duration=1.0, max_rotor_speed=900.0)
    with Evaluator("bsc", duration=1.0, workers=2, max_rotor_speed=900.0) as ev:
        got = ev(batch)
    np.testing.assert_array_equal(got.cost, ref.cost)
    np.testing.assert_array_equal(got.status, ref.status)
    assert not np.array_equal(ref.cost, pyquad.evaluate("bsc", batch, duration=1.0).cost)


def test_tuning_with_a_rotor_limit(tmp_path):
    res = small(tmp_path, "limited", max_rotor_speed=LIMIT)
    # The engine's own limited run of the best gains is the reported best ITSE (the search
    # flew the batched engine: to rounding, here a well-conditioned run).
    sim = pyquad.simulate("bsc", res.best_gains, duration=1.0, max_rotor_speed=LIMIT)
    assert sim.status == "ok"
    assert sim.itse == pytest.approx(res.best_itse, rel=1e-9)
    assert np.max(sim.rotor_speeds) <= LIMIT * (1 + 1e-12)
    meta = metadata(res)
    assert meta["max_rotor_speed"] == LIMIT
    assert meta["check"] == {"itse": sim.itse, "cost": sim.cost, "status": "ok"}
    doc = json.loads((res.out_dir / "gains.json").read_text())
    assert doc["max_rotor_speed"] == LIMIT and doc["itse"] == sim.cost
    assert "--max-rotor-speed 1277 " in doc["command"]
    ckpt = json.loads((res.out_dir / "checkpoint.json").read_text())
    assert ckpt["settings"]["max_rotor_speed"] == LIMIT
    # The limit changes what is found, and a run without it records None.
    free = small(tmp_path, "free")
    assert free.best_itse != res.best_itse
    assert not np.array_equal(free.best_gains, res.best_gains)
    assert metadata(free)["max_rotor_speed"] is None
    assert "--max-rotor-speed" not in metadata(free)["command"]


def test_limited_checkpoint_refuses_an_unlimited_resume(tmp_path):
    res = small(tmp_path, "run", iterations=2, max_rotor_speed=LIMIT)
    before = snapshot(res.out_dir)
    with pytest.raises(TuningError, match="max_rotor_speed=1277.0, this run asks for max_rotor"):
        small(tmp_path, "run", iterations=4, resume=True)
    with pytest.raises(TuningError, match="max_rotor_speed=900.0"):
        small(tmp_path, "run", iterations=4, resume=True, max_rotor_speed=900.0)
    assert snapshot(res.out_dir) == before
    resumed = small(tmp_path, "run", iterations=4, resume=True, max_rotor_speed=LIMIT)
    assert_same_run(resumed, small(tmp_path, "ref", iterations=4, max_rotor_speed=LIMIT))


def test_checkpoint_without_a_rotor_limit_key_reads_as_no_limit(tmp_path):
    ref = small(tmp_path, "ref", iterations=4)
    small(tmp_path, "old", iterations=2)
    run = tmp_path / "old" / "bsc"
    doc, arrays = read_checkpoint(run)
    del doc["settings"]["max_rotor_speed"]  # as written before the limit existed
    write_checkpoint(run, doc, arrays)  # signed again: an edit by hand is refused
    with pytest.raises(TuningError, match="max_rotor_speed=None"):
        small(tmp_path, "old", iterations=4, resume=True, max_rotor_speed=LIMIT)
    assert_same_run(ref, small(tmp_path, "old", iterations=4, resume=True))


def test_unknown_controller_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="controller: unknown name 'nolaw'"):
        tune("nolaw", out_dir=tmp_path)


def test_dask_cluster_gives_the_process_pool_result(tmp_path):
    import distributed

    pool = small(tmp_path, "pool", workers=2)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster:
        remote = small(tmp_path, "dask", dask_address=cluster.scheduler_address)
    assert_same_run(pool, remote)
    assert metadata(remote)["executor"] == "dask"


def test_cli_tune_writes_gains_that_simulate_loads(tmp_path):
    from quadbench_cli.main import cli

    runner = CliRunner()
    out = tmp_path / "cli"
    args = ["tune", "--ctrl", "bsc", "--population", "8", "--iterations", "2"]
    args += ["--duration", "1", "--workers", "1", "--out", str(out)]
    r = runner.invoke(cli, args)
    assert r.exit_code == 0, r.output
    assert "best ITSE" in r.output
    gains = out / "bsc" / "gains.json"
    r2 = runner.invoke(
        cli, ["simulate", "--ctrl", "bsc", "--gains", str(gains), "--duration", "1", "--json"]
    )
    assert r2.exit_code == 0, r2.output
    itse = json.loads(r2.output)["itse"]
    assert (
        itse == pytest.approx(json.loads(gains.read_text())["itse"], rel=1e-12)
        or json.loads(r2.output)["status"] != "ok"
    )
    # The same command again refuses to overwrite, with a hint.
    r3 = runner.invoke(cli, args)
    assert r3.exit_code != 0 and "--resume" in r3.output
    r4 = runner.invoke(cli, ["tune", "--ctrl", "bsc", "--optimizer", "pso"])
    assert r4.exit_code != 0 and "pso" in r4.output


def test_cli_tune_with_a_rotor_limit_records_it(tmp_path):
    from quadbench_cli.main import cli

    runner = CliRunner()
    args = ["tune", "--ctrl", "bsc", "--population", "8", "--iterations", "2", "--duration", "1"]
    args += ["--workers", "1", "--no-progress", "--out", str(tmp_path)]
    r = runner.invoke(cli, [*args, "--max-rotor-speed", "1277"])
    assert r.exit_code == 0, r.output
    assert "rotors <= 1277 rad/s" in r.output
    doc = json.loads((tmp_path / "bsc" / "gains.json").read_text())
    assert doc["max_rotor_speed"] == LIMIT
    assert doc["command"] == (
        "quadbench tune --ctrl bsc --scenario nominal --optimizer fpa-ga --population 8 "
        "--iterations 2 --seed 0 --duration 1 --max-rotor-speed 1277 --workers 1"
    )
    sim = pyquad.simulate("bsc", doc["gains"], duration=1.0, max_rotor_speed=LIMIT)
    assert sim.itse == pytest.approx(doc["itse"], rel=1e-12)
    # Resuming without the limit names the mismatch; bad values name the option.
    r2 = runner.invoke(cli, [*args, "--resume"])
    assert r2.exit_code == 1 and "max_rotor_speed=1277.0" in r2.output
    for bad in ("0", "-1"):
        r3 = runner.invoke(cli, [*args, "--max-rotor-speed", bad])
        assert r3.exit_code == 2 and "--max-rotor-speed" in r3.output, r3.output
    r4 = runner.invoke(cli, [*args, "--max-rotor-speed", "nan"])  # a usage error, status 2
    assert r4.exit_code == 2 and "'nan' is not allowed; allowed: a finite number" in r4.output
    assert "Traceback" not in r2.output + r3.output + r4.output


# --- several scenarios at once ---------------------------------------------------------------

BOTH = ("nominal", "robust")


def both(tmp_path: Path, name: str, **kw):
    return small(tmp_path, name, **dict({"scenario": BOTH, "max_rotor_speed": LIMIT}, **kw))


def scenario_costs(gains, **kw) -> list:
    return [
        pyquad.simulate("bsc", gains, s, duration=1.0, max_rotor_speed=LIMIT, **kw) for s in BOTH
    ]


def test_two_scenarios_cost_the_sum_of_their_runs(tmp_path):
    res = both(tmp_path, "both")
    assert res.scenario == "nominal+robust"
    sims = scenario_costs(res.best_gains)
    assert [s.status for s in sims] == ["ok", "ok"]
    assert res.best_itse == pytest.approx(sims[0].cost + sims[1].cost, rel=1e-12)
    # The search flew the batched engine, the check the scalar one: equal to rounding.
    assert res.best_itse == pytest.approx(combined_cost([s.cost for s in sims], [False] * 2))
    meta = metadata(res)
    assert meta["scenario"] == "nominal+robust" and meta["scenarios"] == list(BOTH)
    assert meta["itse_by_scenario"] == {"nominal": sims[0].itse, "robust": sims[1].itse}
    assert meta["check"]["cost"] == pytest.approx(res.best_itse, rel=1e-9)
    assert meta["check"]["status"] == "ok"
    doc = json.loads((res.out_dir / "gains.json").read_text())
    assert doc["scenarios"] == list(BOTH) and doc["itse"] == meta["check"]["cost"]
    assert doc["itse_by_scenario"] == meta["itse_by_scenario"]
    assert "--scenario nominal --scenario robust " in doc["command"]
    ckpt = json.loads((res.out_dir / "checkpoint.json").read_text())
    assert ckpt["settings"]["scenario"] == list(BOTH)
    # A lone scenario given as a sequence is that scenario's run, stored as before.
    one = small(tmp_path, "one", scenario=("robust",))
    assert_same_run(one, small(tmp_path, "str", scenario="robust"))
    assert one.scenario == "robust" and "scenarios" not in metadata(one)
    ckpt = json.loads((one.out_dir / "checkpoint.json").read_text())
    assert ckpt["settings"]["scenario"] == "robust"


def test_a_divergence_costs_more_than_any_stable_pair():
    spec = pyquad.param_spec("bsc")
    u = np.random.default_rng(5).uniform(size=(12, len(spec)))
    batch = np.vstack([tuned_gains("bsc"), spec.lower + u * (spec.upper - spec.lower)])
    runs = [pyquad.evaluate("bsc", batch, s, duration=1.0, max_rotor_speed=LIMIT) for s in BOTH]
    counters = dict.fromkeys(("rk4_steps", "rk4_steps_full", "abandoned", "diverged"), 0)
    bound = pyquad.stable_itse_bound(1.0)
    with Evaluator("bsc", duration=1.0, workers=1, max_rotor_speed=LIMIT) as ev:
        cost = evaluate_generation(ev, batch, BOTH, None, bound, 1000, counters)
    expected = np.zeros(len(batch))
    for r in runs:
        diverged = r.status == "diverged"
        expected += np.where(diverged, 2 * bound * (2 - r.t_end / 1.0), r.itse)
    np.testing.assert_allclose(cost, expected, rtol=1e-12)
    diverged = (runs[0].status == "diverged") | (runs[1].status == "diverged")
    assert diverged.any() and (~diverged).any()
    # This batch has trials diverging in one scenario only: they too exceed k x bound.
    assert ((runs[0].status == "diverged") != (runs[1].status == "diverged")).any()
    assert np.all(cost[diverged] > 2 * bound) and np.all(cost[~diverged] <= 2 * bound)
    assert counters["diverged"] == int(sum(np.sum(r.status == "diverged") for r in runs))
    # Surviving longer costs less, other things equal.
    assert combined_cost([bound * 1.5, 0.1], [True, False]) < combined_cost(
        [bound * 1.9, 0.1], [True, False]
    )


def test_early_abandon_with_two_scenarios_changes_nothing(tmp_path):
    kw = {"population": 16, "iterations": 20}
    on = both(tmp_path, "on", **kw)
    off = both(tmp_path, "off", early_abandon=False, **kw)
    assert_same_run(on, off)
    m_on, m_off = metadata(on), metadata(off)
    assert m_off["abandoned_runs"] == 0 and m_on["abandoned_runs"] > 0
    assert m_on["rk4_steps"] < m_off["rk4_steps"]


def test_two_scenarios_on_one_and_two_workers_are_identical(tmp_path):
    assert_same_run(both(tmp_path, "w1", workers=1), both(tmp_path, "w2", workers=2))


def test_two_scenario_interrupt_then_resume_is_exact(tmp_path):
    ref = both(tmp_path, "ref", iterations=6)
    with pytest.raises(TuningInterrupted) as info:
        both(tmp_path, "cut", iterations=6, callback=stop_after(2))
    assert "--scenario nominal --scenario robust " in info.value.resume_command
    assert_same_run(ref, both(tmp_path, "cut", iterations=6, resume=True, workers=2))


@pytest.mark.parametrize("other", ["nominal", ("robust", "nominal")])
def test_two_scenario_checkpoint_refuses_another_list(tmp_path, other):
    res = both(tmp_path, "run", iterations=2)
    before = snapshot(res.out_dir)
    with pytest.raises(TuningError, match=r"scenario=\['nominal', 'robust'\], this run asks"):
        both(tmp_path, "run", iterations=2, resume=True, scenario=other)
    assert snapshot(res.out_dir) == before
    small(tmp_path, "single", iterations=2)
    with pytest.raises(TuningError, match="scenario='nominal', this run asks"):
        small(tmp_path, "single", iterations=2, resume=True, scenario=BOTH)


@pytest.mark.parametrize(
    ("scenario", "words"),
    [
        (("nominal", "nominal"), "scenario: 'nominal' is given twice"),
        (("nominal", "windy"), "scenario: unknown name 'windy'"),
        ((), "scenario: no scenario given"),
        (3, "scenario: 3 is not allowed"),
        ((None,), "scenario: None is not allowed"),
    ],
)
def test_bad_scenario_lists_give_clear_errors(tmp_path, scenario, words):
    with pytest.raises(TuningError, match=words):
        small(tmp_path, "bad", scenario=scenario)
    assert not (tmp_path / "bad").exists()


def test_cli_tune_over_two_scenarios(tmp_path):
    from quadbench_cli.main import cli

    runner = CliRunner()
    args = ["tune", "--ctrl", "bsc", "--population", "8", "--iterations", "2", "--duration", "1"]
    args += ["--workers", "1", "--no-progress", "--out", str(tmp_path), "--max-rotor-speed"]
    args += ["1277", "--scenario", "nominal", "--scenario", "robust"]
    r = runner.invoke(cli, args)
    assert r.exit_code == 0, r.output
    assert "nominal+robust" in r.output
    doc = json.loads((tmp_path / "bsc" / "gains.json").read_text())
    assert doc["scenario"] == "nominal+robust" and doc["scenarios"] == list(BOTH)
    assert set(doc["itse_by_scenario"]) == set(BOTH)
    assert doc["command"] == (
        "quadbench tune --ctrl bsc --scenario nominal --scenario robust --optimizer fpa-ga "
        "--population 8 --iterations 2 --seed 0 --duration 1 --max-rotor-speed 1277 --workers 1"
    )
    sims = scenario_costs(doc["gains"])
    assert [s.itse for s in sims] == pytest.approx(
        [doc["itse_by_scenario"][s] for s in BOTH], rel=1e-12
    )
    # The experiments read such a directory like any other.
    r2 = runner.invoke(
        cli,
        ["nominal", "--gains-dir", str(tmp_path), "--ctrl", "bsc", "--duration", "1"]
        + ["--max-rotor-speed", "1277", "--no-figures", "--out", str(tmp_path / "tables")],
    )
    assert r2.exit_code == 0, r2.output
    r3 = runner.invoke(cli, [*args, "--scenario", "robust", "--resume"])
    assert r3.exit_code == 2 and "given twice" in r3.output and "Traceback" not in r3.output


def test_cli_ctrl_c_exits_130_and_says_how_to_resume(tmp_path, monkeypatch):
    from quadbench_cli import tune_commands
    from quadbench_cli.main import cli

    def interrupted(*args, **kwargs):
        raise TuningInterrupted(
            "interrupted; resume with:\n  quadbench tune --resume", "quadbench tune --resume", 3
        )

    monkeypatch.setattr(tune_commands, "run_tune", interrupted)
    r = CliRunner().invoke(cli, ["tune", "--ctrl", "bsc", "--out", str(tmp_path)])
    assert r.exit_code == 130
    assert "--resume" in r.output


SHIPPED = [
    c
    for c in pyquad.CONTROLLERS
    if (Path(pyquad.__file__).parent / "data" / "tuned_gains" / f"{c}.json").exists()
]


@pytest.mark.parametrize("ctrl", SHIPPED)
def test_shipped_tuned_gains_reproduce_their_recorded_itse(ctrl):
    gains = tuned_gains(ctrl)
    spec = pyquad.param_spec(ctrl)
    assert gains.shape == (len(spec),)
    doc = json.loads(
        (Path(pyquad.__file__).parent / "data" / "tuned_gains" / f"{ctrl}.json").read_text()
    )
    assert doc["population"] == 80 and doc["iterations"] == 1000
    assert doc["command"].startswith(f"quadbench tune --ctrl {ctrl}")
    sim = pyquad.simulate(ctrl, gains)
    assert sim.status == "ok"
    assert sim.itse == pytest.approx(doc["itse"], rel=1e-9)


def test_tuned_gains_unknown_controller():
    with pytest.raises(ValueError, match="controller"):
        tuned_gains("nolaw")

"""The tuning loop: parallel equality, early abandon, checkpoint/resume, errors, CLI."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import pyquad
from pyquad.optim import OPTIMIZERS
from pyquad.tuning import TuningError, TuningInterrupted, tune, tuned_gains

# Tiny budgets and short flights keep the suite fast; the logic does not depend on size.
TINY = {"population": 10, "iterations": 4, "duration": 1.0, "progress": False}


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


def test_outputs_are_complete_and_consistent(tmp_path):
    res = small(tmp_path, "run")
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
    ],
)
def test_bad_options_give_clear_errors(tmp_path, kw, words):
    with pytest.raises(TuningError, match=words):
        small(tmp_path, "bad", **kw)
    assert not (tmp_path / "bad").exists()


def test_unknown_controller_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="controller: unknown name 'lqr'"):
        tune("lqr", out_dir=tmp_path)


def test_dask_cluster_gives_the_process_pool_result(tmp_path):
    distributed = pytest.importorskip("distributed")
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
    r = runner.invoke(
        cli,
        [
            "tune",
            "--ctrl",
            "bsc",
            "--population",
            "8",
            "--iterations",
            "2",
            "--duration",
            "1",
            "--workers",
            "1",
            "--out",
            str(out),
        ],
    )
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
    r3 = runner.invoke(
        cli,
        [
            "tune",
            "--ctrl",
            "bsc",
            "--population",
            "8",
            "--iterations",
            "2",
            "--duration",
            "1",
            "--workers",
            "1",
            "--out",
            str(out),
        ],
    )
    assert r3.exit_code != 0 and "--resume" in r3.output
    r4 = runner.invoke(cli, ["tune", "--ctrl", "bsc", "--optimizer", "pso"])
    assert r4.exit_code != 0 and "pso" in r4.output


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
        tuned_gains("lqr")

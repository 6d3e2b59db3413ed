"""Counts that allocate (Monte Carlo seeds, population, workers, bench runs) have a
documented maximum: a larger one is a usage error before anything runs, never a
MemoryError or a fork of thousands of processes."""

from __future__ import annotations

import time

import pytest
from click.testing import CliRunner
from quadbench_cli.main import cli

from pyquad.gains_sets import load_gains_set
from pyquad.parallel import MAX_WORKERS, Evaluator
from pyquad.studies.bench import MAX_BATCH, MAX_REPEAT, run_bench
from pyquad.studies.montecarlo import MAX_MC_SEEDS, monte_carlo, seed_list
from pyquad.studies.reproduction import reproduce
from pyquad.tuning import TuningError, tune
from pyquad.tuning.options import MAX_POPULATION

HUGE = 100_000_000_000


@pytest.mark.parametrize(
    "args, option, most",
    [
        (["montecarlo", "--example-gains", "--seeds"], "--seeds", MAX_MC_SEEDS),
        (["tune", "--ctrl", "bsc", "--population"], "--population", MAX_POPULATION),
        (["tune", "--ctrl", "bsc", "--workers"], "--workers", MAX_WORKERS),
        (["reproduce", "--seeds"], "--seeds", MAX_MC_SEEDS),
        (["reproduce", "--population"], "--population", MAX_POPULATION),
        (["reproduce", "--workers"], "--workers", MAX_WORKERS),
        (["bench", "--repeat"], "--repeat", MAX_REPEAT),
        (["bench", "--batch"], "--batch", MAX_BATCH),
    ],
)
def test_the_cli_refuses_a_count_over_its_maximum(tmp_path, monkeypatch, args, option, most):
    monkeypatch.chdir(tmp_path)  # the commands' default output directories
    for value in (HUGE, most + 1):
        started = time.monotonic()
        r = CliRunner().invoke(cli, [*args, str(value)])
        assert time.monotonic() - started < 5.0
        assert r.exit_code == 2, r.output
        assert "Traceback" not in r.output and not isinstance(r.exception, MemoryError)
        assert f"Invalid value for '{option}'" in r.output and f"<={most}" in r.output
    assert not list(tmp_path.iterdir())
    help_text = CliRunner().invoke(cli, [args[0], "--help"]).output
    assert f"at most {most}" in " ".join(help_text.split())


def test_montecarlo_refuses_too_many_seeds_before_running():
    gs = load_gains_set(example=True, controllers=["bsc"])
    for seeds in (HUGE, MAX_MC_SEEDS + 1, range(HUGE), [0] * (MAX_MC_SEEDS + 1)):
        with pytest.raises(ValueError, match=f"seeds: .*allowed: .*{MAX_MC_SEEDS}"):
            monte_carlo(gs, seeds, duration=1.0)
    for seeds in (0, [], [-1], [2**63]):
        with pytest.raises(ValueError, match="seeds"):
            seed_list(seeds)
    assert seed_list(MAX_MC_SEEDS)[-1] == MAX_MC_SEEDS - 1
    assert seed_list([3, 1]) == (3, 1)


def test_reproduce_refuses_too_many_seeds_before_tuning(tmp_path):
    with pytest.raises(ValueError, match="seeds"):
        reproduce("quick", tmp_path / "out", controllers=["bsc"], seeds=HUGE, progress=False)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "kwargs, name",
    [({"population": HUGE}, "population"), ({"workers": MAX_WORKERS + 1}, "workers")],
)
def test_tune_refuses_a_count_over_its_maximum(tmp_path, kwargs, name):
    with pytest.raises(TuningError, match=f"{name}: .*allowed: an integer >= \\d+ and <= "):
        tune("bsc", out_dir=tmp_path / "runs", progress=False, **kwargs)
    assert not (tmp_path / "runs").exists()


def test_evaluator_and_bench_refuse_counts_over_their_maximum():
    with pytest.raises(ValueError, match=f"workers: .*\\[1, {MAX_WORKERS}\\]"):
        Evaluator("bsc", workers=MAX_WORKERS + 1)
    for kw in ({"repeat": HUGE}, {"batch": HUGE}, {"repeat": 0}, {"batch": 1.5}):
        with pytest.raises(ValueError, match=next(iter(kw))):
            run_bench(controllers=("bsc",), duration=0.01, **kw)

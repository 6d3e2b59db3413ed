"""Smoke tests of `quadbench params`, `simulate` and `bench`."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner
from quadbench_cli.main import cli

import pyquad


@pytest.fixture
def run():
    runner = CliRunner()

    def invoke(*args):
        return runner.invoke(cli, list(args), catch_exceptions=False)

    return invoke


def test_params_lists_names_and_bounds(run):
    r = run("params", "--ctrl", "smc")
    assert r.exit_code == 0
    assert "30 parameters" in r.output and "theta.c2" in r.output
    r = run("params", "--ctrl", "pid", "--json")
    data = json.loads(r.output)
    assert len(data["parameters"]) == 24
    assert data["parameters"][0] == {"name": "x.Kp", "lower": -10.0, "upper": 100.0}


@pytest.mark.parametrize("ctrl", pyquad.CONTROLLERS)
def test_simulate_json_matches_the_library(run, ctrl):
    r = run("simulate", "--ctrl", ctrl, "--duration", "2", "--json")
    assert r.exit_code == 0, r.output
    out = json.loads(r.output)
    ref = pyquad.simulate(ctrl, pyquad.example_gains(ctrl), duration=2.0)
    assert out["itse"] == ref.itse
    assert out["status"] == "ok" and out["reason"] == "" and out["t_end"] == 2.0
    assert len(out["U_peak"]) == 4 and out["rotor_speed_peak"] > 0


def test_simulate_with_gains_file_robust_and_plot(run, tmp_path):
    gains = tmp_path / "bsc.json"
    pyquad.save_gains(gains, "bsc", pyquad.example_gains("bsc") * 0.9)
    plot = tmp_path / "run.png"
    r = run(
        "simulate",
        "--ctrl",
        "bsc",
        "--gains",
        str(gains),
        "--scenario",
        "robust",
        "--seed",
        "3",
        "--duration",
        "2",
        "--plot",
        str(plot),
    )
    assert r.exit_code == 0, r.output
    assert "ITSE" in r.output and "robust" in r.output
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    ref = pyquad.simulate("bsc", pyquad.example_gains("bsc") * 0.9, "robust", 2.0, seed=3)
    assert f"{ref.itse:.6g}" in r.output


def test_simulate_tuned_reproduces_the_shipped_itse(run):
    from importlib import resources

    doc = json.loads((resources.files("pyquad") / "data" / "tuned_gains" / "ismc.json").read_text())
    out = json.loads(run("simulate", "--ctrl", "ismc", "--tuned", "--json").output)
    assert out["gains_source"] == "tuned" and out["status"] == "ok"
    assert out["itse"] == pytest.approx(doc["itse"], rel=1e-9)
    r = CliRunner().invoke(cli, ["simulate", "--ctrl", "ismc", "--tuned", "--gains", "x.json"])
    assert r.exit_code == 2 and "not both" in r.output


def test_simulate_with_a_rotor_limit(run):
    out = json.loads(
        run(
            "simulate", "--ctrl", "bsc", "--duration", "2", "--max-rotor-speed", "900", "--json"
        ).output
    )
    ref = pyquad.simulate("bsc", pyquad.example_gains("bsc"), duration=2.0, max_rotor_speed=900)
    assert out["max_rotor_speed"] == 900.0 and out["itse"] == ref.itse
    assert out["rotor_speed_peak"] <= 900.0 * (1 + 1e-12)


def test_simulate_reports_divergence(run, tmp_path):
    spec = pyquad.param_spec("bsc")
    g = pyquad.example_gains("bsc")
    for i, n in enumerate(spec.names):
        if n.startswith(("phi.", "theta.")):
            g[i] = 10.0 if n.endswith(".N") else 100.0
    gains = tmp_path / "bad.json"
    pyquad.save_gains(gains, "bsc", g)
    out = json.loads(run("simulate", "--ctrl", "bsc", "--gains", str(gains), "--json").output)
    assert out["status"] == "diverged" and out["t_end"] < 20 and "pi/2" in out["reason"]


@pytest.mark.parametrize(
    "args, words",
    [
        (["--ctrl", "nolaw"], ["Invalid value for '--ctrl'", "pid"]),
        (["--ctrl", "bsc", "--scenario", "windy"], ["--scenario", "nominal"]),
        (["--ctrl", "bsc", "--gains", "missing.json"], ["--gains", "missing.json", "cannot read"]),
        (["--ctrl", "bsc", "--gains", "{broken}"], ["--gains", "not valid JSON"]),
        (["--ctrl", "pid", "--gains", "{bsc}"], ["--gains", "holds gains for bsc, not pid"]),
        (["--ctrl", "bsc", "--duration", "-1"], ["duration"]),
        (["--ctrl", "bsc", "--dt", "0.0007"], ["dt", "whole number"]),
        (["--ctrl", "bsc", "--seed", "-2"], ["--seed"]),
    ],
)
def test_simulate_bad_options_give_clear_errors(args, words, tmp_path):
    (tmp_path / "{broken}").write_text("{nope")
    pyquad.save_gains(tmp_path / "{bsc}", "bsc", pyquad.example_gains("bsc"))
    args = [str(tmp_path / a) if a.startswith(("{", "missing")) else a for a in args]
    r = CliRunner().invoke(cli, ["simulate", *args])
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output
    for w in words:
        assert w in r.output, (w, r.output)


def test_bench_prints_every_controller(run):
    r = run("bench", "--repeat", "1", "--batch", "2", "--json")
    rows = json.loads(r.output)
    assert [row["controller"] for row in rows] == list(pyquad.CONTROLLERS)
    assert all(row["ns_per_step"] > 0 and row["status"] == "ok" for row in rows)
    # The batched engine beside the scalar one for every law: by its lane code, or (mpc, which
    # has none: docs/model.md) stepping the law's scalar code lane by lane.
    lanes = set(pyquad._core.batched_controllers())
    for row in rows:
        assert row["batched_sims_per_s"] > 0 and row["speedup"] > 0, row
        assert row["batched_path"] == ("lanes" if row["controller"] in lanes else "by lane"), row
    assert {"cascade", "indi", "lqr"} <= lanes and "mpc" not in lanes
    assert {row["simd"] for row in rows} == {pyquad._core.simd_target()}
    r = run("bench", "--repeat", "1", "--ctrl", "mpc", "--ctrl", "bsc")
    assert "x*" in r.output and "lane by lane" in r.output, r.output


def test_bench_on_threads_flies_the_batched_engine_on_that_many_kernels(run):
    r = run("bench", "--repeat", "8", "--ctrl", "bsc", "--ctrl", "mpc", "--threads", "2")
    assert r.exit_code == 0 and "runs per second on 2 threads (batched)" in r.output, r.output
    r = run("bench", "--repeat", "8", "--ctrl", "bsc", "--threads", "2", "--json")
    (row,) = json.loads(r.output)
    assert row["threads"] == 2 and row["batched_sims_per_s"] > 0 and row["status"] == "ok"
    r = run("bench", "--repeat", "1", "--ctrl", "bsc", "--threads", "0")
    assert r.exit_code == 2 and "--threads" in r.output


def test_bench_python_law_has_no_batched_column(run):
    pd = Path(__file__).resolve().parents[2] / "examples" / "pd.py"
    r = run("bench", "--repeat", "1", "--ctrl", f"{pd}:PD", "--json")
    (row,) = json.loads(r.output)
    assert row["batched_sims_per_s"] is None and row["simd"] == "scalar"
    r = run("bench", "--repeat", "1", "--ctrl", "bsc", "--simd", "mmx")
    assert r.exit_code == 2 and "'mmx' is not one of 'auto'" in r.output


def test_a_closed_pipe_ends_the_command_quietly():
    import subprocess
    import sys

    code = (
        "import sys; from quadbench_cli.main import cli; sys.argv = ['quadbench', 'scenarios'];"
        " cli()"
    )
    proc = subprocess.Popen(
        [sys.executable, "-P", "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    proc.stdout.close()  # the reader is gone before the command writes
    err = proc.stderr.read().decode()
    proc.stderr.close()
    assert proc.wait() == 141, err
    assert err == ""

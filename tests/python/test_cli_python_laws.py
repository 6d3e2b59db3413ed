"""Python laws through the command line: simulate, tune (workers resolving the law by
its key) and resume, and a law that raises mid-tune stopping cleanly with its checkpoint."""

from __future__ import annotations

import json
from pathlib import Path

from click.testing import CliRunner
from quadbench_cli.main import cli

ROOT = Path(__file__).parents[2]
PD = f"{ROOT / 'examples' / 'pd.py'}:PD"
LAWS = Path(__file__).with_name("python_laws.py")


def run(args):
    return CliRunner().invoke(cli, args, catch_exceptions=False)


def test_simulate_a_python_law_from_its_file():
    r = run(["simulate", "--ctrl", PD, "--duration", "2", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.output)
    assert doc["controller"] == "pd" and doc["controller_key"].endswith("pd.py:PD")
    assert doc["status"] == "ok" and doc["itse"] > 0


def test_tune_a_python_law_on_two_workers_and_resume_it(tmp_path):
    def args(iterations):
        return ["tune", "--ctrl", PD, "--population", "8", "--iterations", str(iterations)] + [
            "--duration",
            "2",
        ]

    full = run([*args(2), "--workers", "2", "--out", str(tmp_path / "a")])
    assert full.exit_code == 0, full.output
    doc = json.loads((tmp_path / "a" / "pd" / "gains.json").read_text())
    assert doc["controller"] == "pd" and len(doc["gains"]) == 12
    # The same run in two halves, resumed: identical gains and ITSE, whatever the workers.
    half = run([*args(1), "--workers", "1", "--out", str(tmp_path / "b")])
    assert half.exit_code == 0, half.output
    rest = run([*args(2), "--workers", "2", "--out", str(tmp_path / "b"), "--resume"])
    assert rest.exit_code == 0, rest.output
    again = json.loads((tmp_path / "b" / "pd" / "gains.json").read_text())
    assert (again["gains"], again["itse"]) == (doc["gains"], doc["itse"])


def test_a_law_that_raises_mid_tune_is_reported_and_keeps_its_checkpoint(tmp_path):
    key = f"{LAWS}:FailsForStiffGains"
    out = tmp_path / "runs"
    r = CliRunner().invoke(
        cli,
        ["tune", "--ctrl", key, "--population", "12", "--iterations", "3", "--duration", "0.5"]
        + ["--workers", "1", "--out", str(out)],
    )
    assert r.exit_code == 1, r.output
    assert "fails_stiff" in r.output and "the stiff branch is broken" in r.output
    assert "Traceback" not in r.output
    assert (out / "fails_stiff" / "checkpoint.json").is_file()


def test_simulate_a_python_law_with_its_tuned_gains_file(tmp_path):
    r = run(
        ["tune", "--ctrl", PD, "--population", "6", "--iterations", "1", "--duration", "1"]
        + ["--workers", "1", "--out", str(tmp_path)]
    )
    assert r.exit_code == 0, r.output
    gains = tmp_path / "pd" / "gains.json"
    r = run(["simulate", "--ctrl", PD, "--gains", str(gains), "--duration", "1", "--json"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.output)["controller"] == "pd"
    r = run(["simulate", "--ctrl", "bsc", "--gains", str(gains), "--duration", "1"])
    assert r.exit_code == 2 and "pd" in r.output

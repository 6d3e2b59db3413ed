"""quadbench pareto from the command line: a front and the overlay with its table, the
same front on a real Dask cluster, and bad options refused with status 2."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from quadbench_cli.main import cli
from test_pareto import small

import pyquad

SMALL = ["--population", "6", "--generations", "1", "--duration", "1", "--no-progress"]


def run(*args):
    return CliRunner().invoke(cli, ["pareto", *args])


def test_one_front_and_the_overlay_from_the_command_line(tmp_path):
    r = run("--ctrl", "bsc", *SMALL, "--workers", "1", "--out", str(tmp_path))
    assert r.exit_code == 0, r.output
    assert "knee ITSE" in r.output
    d = tmp_path / "nominal" / "bsc"
    assert pyquad.load_gains(d / "knee.json")[0] == "bsc"
    again = run("--ctrl", "bsc", *SMALL, "--workers", "1", "--out", str(tmp_path))
    assert again.exit_code == 1 and "--resume" in again.output  # never overwritten
    r = run(
        "--ctrl",
        "BSC",
        "--ctrl",
        "pid",
        *SMALL,
        "--workers",
        "1",
        "--out",
        str(tmp_path),
        "--resume",
    )
    assert r.exit_code == 0, r.output
    assert "| BSC" in r.output and "| PID" in r.output and "unlimited" in r.output
    table = json.loads((tmp_path / "nominal" / "fronts_budgets.json").read_text())
    assert table["budgets"] == [1.5, 2.0, 3.0, 4.0, "inf"]
    assert set(table["best_itse"]) == {"bsc", "pid"}


@pytest.mark.parametrize(
    "args,words",
    [
        (["--effort", "thrust"], "'thrust' is not one of 'peak_tw'"),
        (["--budgets", "1.5,abc"], "budgets: 'abc' is not allowed; allowed: comma-separated"),
        (["--budgets", "0"], "budgets: '0' is not allowed"),
        (["--ctrl", "nolaw"], "nolaw"),
        (["--population", "3"], "3 is not in the range"),
        (["--start", "best"], "'best' is not one of 'tuned', 'uniform'"),
    ],
)
def test_bad_options_exit_2_with_a_clear_message(tmp_path, args, words):
    base = ["--ctrl", "bsc"] if "--ctrl" not in args else []
    r = run(*base, *SMALL, *args, "--out", str(tmp_path))
    assert r.exit_code == 2, r.output
    assert words in r.output and "Traceback" not in r.output
    assert not (tmp_path / "nominal").exists()


def test_a_front_on_a_dask_cluster_equals_the_local_one(tmp_path):
    from test_dask_cluster import dask_cluster

    local = small(tmp_path, "local", generations=1, workers=1)
    with dask_cluster(tmp_path) as cluster:
        remote = small(tmp_path, "dask", generations=1, workers=2, dask_address=cluster.address)
    assert np.array_equal(local.gains, remote.gains) and np.array_equal(local.itse, remote.itse)
    assert np.array_equal(local.effort, remote.effort) and local.knee == remote.knee

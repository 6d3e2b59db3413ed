"""The optimizer study's database: a study killed mid-way completes on a rerun with no run
lost or repeated and the same report as an uninterrupted one; an interrupted run resumes from
its checkpoint; another definition is refused (naming what differs) while more seeds extend
it; a corrupted database is a clear error; the CLI runs, reports and exports; Dask runs whole
runs on a real scheduler and workers."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner
from quadbench_cli.main import cli

from pyquad.studies.optstudy import StudyDB, StudyError, run_study, scratch_dir, study_report
from pyquad.tuning import tune

TINY = dict(budget=60, population=10, duration=4.0)  # 6 generations of 10 trials, 4 s
CLI_TINY = ["--budget", "60", "--population", "10", "--duration", "4"]
OPTS = "fpa-ga,cma,de"


def _tables(out: Path) -> dict[str, str]:
    names = ["summary.md", "summary.csv", "pairwise.md", "pairwise.csv", "summary.tex"]
    d = {n: (out / n).read_text() for n in names}
    doc = json.loads((out / "study.json").read_text())
    doc.pop("provenance")
    d["study.json"] = json.dumps(doc, sort_keys=True)
    return d


def _runs(db: Path) -> list[tuple]:
    with StudyDB.read(db) as s:
        return [
            (r.key, r.best_cost, r.best_gains, r.evaluations, r.history, r.restarts)
            for r in s.runs()
        ]


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> tuple[Path, dict[str, str]]:
    """An uninterrupted study of 3 optimizers x 3 seeds, serial, and its report's tables."""
    d = tmp_path_factory.mktemp("reference")
    counts = run_study(d / "s.sqlite", ["bsc"], OPTS, 3, workers=1, progress=False, **TINY)
    assert counts == {"planned": 9, "done_before": 0, "ran": 9}
    study_report(d / "s.sqlite", d / "report", figures=False)
    return d / "s.sqlite", _tables(d / "report")


def _finished(db: Path) -> int:
    if not db.exists():
        return 0
    try:
        with sqlite3.connect(db, timeout=1) as c:
            return c.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
    except sqlite3.Error:
        return 0


def test_killed_study_completes_with_the_uninterrupted_report(tmp_path, reference):
    ref_db, ref_tables = reference
    db = tmp_path / "s.sqlite"
    args = ["--ctrl", "bsc", "--optimizers", OPTS, "--seeds", "3", *CLI_TINY, "--db", str(db)]
    cmd = [sys.executable, "-m", "quadbench_cli.main", "study", *args, "--workers", "2"]
    with open(tmp_path / "log", "wb") as log:
        proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=log, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 120
    while _finished(db) < 3:  # poll the database, not the clock
        assert proc.poll() is None, (tmp_path / "log").read_text()
        assert time.monotonic() < deadline, "the study recorded no 3 runs in 120 s"
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    killed_at = _finished(db)
    assert 3 <= killed_at < 9, "the kill came too late to interrupt the study"
    result = CliRunner().invoke(cli, ["study", *args, "--workers", "1", "--no-progress"])
    assert result.exit_code == 0, result.output
    assert f"9 runs planned, {killed_at} already done" in result.output
    assert _runs(db) == _runs(ref_db)  # nothing lost, nothing twice, every run the same
    assert not scratch_dir(db).exists()  # every run folder removed once recorded
    rep = tmp_path / "rep"
    result = CliRunner().invoke(cli, ["study", "report", "--db", str(db), "--out", str(rep)])
    assert result.exit_code == 0, result.output
    assert (rep / "convergence_bsc.png").stat().st_size > 0
    study_report(db, tmp_path / "report", figures=False)
    assert _tables(tmp_path / "report") == ref_tables


def test_an_interrupted_run_resumes_from_its_checkpoint(tmp_path, reference):
    ref_db, _ = reference
    db = tmp_path / "s.sqlite"
    # Seed 1 of fpa-ga stopped after 2 of its 5 iterations: its checkpoint in the scratch
    # folder, where the study keeps it (tune may continue with more iterations).
    out = scratch_dir(db) / "bsc-fpa-ga-seed1"
    tune("bsc", population=10, iterations=2, seed=1, workers=1, out_dir=out, progress=False,
         duration=4.0)  # fmt: skip
    assert (out / "bsc" / "checkpoint.json").exists()
    run_study(db, ["bsc"], "fpa-ga", [1], workers=1, progress=False, **TINY)
    (got,) = _runs(db)
    want = [r for r in _runs(ref_db) if r[0] == ("bsc", "fpa-ga", 1)]
    assert [got] == want


def test_another_definition_is_refused_and_more_seeds_extend(tmp_path):
    db = tmp_path / "s.sqlite"
    run_study(db, ["bsc"], "random", 1, workers=1, progress=False, **TINY)
    with pytest.raises(StudyError, match="budget: the database has 60, this study 70"):
        run_study(db, ["bsc"], "random", 1, progress=False, **{**TINY, "budget": 70})
    with pytest.raises(StudyError, match="max_rotor_speed"):
        run_study(db, ["bsc"], "random", 1, max_rotor_speed=1277, progress=False, **TINY)
    assert len(_runs(db)) == 1  # nothing was added by the refused studies
    counts = run_study(db, ["bsc", "pid"], "random,fpa", 2, workers=1, progress=False, **TINY)
    assert counts == {"planned": 8, "done_before": 1, "ran": 7}
    assert len(_runs(db)) == 8
    res = CliRunner().invoke(
        cli, ["study", "--ctrl", "bsc", "--optimizers", "random", "--seeds", "1", "--db", str(db)]
    )  # the default budget, population and duration
    assert res.exit_code == 1 and "holds another study definition" in res.output
    assert "budget" in res.output


def test_corrupted_databases_are_clear_errors(tmp_path, reference):
    ref_db, _ = reference
    garbage = tmp_path / "garbage.sqlite"
    garbage.write_bytes(os.urandom(4096))
    other = tmp_path / "other.sqlite"
    with sqlite3.connect(other) as c:
        c.execute("CREATE TABLE t (x)")
    # Every page past the first (the tables' b-trees; page 1 holds the schema) gets an
    # invalid page type, so every read of a table meets a malformed page. (Random bytes
    # in the middle of the file, as this once wrote, can land on a free page or a page's
    # unused space, which nothing reads: then there is nothing to detect.)
    broken = tmp_path / "broken.sqlite"
    data = bytearray(ref_db.read_bytes())
    page = int.from_bytes(data[16:18], "big")  # the header's page size (1 means 65536)
    page = 65536 if page == 1 else page
    assert len(data) >= 3 * page, "the reference database has its tables past page 1"
    for start in range(page, len(data), page):
        data[start] = 0xFF
    broken.write_bytes(bytes(data))
    truncated = tmp_path / "truncated.sqlite"
    truncated.write_bytes(ref_db.read_bytes()[:1000])
    before = other.read_bytes()
    with pytest.raises(StudyError, match="not a quadbench study database"):
        run_study(other, ["bsc"], "random", 1, progress=False, **TINY)
    assert other.read_bytes() == before  # a foreign database is left as it was
    for path, words in (
        (garbage, "unreadable study database"),
        (other, "not a quadbench study database"),
        (broken, "study database"),
        (truncated, "study database"),
    ):
        with pytest.raises(StudyError, match=words):
            study_report(path, tmp_path / "rep", figures=False)
        res = CliRunner().invoke(cli, ["study", "report", "--db", str(path), "--out", "r"])
        assert res.exit_code == 1, res.output
        assert str(path) in res.output and "Traceback" not in res.output
    res = CliRunner().invoke(cli, ["study", "report", "--db", str(tmp_path / "none.sqlite")])
    assert res.exit_code == 1 and "no study database" in res.output


def test_the_database_is_in_wal_mode_with_the_documented_tables(reference):
    ref_db, _ = reference
    with sqlite3.connect(ref_db) as c:
        assert c.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        tables = {r[0] for r in c.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        assert tables == {"meta", "study", "controllers", "runs", "history"}
        assert dict(c.execute("SELECT key, value FROM meta"))["schema"] == "2"
        # every run's history: one row per generation, 10 trials each, budget 60
        rows = c.execute(
            "SELECT COUNT(*), MAX(evaluations) FROM history GROUP BY controller, optimizer, seed"
        ).fetchall()
        assert set(rows) == {(6, 60)}


def test_bad_options_are_usage_errors(tmp_path):
    db = str(tmp_path / "s.sqlite")
    for extra, words in (
        (["--optimizers", "fpa-ga,bogus"], "unknown name 'bogus'"),
        (["--optimizers", "cma,cma"], "given twice"),
        (["--budget", "65"], "not a multiple of the population"),
        (["--budget", "10"], "budget"),
    ):
        res = CliRunner().invoke(
            cli, ["study", "--ctrl", "bsc", "--population", "10", "--db", db, *extra]
        )
        assert res.exit_code == 2, res.output
        assert words in res.output
    res = CliRunner().invoke(cli, ["study", "--db", db])
    assert res.exit_code == 2 and "--ctrl" in res.output
    assert not Path(db).exists()


def test_export_writes_gains_files_simulate_reads(tmp_path, reference):
    ref_db, _ = reference
    res = CliRunner().invoke(cli, ["study", "export", "--db", str(ref_db), "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    path = tmp_path / "cma-seed2" / "bsc" / "gains.json"
    doc = json.loads(path.read_text())
    (want,) = [r for r in _runs(ref_db) if r[0] == ("bsc", "cma", 2)]
    assert doc["itse"] == want[1]
    res = CliRunner().invoke(cli, ["simulate", "--ctrl", "bsc", "--gains", str(path)])
    assert res.exit_code == 0, res.output


def test_dask_runs_whole_runs_on_a_real_cluster(tmp_path, reference):
    from test_dask_cluster import dask_cluster

    ref_db, _ = reference
    db = tmp_path / "s.sqlite"
    with dask_cluster(tmp_path) as cluster:
        run_study(
            db, ["bsc"], "fpa-ga,de", [0], dask_address=cluster.address, progress=False, **TINY
        )
    want = [r for r in _runs(ref_db) if r[0][2] == 0 and r[0][1] in ("fpa-ga", "de")]
    assert sorted(_runs(db)) == sorted(want)


def test_ctrl_c_on_a_study_leaves_no_leaked_semaphore_warning(tmp_path):
    """Ctrl-C kills the study's workers mid-run; a multiprocessing lock one of them made
    (tqdm's default) used to be reported at exit as a leaked semaphore."""
    db = tmp_path / "s.sqlite"
    cmd = [sys.executable, "-m", "quadbench_cli.main", "study", "--ctrl", "bsc", "--optimizers",
           "fpa-ga,ga", "--seeds", "4", "--budget", "40000", "--population", "40", "--db",
           str(db), "--no-progress"]  # fmt: skip
    proc = subprocess.Popen(
        cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    time.sleep(4.0)  # the workers are in their first runs (each takes about 10 s)
    assert proc.poll() is None
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 130, out
    assert "interrupted" in out and "leaked" not in out, out

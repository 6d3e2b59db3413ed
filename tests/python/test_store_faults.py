"""Fault injection, second round: every store the project writes and later reuses (the
optimizer-study database, the Pareto and map checkpoints, a readings folder's reading.json
and tuned gains.json) edited field by field - plainly and re-signed with a recomputed
digest -, bit-flipped, cut, given wrong types, NaN and unknown names; and two writers on one
store, as real processes. Each case must be a clean refusal (one or two lines naming the
file, status 1) or a result identical to the untouched store's; a re-signed edit of a value
no check can verify without flying the runs again is counted apart ("different ...
(re-signed unverifiable field)") and allowed only for the fields listed here. The default
run takes a sample of each generated class; ``-m slow`` takes them all."""

from __future__ import annotations

import json
import math
import random
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner
from conftest import record_fault
from quadbench_cli.main import cli
from test_fault_injection import flipped, outcome_of, plausible, wrong_type

from pyquad.locks import StoreBusy, exclusive
from pyquad.studies.optstudy import StudyError, run_study
from pyquad.studies.optstudy.rows import RUN_COLUMNS, row_digest

STUDY = dict(budget=20, population=10, duration=1.0, workers=1, progress=False)
STUDY_ARGS = ["--ctrl", "bsc", "--optimizers", "fpa-ga,random", "--seeds", "2"]
STUDY_ARGS += ["--budget", "20", "--population", "10", "--duration", "1", "--workers", "1"]
NOFIG = "--no-figures"


def _slow(request) -> bool:
    """Whether ``-m`` selects the slow tests (then every generated case runs)."""
    expr = request.config.getoption("markexpr") or ""
    return "slow" in expr and "not slow" not in expr


def sample(cases: list, n: int, seed: str) -> list:
    """``n`` of ``cases`` (all if n is None or there are fewer), the same on every run."""
    if n is None or len(cases) <= n:
        return cases
    return random.Random(seed).sample(cases, n)


# --------------------------------------------------------------------------- study database


def _tables(out: Path) -> dict[str, str]:
    names = ["summary.md", "summary.csv", "pairwise.md", "pairwise.csv", "study.json"]
    d = {n: (out / n).read_text() for n in names}
    doc = json.loads(d.pop("study.json"))
    doc.pop("provenance")
    d["study.json"] = json.dumps(doc, sort_keys=True)
    return d


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> dict[str, Any]:
    root = tmp_path_factory.mktemp("study")
    db = root / "s.sqlite"
    run_study(db, ["bsc"], "fpa-ga,random", 2, **STUDY)
    r = CliRunner().invoke(
        cli, ["study", "report", "--db", str(db), "--out", str(root / "rep"), NOFIG]
    )
    assert r.exit_code == 0, r.output
    with sqlite3.connect(db) as c:
        c.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    return {"db": db.read_bytes(), "tables": _tables(root / "rep")}


def _connect(path: Path) -> sqlite3.Connection:
    c = sqlite3.connect(path)
    c.execute("PRAGMA foreign_keys=OFF")
    return c


def _resign(c: sqlite3.Connection) -> None:
    """Recompute every run's digest and the definition's, as a forger would."""
    cols = ", ".join(RUN_COLUMNS)
    hist: dict[tuple, list] = {}
    for k0, k1, k2, *h in c.execute(
        "SELECT controller, optimizer, seed, generation, evaluations, best, median "
        "FROM history ORDER BY controller, optimizer, seed, generation"
    ):
        hist.setdefault((k0, k1, k2), []).append(tuple(h))
    for row in c.execute(f"SELECT rowid, {cols} FROM runs").fetchall():
        stored = tuple(row[1:])
        c.execute(
            "UPDATE runs SET digest = ? WHERE rowid = ?",
            (row_digest(stored, hist.get(stored[:3], [])), row[0]),
        )
    d = {k: json.loads(v) for k, v in c.execute("SELECT setting, value FROM study")}
    from pyquad.digests import value_digest

    c.execute("UPDATE meta SET value = ? WHERE key = 'definition_digest'", (value_digest(d),))


def study_outcome(study: dict, path: Path, edit, resign: bool) -> str:
    """The database with ``edit(connection)`` applied (and re-signed), then `study report`
    and a rerun of the study: "clean error" (both refuse, naming the file), "identical
    report", or "different report"."""
    path.unlink(missing_ok=True)
    path.write_bytes(study["db"])
    c = _connect(path)
    try:
        with c:
            edit(c)
            if resign:
                _resign(c)
    except sqlite3.IntegrityError:
        return "clean error"  # SQLite's own constraints refuse the edit (NOT NULL, key)
    finally:
        c.close()
    out = path.parent / "rep"
    shutil.rmtree(out, ignore_errors=True)
    r = CliRunner().invoke(cli, ["study", "report", "--db", str(path), "--out", str(out), NOFIG])
    try:
        run_study(path, ["bsc"], "fpa-ga,random", 2, **STUDY)
        writer = None
    except StudyError as exc:
        writer = str(exc)
    if r.exit_code == 0:
        # the writer accepts what the report accepts, but for a definition other than its own
        assert writer is None or "holds another study definition" in writer, writer
        same = _tables(out) == study["tables"]
        return "identical report" if same else "different report"
    outcome_of(r)
    assert r.exit_code == 1 and str(path) in r.output, r.output
    assert writer is not None and str(path) in writer
    return "clean error"


def _set(table: str, column: str, value: Any, where: str = "rowid = 1"):
    def edit(c: sqlite3.Connection) -> None:
        c.execute(f"UPDATE {table} SET {column} = ? WHERE {where}", (value,))

    return edit


def _sql(statement: str):
    return lambda c: c.execute(statement)


def study_cases(study: dict, tmp: Path) -> list[tuple[str, Any]]:
    """Every column of a run edited (plausible, wrong type, NaN, infinite, unknown name,
    NULL-like text), every history column, every definition setting and bound, rows and
    history deleted, added and orphaned."""
    tmp.mkdir(parents=True, exist_ok=True)
    probe = tmp / "probe.sqlite"
    probe.write_bytes(study["db"])
    with sqlite3.connect(probe) as c:
        run = c.execute(f"SELECT {', '.join(RUN_COLUMNS)} FROM runs WHERE rowid = 1").fetchone()
        hist = c.execute("SELECT generation, evaluations, best, median FROM history").fetchone()
        setting = dict(c.execute("SELECT setting, value FROM study"))
    cases: list[tuple[str, Any]] = []
    for col, value in zip(RUN_COLUMNS, run):
        for kind, new in (("plausible", plausible(value)), ("wrong type", wrong_type(value))):
            cases.append((f"runs.{col} {kind}", _set("runs", col, new)))
        if isinstance(value, float):
            for kind, new in (("NaN", math.nan), ("inf", math.inf), ("negative", -1.0)):
                cases.append((f"runs.{col} {kind}", _set("runs", col, new)))
        if isinstance(value, int):
            cases.append((f"runs.{col} negative", _set("runs", col, -1)))
    cases.append(("runs.optimizer unknown", _set("runs", "optimizer", "pso")))
    cases.append(("runs.controller unknown", _set("runs", "controller", "lqr")))
    gains = json.loads(run[4])
    for kind, g in (
        ("a gain missing", gains[:-1]),
        ("a gain too many", [*gains, 1.0]),
        ("a gain as text", ["1.0", *gains[1:]]),
        ("a gain a boolean", [True, *gains[1:]]),
        ("a gain out of bounds", [1e9, *gains[1:]]),
        ("not a list", {"x": 1}),
    ):
        cases.append((f"runs.best_gains {kind}", _set("runs", "best_gains", json.dumps(g))))
    for col, value in zip(("generation", "evaluations", "best", "median"), hist):
        for kind, new in (("plausible", plausible(value)), ("wrong type", wrong_type(value))):
            cases.append((f"history.{col} {kind}", _set("history", col, new)))
        if isinstance(value, float):
            cases.append((f"history.{col} NaN", _set("history", col, math.nan)))
    cases += [
        ("history row deleted", _sql("DELETE FROM history WHERE rowid = 1")),
        ("history row added", _sql("INSERT INTO history SELECT controller, optimizer, seed, "
                                   "generation + 100, evaluations + 100, best, median "
                                   "FROM history WHERE rowid = 1")),
        ("all history of a run deleted", _sql(
            "DELETE FROM history WHERE (controller, optimizer, seed) IN "
            "(SELECT controller, optimizer, seed FROM runs WHERE rowid = 1)")),
        ("run deleted, history kept", _sql("DELETE FROM runs WHERE rowid = 1")),
        ("digest deleted", _set("runs", "digest", "")),
        ("definition digest deleted", _sql("DELETE FROM meta WHERE key = 'definition_digest'")),
        ("bounds edited", _set("controllers", "lower", "[0.0]")),
        ("bounds not JSON", _set("controllers", "upper", "[")),
        ("schema edited", _set("meta", "value", "3", "key = 'schema'")),
    ]  # fmt: skip
    for name, value in setting.items():
        v = json.loads(value)
        for kind, new in (("plausible", plausible(v)), ("wrong type", wrong_type(v))):
            cases.append(
                (
                    f"study.{name} {kind}",
                    _set("study", "value", json.dumps(new), f"setting = '{name}'"),
                )
            )
    cases.append(("study setting added", _sql("INSERT INTO study VALUES ('extra', '1')")))
    return cases


# Re-signed edits a check cannot tell from another valid study without flying its runs again:
# a run's bookkeeping (its wall time, end time, version, restarts, divergence counts, the
# optimizer's settings), its gains within the bounds, its seed (another valid key), and
# definition settings that stay in range.
STUDY_UNVERIFIABLE = tuple(
    f"{name} {kind}"
    for name, kind in (
        ("runs.wall_time", "plausible"), ("runs.finished", "plausible"),
        ("runs.package_version", "plausible"), ("runs.package_version", "wrong type"),
        ("runs.settings", "plausible"), ("runs.restarts", "plausible"),
        ("runs.diverged", "plausible"), ("runs.abandoned", "plausible"),
        ("runs.best_gains", "plausible"), ("runs.seed", "plausible"),
        ("study.budget", "plausible"), ("study.scenario", "plausible"),
        ("study.duration", "plausible"), ("study.dt", "plausible"),
        ("study.max_rotor_speed", "plausible"), ("study.incpopsize", "plausible"),
        ("study.evaluation", "plausible"), ("study.engine", "plausible"),
    )
)  # fmt: skip


def _tally(outcome: str) -> str:
    """The tally's names: an identical result counts as an identical resume."""
    if outcome.startswith("identical"):
        return "identical resume"
    if outcome.startswith("different"):
        return "different resume (re-signed unverifiable field)"
    return outcome


def _study_sweep(study, tmp_path, n):
    cases = sample(study_cases(study, tmp_path), n, "study")
    assert n is not None or len(cases) > 80
    for name, edit in cases:
        outcome = study_outcome(study, tmp_path / "s.sqlite", edit, resign=False)
        # an edit SQLite turns back into the same value ("0.5" in a REAL column) changes nothing
        assert outcome in ("clean error", "identical report"), name
        record_fault("study database row edited", _tally(outcome))
        outcome = study_outcome(study, tmp_path / "s.sqlite", edit, resign=True)
        if outcome == "different report":
            assert name in STUDY_UNVERIFIABLE, name
        record_fault("study database row edited and re-signed", _tally(outcome))


def test_study_database_edits_are_refused_with_their_key(study, tmp_path):
    _study_sweep(study, tmp_path, 40)


@pytest.mark.slow
def test_every_study_database_edit_is_refused(study, tmp_path, request):
    if not _slow(request):
        pytest.skip("the whole sweep runs with -m slow")
    _study_sweep(study, tmp_path, None)


def test_an_edited_cost_is_refused_naming_the_run(study, tmp_path):
    db = tmp_path / "s.sqlite"
    outcome = study_outcome(study, db, _set("runs", "best_cost", 1e-9), resign=False)
    assert outcome == "clean error"
    r = CliRunner().invoke(cli, ["study", "export", "--db", str(db), "--out", str(tmp_path / "g")])
    assert r.exit_code == 1 and "('bsc', 'fpa-ga', 0)" in r.output and "digest" in r.output
    assert not (tmp_path / "g").exists()
    # re-signed, the cost no longer matches the run's own history
    outcome = study_outcome(study, db, _set("runs", "best_cost", 1e-9), resign=True)
    r = CliRunner().invoke(
        cli, ["study", "report", "--db", str(db), "--out", str(tmp_path / "r"), NOFIG]
    )
    assert outcome == "clean error" and "best_cost" in r.output
    record_fault("study database row edited and re-signed", outcome)


def _study_flips(study: dict, tmp_path: Path, n: int) -> None:
    data = study["db"]
    for bit in random.Random("study-flips").sample(range(len(data) * 8), n):
        path = tmp_path / "s.sqlite"
        path.unlink(missing_ok=True)
        path.write_bytes(flipped(data, bit))
        out = tmp_path / "rep"
        shutil.rmtree(out, ignore_errors=True)
        r = CliRunner().invoke(
            cli, ["study", "report", "--db", str(path), "--out", str(out), NOFIG]
        )
        if r.exit_code == 0:
            assert _tables(out) == study["tables"], bit
            record_fault("study database bit flip", "identical resume")  # an unused byte
        else:
            outcome_of(r)
            assert r.exit_code == 1, r.output
            record_fault("study database bit flip", "clean error")


def test_study_database_bit_flips(study, tmp_path):
    _study_flips(study, tmp_path, 40)


@pytest.mark.slow
def test_many_study_database_bit_flips(study, tmp_path, request):
    if not _slow(request):
        pytest.skip("runs with -m slow")
    _study_flips(study, tmp_path, 600)


def test_a_schema_1_database_is_refused_until_migrated(study, tmp_path):
    db = tmp_path / "old.sqlite"
    db.write_bytes(study["db"])
    with sqlite3.connect(db) as c:
        c.execute("ALTER TABLE runs DROP COLUMN digest")
        c.execute("UPDATE meta SET value = '1' WHERE key = 'schema'")
        c.execute("DELETE FROM meta WHERE key = 'definition_digest'")
    out = tmp_path / "rep"
    r = CliRunner().invoke(cli, ["study", "report", "--db", str(db), "--out", str(out), NOFIG])
    assert r.exit_code == 1 and "study migrate" in r.output, r.output
    record_fault("study database of schema 1", "clean error")
    with sqlite3.connect(db) as c:  # a schema-1 file with a bad row is not signed
        c.execute("UPDATE runs SET optimizer = 'pso' WHERE rowid = 1")
    r = CliRunner().invoke(cli, ["study", "migrate", "--db", str(db)])
    assert r.exit_code == 1 and "'pso'" in r.output, r.output
    record_fault("study database of schema 1", "clean error")
    with sqlite3.connect(db) as c:
        c.execute("UPDATE runs SET optimizer = 'fpa-ga' WHERE rowid = 1")
    r = CliRunner().invoke(cli, ["study", "migrate", "--db", str(db)])
    assert r.exit_code == 0 and "4 runs checked and signed" in r.output, r.output
    r = CliRunner().invoke(cli, ["study", "report", "--db", str(db), "--out", str(out), NOFIG])
    assert r.exit_code == 0 and _tables(out) == study["tables"]


# --------------------------------------------------------------------------- two writers

QB = [sys.executable, "-m", "quadbench_cli.main"]


def _wait_locked(path: Path, proc: subprocess.Popen, log: Path, timeout: float = 120) -> None:
    """Until ``proc`` holds ``path``'s writer lock (probed by taking it here)."""
    deadline = time.monotonic() + timeout
    while True:
        assert proc.poll() is None, log.read_text()
        assert time.monotonic() < deadline, "the first writer never took its lock"
        if path.exists():
            try:
                with exclusive(path, "probe"):
                    pass
            except StoreBusy:
                return
        time.sleep(0.05)


def _second_writer(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    t0 = time.monotonic()
    r = subprocess.run([*QB, *args], cwd=cwd, capture_output=True, text=True, timeout=120)
    r.elapsed = time.monotonic() - t0  # type: ignore[attr-defined]
    return r


def _refused(r: subprocess.CompletedProcess, kind: str) -> None:
    assert r.returncode == 1, (r.returncode, r.stdout, r.stderr)
    assert "being written by another quadbench process" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and "leaked" not in r.stderr, r.stderr
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert len(lines) <= 2, r.stderr
    record_fault(f"two writers ({kind})", "clean error")


def _kill(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    if proc.stdout is not None:
        proc.stdout.close()


def test_two_studies_on_one_database(tmp_path):
    db = tmp_path / "s.sqlite"
    args = ["study", "--ctrl", "bsc", "--optimizers", "fpa-ga", "--seeds", "50"]
    args += ["--budget", "2000", "--population", "20", "--workers", "1", "--no-progress"]
    args += ["--db", str(db)]
    log = tmp_path / "first.log"
    with open(log, "wb") as fh:
        first = subprocess.Popen([*QB, *args], cwd=tmp_path, stdout=fh, stderr=subprocess.STDOUT)
    try:
        _wait_locked(db, first, log)
        r = _second_writer(args, tmp_path)
        assert first.poll() is None, "the first study ended before the second was refused"
        _refused(r, "study database")
    finally:
        _kill(first)
    with exclusive(db, "probe"):  # a killed writer leaves the database unlocked
        pass
    assert "leaked" not in log.read_text()


def test_two_tunings_into_one_folder(tmp_path):
    out = tmp_path / "o"
    args = ["tune", "--ctrl", "bsc", "--population", "20", "--iterations", "5000"]
    args += ["--workers", "1", "--no-progress", "--out", str(out)]
    log = tmp_path / "first.log"
    with open(log, "wb") as fh:
        first = subprocess.Popen([*QB, *args], cwd=tmp_path, stdout=fh, stderr=subprocess.STDOUT)
    try:
        _wait_locked(out / "bsc", first, log)
        deadline = time.monotonic() + 60  # a checkpoint to resume from
        while not (out / "bsc" / "checkpoint.json").exists():
            assert time.monotonic() < deadline and first.poll() is None, log.read_text()
            time.sleep(0.05)
        _refused(_second_writer([*args, "--resume"], tmp_path), "tuning folder")
    finally:
        _kill(first)
    with exclusive(out / "bsc", "probe"):
        pass


def _holder(path: Path, tmp_path: Path) -> subprocess.Popen:
    """Another process holding ``path``'s writer lock until killed."""
    code = (
        "import sys, time\nfrom pyquad.locks import exclusive\n"
        "with exclusive(sys.argv[1], 'held'):\n    print('held', flush=True)\n    time.sleep(600)\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code, str(path)], stdout=subprocess.PIPE, text=True, cwd=tmp_path
    )
    assert proc.stdout.readline().strip() == "held"
    return proc


@pytest.mark.parametrize("kind", ["pareto", "map", "readings", "study"])
def test_a_second_writer_of_each_store_is_refused_at_once(tmp_path, kind):
    out = tmp_path / "o"
    out.mkdir()
    commands = {
        "pareto": (out / "nominal" / "bsc", ["pareto", "--ctrl", "bsc", "--population", "6",
                   "--generations", "1", "--duration", "1", "--workers", "1", "--out", str(out)]),
        "map": (out, ["map", "--ctrl", "bsc", "--points", "2", "--seeds", "1", "--duration",
                "1", "--workers", "1", "--no-figures", "--out", str(out)]),
        "readings": (out, ["readings", "--reading", "tilt-30", "--ctrl", "bsc", "--seeds", "1",
                     "--population", "5", "--iterations", "1", "--workers", "1", "--quiet",
                     "--out", str(out)]),
        "study": (out / "s.sqlite", [*STUDY_ARGS, "--db", str(out / "s.sqlite")]),
    }  # fmt: skip
    path, args = commands[kind]
    if kind == "study":
        args = ["study", *args]
    path.mkdir(parents=True, exist_ok=True) if kind != "study" else None
    holder = _holder(path, tmp_path)
    try:
        r = _second_writer(args, tmp_path)
        _refused(r, kind)
        assert r.elapsed < 60  # type: ignore[attr-defined]
    finally:
        _kill(holder)
    r = _second_writer(args, tmp_path)  # the lock went with its process
    assert r.returncode == 0, (r.stdout, r.stderr)

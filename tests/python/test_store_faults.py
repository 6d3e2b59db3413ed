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

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import record_fault
from quadbench_cli.main import cli
from test_fault_injection import flipped, json_edits, outcome_of, plausible, wrong_type

from pyquad.digests import signed
from pyquad.gains_sets import load_gains_set
from pyquad.locks import StoreBusy, exclusive
from pyquad.results import get_budget
from pyquad.studies.map_store import CHECKPOINT
from pyquad.studies.maps import robustness_map
from pyquad.studies.optstudy import StudyError, run_study
from pyquad.studies.optstudy.rows import RUN_COLUMNS, row_digest
from pyquad.studies.pareto import pareto
from pyquad.studies.readings_run import run_readings
from pyquad.tuning import read_checkpoint, write_checkpoint
from pyquad.tuning.errors import CheckpointError

STUDY = dict(budget=20, population=10, duration=1.0, workers=1, progress=False)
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
    cases.append(("runs.controller unknown", _set("runs", "controller", "nolaw")))

    def unknown_law(c: sqlite3.Connection) -> None:  # with a bounds row of its own
        c.execute("INSERT INTO controllers SELECT 'nolaw', lower, upper FROM controllers")
        c.execute("UPDATE runs SET controller = 'nolaw' WHERE rowid = 1")
        c.execute("UPDATE history SET controller = 'nolaw' WHERE optimizer = 'fpa-ga' AND seed = 0")

    cases.append(("runs.controller unknown with its bounds", unknown_law))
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
    _study_sweep(study, tmp_path, 30)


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


@pytest.mark.parametrize("kind", ["pareto", "map", "readings"])  # study: two real ones above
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
    }  # fmt: skip
    path, args = commands[kind]
    path.mkdir(parents=True, exist_ok=True)
    holder = _holder(path, tmp_path)
    try:
        r = _second_writer(args, tmp_path)
        _refused(r, kind)
        assert r.elapsed < 60  # type: ignore[attr-defined]
    finally:
        _kill(holder)
    with exclusive(path, "probe"):  # the lock went with its process
        pass


# --------------------------------------------------------------------------- Pareto checkpoint

PARETO = dict(population=6, duration=1.0, workers=1, progress=False, write=False)
CKPT = ("checkpoint.json", "checkpoint.npz")
PARETO_FORMAT, PARETO_WHAT = "quadbench-pareto-checkpoint", "Pareto checkpoint"


def _snapshot(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def pareto_base(tmp_path_factory) -> dict[str, Any]:
    """An uninterrupted 3-generation front and the checkpoint of a run cut after one."""
    root = tmp_path_factory.mktemp("pareto")
    ref = pareto("bsc", generations=3, out_dir=root / "ref", **PARETO)
    pareto("bsc", generations=1, out_dir=root / "cut", **PARETO)
    d = root / "cut" / "nominal" / "bsc"
    return {"ref": ref, "files": {n: (d / n).read_bytes() for n in CKPT}, "dir": d}


def pareto_outcome(base: dict, out: Path, files: dict[str, bytes]) -> str:
    """Resume ``files`` as the cut run's checkpoint: "clean error" (CheckpointError of at
    most two lines naming the file, nothing changed), "identical resume" or "different resume"."""
    shutil.rmtree(out, ignore_errors=True)
    d = out / "nominal" / "bsc"
    d.mkdir(parents=True)
    for name, data in files.items():
        (d / name).write_bytes(data)
    before = _snapshot(d)
    try:
        front = pareto("bsc", generations=3, out_dir=out, resume=True, **PARETO)
    except CheckpointError as exc:
        msg = str(exc)
        assert len(msg.splitlines()) <= 2 and str(d) in msg, msg
        assert _snapshot(d) == before, "a refused checkpoint must change nothing"
        return "clean error"
    ref = base["ref"]
    same = (
        np.array_equal(front.gains, ref.gains)
        and np.array_equal(front.itse, ref.itse)
        and np.array_equal(front.effort, ref.effort)
        and front.evaluations == ref.evaluations
    )
    return "identical resume" if same else "different resume"


def _pareto_signed(base: dict, doc: dict, arrays: dict, scratch: Path) -> dict[str, bytes]:
    """``doc`` and ``arrays`` as a checkpoint re-signed by write_checkpoint (a forger)."""
    shutil.rmtree(scratch, ignore_errors=True)
    scratch.mkdir(parents=True)
    body = {k: v for k, v in doc.items() if k not in ("digest", "arrays_sha256")}
    write_checkpoint(scratch, body, arrays)
    return {n: (scratch / n).read_bytes() for n in CKPT}


def _pareto_read(base: dict) -> tuple[dict, dict]:
    return read_checkpoint(base["dir"], PARETO_FORMAT, PARETO_WHAT)


def array_edits(arrays: dict[str, np.ndarray], seed: str) -> list[tuple[str, dict]]:
    """Every array: an element set to NaN, inf, -1 and a nearby value; a row added and one
    removed; another dtype; another shape; the array removed; an unknown array added."""
    rng = random.Random(seed)
    out = []
    for name, a in arrays.items():
        edits: list[tuple[str, Any]] = []
        if a.size:
            i = rng.randrange(a.size)
            for kind, v in (("NaN", np.nan), ("inf", np.inf), ("-1", -1), ("plausible", None)):
                if a.dtype.kind in "iu" and kind in ("NaN", "inf"):
                    continue
                b = a.copy().reshape(-1)
                b[i] = (
                    b[i] * (1 + 1e-6) + 1e-9
                    if v is None and b.dtype.kind == "f"
                    else (b[i] + 1 if v is None else v)
                )
                edits.append((kind, b.reshape(a.shape)))
            edits.append(("row added", np.concatenate([a, a[-1:]])))
            edits.append(("row removed", a[:-1]))
        with np.errstate(invalid="ignore"):  # inf cast to an integer
            edits.append(("dtype", a.astype(np.int64 if a.dtype.kind == "f" else np.float64)))
        edits.append(("shape", a.reshape(-1) if a.ndim > 1 else a[:, None]))
        for kind, b in edits:
            out.append((f"{name} {kind}", {**arrays, name: b}))
        out.append((f"{name} removed", {k: v for k, v in arrays.items() if k != name}))
    out.append(("unknown array", {**arrays, "extra": np.zeros(3)}))
    return out


# Re-signed edits no check can tell from another valid state without flying the run again:
# the crowding distance of a ranked member (any number >= 0) and a past point of the archive
# that is neither in the population nor on a history row's front.
PARETO_UNVERIFIABLE = ("crowding plausible", "crowding inf", "archive_x plausible",
                       "archive_f plausible", "archive_cv plausible")  # fmt: skip


def _pareto_sweep(base: dict, tmp_path: Path, n: int | None) -> None:
    doc, arrays = _pareto_read(base)
    jdoc = json.loads(base["files"]["checkpoint.json"])
    plain = sample(json_edits(jdoc), n, "pareto-json")
    for name, edited in plain:
        files = dict(base["files"], **{"checkpoint.json": (json.dumps(edited) + "\n").encode()})
        outcome = pareto_outcome(base, tmp_path / "o", files)
        record_fault("pareto checkpoint field edited", outcome)
        assert outcome == "clean error", name
    resigned = [(k, e) for k, e in json_edits(jdoc) if not k.startswith(("digest", "arrays_"))]
    for name, edited in sample(resigned, n, "pareto-json-signed"):
        files = _pareto_signed(base, edited, arrays, tmp_path / "scratch")
        outcome = pareto_outcome(base, tmp_path / "o", files)
        assert outcome != "different resume", name
        record_fault("pareto checkpoint field edited and re-signed", outcome)
    for name, edited in sample(array_edits(arrays, "pareto-arrays"), n, "pareto-arrays"):
        files = _pareto_signed(base, doc, edited, tmp_path / "scratch")
        outcome = pareto_outcome(base, tmp_path / "o", files)
        if outcome == "different resume":
            assert name in PARETO_UNVERIFIABLE, name
        record_fault("pareto checkpoint array edited and re-signed", _tally(outcome))


def _pareto_flips(base: dict, tmp_path: Path, n: int) -> None:
    rng = random.Random("pareto-flips")
    for name in CKPT:
        data = base["files"][name]
        for bit in rng.sample(range(len(data) * 8), n):
            files = dict(base["files"], **{name: flipped(data, bit)})
            outcome = pareto_outcome(base, tmp_path / "o", files)
            assert outcome != "different resume", (name, bit)
            record_fault(f"pareto {name} bit flip", outcome)


def test_pareto_checkpoint_edits(pareto_base, tmp_path):
    assert pareto_outcome(pareto_base, tmp_path / "o", pareto_base["files"]) == "identical resume"
    _pareto_sweep(pareto_base, tmp_path, 25)
    _pareto_flips(pareto_base, tmp_path, 10)


@pytest.mark.slow
def test_every_pareto_checkpoint_edit(pareto_base, tmp_path, request):
    if not _slow(request):
        pytest.skip("runs with -m slow")
    _pareto_sweep(pareto_base, tmp_path, None)
    _pareto_flips(pareto_base, tmp_path, 100)


def test_a_re_signed_nan_crowding_is_refused_naming_the_field(pareto_base, tmp_path):
    doc, arrays = _pareto_read(pareto_base)
    crowding = arrays["crowding"].copy()
    crowding[np.isfinite(crowding).argmax()] = np.nan
    files = _pareto_signed(pareto_base, doc, {**arrays, "crowding": crowding}, tmp_path / "s")
    with pytest.raises(CheckpointError, match="field checkpoint.npz:crowding"):
        pareto("bsc", generations=3, out_dir=_placed(tmp_path / "o", files), resume=True, **PARETO)
    r = CliRunner().invoke(
        cli, ["pareto", "--ctrl", "bsc", "--population", "6", "--generations", "3",
              "--duration", "1", "--workers", "1", "--out", str(tmp_path / "o"), "--resume"],
    )  # fmt: skip
    outcome_of(r)
    assert r.exit_code == 1 and "crowding" in r.output, r.output
    record_fault("pareto checkpoint array edited and re-signed", "clean error")


def _placed(out: Path, files: dict[str, bytes]) -> Path:
    d = out / "nominal" / "bsc"
    d.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        (d / name).write_bytes(data)
    return out


# --------------------------------------------------------------------------- map checkpoint

MAP = dict(points=3, seeds=1, duration=1.0, workers=1)


@pytest.fixture(scope="module")
def map_base(tmp_path_factory) -> dict[str, Any]:
    from pyquad.studies import maps

    root = tmp_path_factory.mktemp("map")
    gs = load_gains_set(controllers=["bsc"], example=True)
    ref = robustness_map(gs, checkpoint_dir=root / "ref", **MAP)

    def stop(controller: str, row: int) -> None:
        if row == 0:
            raise KeyboardInterrupt

    with pytest.MonkeyPatch.context() as mp, pytest.raises(KeyboardInterrupt):
        mp.setattr(maps, "ROW_BLOCK", 1)  # a checkpoint of one row of the three
        robustness_map(gs, checkpoint_dir=root / "cut", on_row=stop, **MAP)
    return {"ref": ref, "gs": gs, "file": (root / "cut" / CHECKPOINT).read_bytes()}


def _maps(result) -> list:
    return [(m.controller, m.stable.tolist(), np.nan_to_num(m.itse, nan=-1).tolist(), m.runs)
            for m in result.maps]  # fmt: skip


def map_outcome(base: dict, out: Path, data: bytes) -> str:
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    (out / CHECKPOINT).write_bytes(data)
    try:
        got = robustness_map(base["gs"], checkpoint_dir=out, resume=True, **MAP)
    except CheckpointError as exc:
        assert len(str(exc).splitlines()) <= 2 and str(out) in str(exc), str(exc)
        assert (out / CHECKPOINT).read_bytes() == data
        return "clean error"
    return "identical resume" if _maps(got) == _maps(base["ref"]) else "different resume"


def _map_sweep(base: dict, tmp_path: Path, n: int | None, flips: int) -> None:
    doc = json.loads(base["file"])
    edits = json_edits(doc)
    for name, edited in sample(edits, n, "map-plain"):
        outcome = map_outcome(base, tmp_path / "o", (json.dumps(edited) + "\n").encode())
        record_fault("map checkpoint field edited", outcome)
        assert outcome == "clean error", name
    for name, edited in sample([e for e in edits if not e[0].startswith("digest")], n, "map"):
        text = json.dumps(signed(edited)) + "\n"
        outcome = map_outcome(base, tmp_path / "o", text.encode())
        if outcome == "different resume":  # a finished row's values: only flying tells
            assert name.startswith("rows.") and name.endswith(("plausible", "+row")), name
        record_fault("map checkpoint field edited and re-signed", _tally(outcome))
    data = base["file"]
    for bit in random.Random("map-flips").sample(range(len(data) * 8), flips):
        outcome = map_outcome(base, tmp_path / "o", flipped(data, bit))
        assert outcome != "different resume", bit
        record_fault("map checkpoint bit flip", outcome)


def test_map_checkpoint_edits(map_base, tmp_path):
    assert map_outcome(map_base, tmp_path / "o", map_base["file"]) == "identical resume"
    _map_sweep(map_base, tmp_path, 25, 20)


@pytest.mark.slow
def test_every_map_checkpoint_edit(map_base, tmp_path, request):
    if not _slow(request):
        pytest.skip("runs with -m slow")
    _map_sweep(map_base, tmp_path, None, 200)


# --------------------------------------------------------------------------- readings folder

READ = dict(controllers=["bsc"], seeds=1, workers=1, progress=False)


def _reading(result) -> dict:
    """A readings result without its wall times."""
    d = result.results[0].as_dict()
    d.pop("wall_time")
    for law in d["laws"]:
        law.pop("tune_wall_time")
    return d


@pytest.fixture(scope="module")
def readings_base(tmp_path_factory) -> dict[str, Any]:
    root = tmp_path_factory.mktemp("readings")
    budget = get_budget("quick", 5, 1)
    ref = run_readings(["tilt-30"], budget, root / "ref", log=lambda m: None, **READ)
    shutil.copytree(root / "ref", root / "pristine")
    return {
        "ref": _reading(ref),
        "dir": root / "ref",
        "pristine": root / "pristine",
        "budget": budget,
    }


def readings_outcome(base: dict, edit) -> tuple[str, list[str]]:
    """The reference folder restored in place (its tuning checkpoints name their scenario
    files by absolute path), ``edit(reading's folder)`` applied, the readings run again:
    ("clean error" | "identical resume" | "different resume", its log)."""
    out = base["dir"]
    shutil.rmtree(out)
    shutil.copytree(base["pristine"], out)
    edit(out / "readings" / "tilt-30")
    log: list[str] = []
    try:
        got = run_readings(["tilt-30"], base["budget"], out, log=log.append, **READ)
    except CheckpointError as exc:
        assert len(str(exc).splitlines()) <= 2 and str(out) in str(exc), str(exc)
        return "clean error", log
    return ("identical resume" if _reading(got) == base["ref"] else "different resume"), log


def _write_json(path: Path, doc: Any) -> None:
    path.write_text(json.dumps(doc, indent=2) + "\n")


# reading.json fields a re-signed edit can change without any check noticing (the robust
# runs are not flown again when a reading is reused; wall times and the text are bookkeeping)
READING_UNVERIFIABLE = ("result.laws.0.robust_itse.0=plausible",
                        "result.laws.0.tuned_itse=plausible")  # fmt: skip


def _readings_sweep(base: dict, tmp_path: Path, n: int | None, flips: int) -> None:
    rfile = base["dir"] / "readings" / "tilt-30" / "reading.json"
    doc = json.loads(rfile.read_text())
    edits = json_edits(doc)
    for name, edited in sample(edits, n, "reading-plain"):
        outcome, log = readings_outcome(
            base, lambda f, e=edited: _write_json(f / "reading.json", e)
        )
        assert outcome == "identical resume", name  # refused, logged and made again
        assert any("reading.json" in m and "made again" in m for m in log), (name, log)
        record_fault("reading.json field edited", outcome)
    signed_edits = [e for e in edits if not e[0].startswith("digest")]
    for name, edited in sample(signed_edits, n, "reading-signed"):
        outcome, _ = readings_outcome(
            base, lambda f, e=edited: _write_json(f / "reading.json", signed(e))
        )
        if outcome == "different resume":
            assert name in READING_UNVERIFIABLE, name
        record_fault("reading.json field edited and re-signed", _tally(outcome))
    data = rfile.read_bytes()
    for bit in random.Random("reading-flips").sample(range(len(data) * 8), flips):
        outcome, _ = readings_outcome(
            base,
            lambda f, b=bit: (f / "reading.json").write_bytes(flipped(data, b)),
        )
        assert outcome == "identical resume", bit
        record_fault("reading.json bit flip", outcome)
    gfile = base["dir"] / "readings" / "tilt-30" / "bsc" / "gains.json"
    gdoc = json.loads(gfile.read_text())
    for name, edited in sample(json_edits(gdoc), n, "gains"):

        def edit(f: Path, e=edited) -> None:
            (f / "reading.json").unlink()  # the reading is made again from the tuned gains
            _write_json(f / "bsc" / "gains.json", e)

        outcome, _ = readings_outcome(base, edit)
        assert outcome != "different resume", name
        record_fault("tuned gains.json in a readings folder edited", outcome)


def test_readings_folder_edits(readings_base, tmp_path):
    _readings_sweep(readings_base, tmp_path, 6, 3)


@pytest.mark.slow
def test_every_readings_folder_edit(readings_base, tmp_path, request):
    if not _slow(request):
        pytest.skip("runs with -m slow")
    _readings_sweep(readings_base, tmp_path, None, 60)


def test_an_edited_tuned_itse_is_refused(readings_base, tmp_path):
    def edit(f: Path) -> None:
        (f / "reading.json").unlink()
        doc = json.loads((f / "bsc" / "gains.json").read_text())
        _write_json(f / "bsc" / "gains.json", {**doc, "itse": doc["itse"] / 2})

    outcome, _ = readings_outcome(readings_base, edit)
    assert outcome == "clean error"
    args = ["readings", "--reading", "tilt-30", "--ctrl", "bsc", "--seeds", "1", "--population"]
    args += [
        "5",
        "--iterations",
        "1",
        "--workers",
        "1",
        "--quiet",
        "--out",
        str(readings_base["dir"]),
    ]
    r = CliRunner().invoke(cli, args)
    outcome_of(r)
    assert r.exit_code == 1 and "field itse" in r.output, r.output
    record_fault("tuned gains.json in a readings folder edited", outcome)


# --------------------------------------------------------------------------- help and checks


def test_the_help_states_the_limits_the_checks_enforce():
    from pyquad.studies.margin_common import check_seeds
    from pyquad.studies.montecarlo import MAX_MC_SEEDS
    from pyquad.studies.optstudy.runner import MAX_SEEDS, _seed_list, study_definition

    for command in ("map", "margins"):
        text = " ".join(CliRunner().invoke(cli, [command, "--help"]).output.split())
        assert f"K at most {MAX_MC_SEEDS:,}" in text, text
    assert len(check_seeds(MAX_MC_SEEDS)) == MAX_MC_SEEDS
    with pytest.raises(ValueError, match="seeds"):
        check_seeds(MAX_MC_SEEDS + 1)
    text = " ".join(CliRunner().invoke(cli, ["study", "--help"]).output.split())
    assert f"N at most {MAX_SEEDS:,}" in text and "at least 2 x --population" in text, text
    assert _seed_list(MAX_SEEDS)[-1] == MAX_SEEDS - 1
    with pytest.raises(ValueError, match="seeds"):
        _seed_list(MAX_SEEDS + 1)
    scratch = Path("unused.runs")
    with pytest.raises(ValueError, match="2 x population"):
        study_definition("bsc", "nominal", 10, 10, None, None, None, scratch)
    definition, _ = study_definition("bsc", "nominal", 20, 10, None, None, None, scratch)
    assert definition["budget"] == 20
    record_fault("help text against its check", "clean error")

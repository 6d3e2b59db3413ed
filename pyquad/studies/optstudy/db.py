"""The optimizer study's record: one SQLite database (standard library ``sqlite3``, WAL mode).

Schema (version 2; docs/optimizers.md):

- ``meta(key, value)``: ``format`` = ``quadbench-optimizer-study``, ``schema`` = 2,
  ``created_version`` (the package version that created the file), ``definition_digest``
  (the SHA-256 of the study definition);
- ``study(setting, value)``: the study definition, one JSON value per setting (scenario,
  budget, population, duration, dt, max_rotor_speed, cma_restart, incpopsize); every run of
  the file was made under it, and opening the file with another definition is refused;
- ``controllers(controller, lower, upper)``: each controller's search bounds (JSON lists);
- ``runs(controller, optimizer, seed, best_cost, best_gains, evaluations, generations,
  restarts, diverged, abandoned, wall_time, settings, package_version, finished, digest)``:
  one row per finished run, primary key (controller, optimizer, seed); ``digest`` is the
  SHA-256 of the row's other columns and its history (``rows.row_digest``);
- ``history(controller, optimizer, seed, generation, evaluations, best, median)``: the run's
  per-generation history (best so far and the population's median after selection).

A run's row and its history are written in one transaction, so the file never holds half a
run. Only the study's parent process writes, and one process at a time (``one_writer``).
Every value is checked when it is read (``rows.py``): a run whose digest or any column
fails is refused with its key, never used. Schema 1 files (before the digest) are brought
to schema 2 by ``migrate.py`` (``quadbench study migrate``).
"""

from __future__ import annotations

import contextlib
import json
import sqlite3
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Union

from ..._core import __version__
from ...digests import value_digest
from ...locks import StoreBusy, exclusive
from ...safe_read import check_regular_file
from .errors import StudyError
from .rows import RUN_COLUMNS, check_bounds_row, check_run, definition_problem, row_digest

PathLike = Union[str, Path]

FORMAT = "quadbench-optimizer-study"
SCHEMA = 2

_SCHEMA_SQL = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS study (setting TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS controllers (
    controller TEXT PRIMARY KEY, lower TEXT NOT NULL, upper TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
    controller TEXT NOT NULL, optimizer TEXT NOT NULL, seed INTEGER NOT NULL,
    best_cost REAL NOT NULL, best_gains TEXT NOT NULL, evaluations INTEGER NOT NULL,
    generations INTEGER NOT NULL, restarts INTEGER NOT NULL, diverged INTEGER NOT NULL,
    abandoned INTEGER NOT NULL, wall_time REAL NOT NULL, settings TEXT NOT NULL,
    package_version TEXT NOT NULL, finished TEXT NOT NULL, digest TEXT NOT NULL,
    PRIMARY KEY (controller, optimizer, seed));
CREATE TABLE IF NOT EXISTS history (
    controller TEXT NOT NULL, optimizer TEXT NOT NULL, seed INTEGER NOT NULL,
    generation INTEGER NOT NULL, evaluations INTEGER NOT NULL,
    best REAL NOT NULL, median REAL NOT NULL,
    PRIMARY KEY (controller, optimizer, seed, generation),
    FOREIGN KEY (controller, optimizer, seed) REFERENCES runs (controller, optimizer, seed));
"""

_TABLES = ("meta", "study", "controllers", "runs", "history")


@dataclass(frozen=True)
class RunRecord:
    """One finished run, as the database holds it."""

    controller: str
    optimizer: str
    seed: int
    best_cost: float
    best_gains: tuple[float, ...]
    evaluations: int
    generations: int
    restarts: int
    diverged: int
    abandoned: int
    wall_time: float
    settings: dict
    package_version: str
    finished: str
    history: tuple[tuple[int, int, float, float], ...]  # generation, evaluations, best, median

    @property
    def key(self) -> tuple[str, str, int]:
        return (self.controller, self.optimizer, self.seed)


def _dumps(value: Any) -> str:
    return json.dumps(value, sort_keys=True, allow_nan=False)


class StudyDB:
    """An open study database. ``StudyDB.open(path, definition)`` creates it or checks that
    it holds the same definition; ``StudyDB.read(path)`` opens an existing one read-only."""

    def __init__(self, path: Path, conn: sqlite3.Connection) -> None:
        self.path, self.conn = path, conn

    # ------------------------------------------------------------------ opening
    @classmethod
    def open(cls, path: PathLike, definition: dict[str, Any]) -> StudyDB:
        p = Path(path)
        existed = p.exists() and p.stat().st_size > 0
        db = cls(p, _connect(p, create=not existed))
        try:
            if existed:
                db._check_format()
                db._check_definition(definition)
            else:
                db._create(definition)
            with db._guard():  # only once the file is known to be ours
                db.conn.execute("PRAGMA journal_mode=WAL")
        except BaseException:
            db.close()
            raise
        return db

    @classmethod
    def read(cls, path: PathLike) -> StudyDB:
        p = Path(path)
        if not _regular(p):
            raise StudyError(f"{p}: no study database there (run `quadbench study --db {p}`)")
        db = cls(p, _connect(p, create=False))
        try:
            db._check_format()
        except BaseException:
            db.close()
            raise
        return db

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> StudyDB:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def _create(self, definition: dict[str, Any]) -> None:
        with self._guard(), self.conn:
            self.conn.executescript("BEGIN;" + _SCHEMA_SQL + "COMMIT;")
            self.conn.executemany(
                "INSERT INTO meta VALUES (?, ?)",
                [("format", FORMAT), ("schema", str(SCHEMA)), ("created_version", __version__),
                 ("definition_digest", value_digest(definition))],
            )  # fmt: skip
            self.conn.executemany(
                "INSERT INTO study VALUES (?, ?)",
                [(k, _dumps(v)) for k, v in sorted(definition.items())],
            )

    def _check_format(self) -> None:
        with self._guard():
            names = {
                r[0] for r in self.conn.execute("SELECT name FROM sqlite_master WHERE type='table'")
            }
            missing = [t for t in _TABLES if t not in names]
            if missing:
                raise StudyError(
                    f"{self.path}: not a quadbench study database (no table "
                    f"{', '.join(missing)}); give another --db"
                )
            meta = dict(self.conn.execute("SELECT key, value FROM meta"))
            if meta.get("format") == FORMAT and meta.get("schema") == "1":
                raise StudyError(
                    f"{self.path}: a study database of schema 1, made before its runs carried "
                    f"a digest; check and sign it with `quadbench study migrate --db {self.path}`"
                )
            if meta.get("format") != FORMAT or meta.get("schema") != str(SCHEMA):
                raise StudyError(
                    f"{self.path}: not a quadbench study database of schema {SCHEMA} (format "
                    f"{meta.get('format')!r}, schema {meta.get('schema')!r})"
                )
            check = [r[0] for r in self.conn.execute("PRAGMA quick_check").fetchall()]
            if check != ["ok"]:
                raise StudyError(
                    f"{self.path}: corrupt study database (SQLite's check: {check[0]})"
                )

    def definition(self, *, signed: bool = True) -> dict[str, Any]:
        """The study definition, every setting checked (and, with ``signed``, its digest);
        StudyError naming the setting otherwise."""
        with self._guard():
            rows = self.conn.execute("SELECT setting, value FROM study").fetchall()
            digest = self.conn.execute(
                "SELECT value FROM meta WHERE key = 'definition_digest'"
            ).fetchone()
        try:
            d = {k: json.loads(v) for k, v in rows}
        except (TypeError, ValueError, RecursionError) as exc:
            raise StudyError(f"{self.path}: corrupt study definition ({exc})") from None
        problem = definition_problem(d)
        if problem is None and signed and (digest is None or digest[0] != value_digest(d)):
            problem = "the definition does not match meta's definition_digest"
        if problem is not None:
            raise StudyError(
                f"{self.path}: study definition refused: {problem}; the database was edited "
                f"or damaged"
            )
        return d

    def bounds(self) -> dict[str, tuple[list, list]]:
        """Every controller's gain bounds, checked (``rows.check_bounds_row``)."""
        with self._guard():
            rows = self.conn.execute("SELECT controller, lower, upper FROM controllers").fetchall()
        return {c: check_bounds_row(self.path, c, lo, hi) for c, lo, hi in rows}

    def _check_definition(self, wanted: dict[str, Any]) -> None:
        saved = self.definition()
        keys = sorted(set(saved) | set(wanted))
        differ = [k for k in keys if saved.get(k) != wanted.get(k)]
        if differ:
            what = "; ".join(
                f"{k}: the database has {saved.get(k)!r}, this study {wanted.get(k)!r}"
                for k in differ
            )
            raise StudyError(
                f"{self.path} holds another study definition ({what}). A study can be "
                f"extended with more seeds, optimizers or controllers under the same "
                f"definition only; give another --db for this one"
            )

    # ------------------------------------------------------------------ controllers, runs
    def check_bounds(self, controller: str, lower: list[float], upper: list[float]) -> None:
        """Record ``controller``'s bounds, or refuse if the database has others for it."""
        with self._guard():
            row = self.conn.execute(
                "SELECT lower, upper FROM controllers WHERE controller = ?", (controller,)
            ).fetchone()
            if row is None:
                with self.conn:
                    self.conn.execute(
                        "INSERT INTO controllers VALUES (?, ?, ?)",
                        (controller, _dumps(lower), _dumps(upper)),
                    )
                return
            if json.loads(row[0]) != lower or json.loads(row[1]) != upper:
                raise StudyError(
                    f"{self.path}: controller {controller!r} was studied with other gain "
                    f"bounds than this quadbench's; give another --db"
                )

    def add_run(self, r: RunRecord) -> None:
        """The run and its history in one transaction (StudyError if it is already there)."""
        row, history = _stored(r)
        with self._guard(), self.conn:
            try:
                self.conn.execute(
                    "INSERT INTO runs VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
                    (*row, row_digest(row, history)),
                )
            except sqlite3.IntegrityError:
                raise StudyError(f"{self.path}: run {r.key} is already recorded") from None
            self.conn.executemany(
                "INSERT INTO history VALUES (?,?,?,?,?,?,?)",
                [(r.controller, r.optimizer, r.seed, *h) for h in history],
            )

    def runs(self, *, signed: bool = True) -> list[RunRecord]:
        """Every finished run with its history, ordered by controller, optimizer, seed; each
        checked (its digest with ``signed``, then every column: ``rows.check_run``), a run
        that fails refused with StudyError naming its key, as is history without a run."""
        definition, bounds = self.definition(signed=signed), self.bounds()
        out = []
        for stored, history, digest in self.stored_runs(signed=signed, orphans=False):
            if signed and digest != row_digest(stored, history):
                raise StudyError(
                    f"{self.path}: run {stored[:3]} refused: its row or history does not match "
                    f"its digest (edited or damaged); it is never used"
                )
            gains, settings = check_run(self.path, stored, history, definition, bounds)
            out.append(_record(stored, gains, settings, tuple(history)))
        self.stored_runs(signed=signed, orphans=True)
        return out

    def stored_runs(
        self, *, signed: bool = True, orphans: bool = False
    ) -> list[tuple[tuple, list[tuple], Any]]:
        """Every run as stored: (its ``RUN_COLUMNS``, its history rows, its digest or None
        without ``signed``); with ``orphans``, StudyError for history rows without a run."""
        with self._guard():
            hist: dict[tuple, list] = {}
            for c, o, s, *h in self.conn.execute(
                "SELECT controller, optimizer, seed, generation, evaluations, best, median "
                "FROM history ORDER BY controller, optimizer, seed, generation"
            ):
                hist.setdefault((c, o, s), []).append(tuple(h))
            columns = ", ".join(RUN_COLUMNS) + (", digest" if signed else "")
            rows = self.conn.execute(
                f"SELECT {columns} FROM runs ORDER BY controller, optimizer, seed"
            ).fetchall()
        n = len(RUN_COLUMNS)
        out = [(tuple(r[:n]), hist.pop(tuple(r[:3]), []), r[n] if signed else None) for r in rows]
        if hist and orphans:
            raise StudyError(
                f"{self.path}: history rows of run {next(iter(hist))} without its run; the "
                f"database was edited or damaged"
            )
        return out

    def _guard(self) -> _Guard:
        return _Guard(self.path)


class _Guard:
    """sqlite3's errors as StudyError naming the file."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __enter__(self) -> None:
        return None

    def __exit__(self, kind: Any, exc: Any, tb: Any) -> bool:
        if exc is not None and isinstance(exc, sqlite3.DatabaseError):
            raise StudyError(f"{self.path}: unreadable study database ({exc})") from None
        if exc is not None and isinstance(exc, (ValueError, TypeError, IndexError)):
            if not isinstance(exc, StudyError):
                raise StudyError(f"{self.path}: corrupt study database ({exc})") from None
        return False


def _record(row: tuple, gains: list, settings: dict, history: tuple) -> RunRecord:
    """A checked row (``rows.check_run``) as a RunRecord."""
    return RunRecord(
        controller=row[0], optimizer=row[1], seed=row[2], best_cost=float(row[3]),
        best_gains=tuple(float(g) for g in gains), evaluations=row[5],
        generations=row[6], restarts=row[7], diverged=row[8],
        abandoned=row[9], wall_time=float(row[10]), settings=settings,
        package_version=row[12], finished=row[13], history=history,
    )  # fmt: skip


def _stored(r: RunRecord) -> tuple[tuple, list[tuple]]:
    """The columns (``rows.RUN_COLUMNS``) and history rows of ``r`` as they are stored."""
    row = (
        str(r.controller), str(r.optimizer), int(r.seed), float(r.best_cost),
        _dumps([float(g) for g in r.best_gains]), int(r.evaluations), int(r.generations),
        int(r.restarts), int(r.diverged), int(r.abandoned), float(r.wall_time),
        _dumps(r.settings), str(r.package_version), str(r.finished),
    )  # fmt: skip
    history = [(int(g), int(e), float(b), float(m)) for g, e, b, m in r.history]
    return row, history


@contextlib.contextmanager
def one_writer(db_path: PathLike) -> Iterator[None]:
    """Hold the database's writer lock (``pyquad.locks``, on the file itself, created empty
    if missing) for the block; StudyError at once if another process holds it (nothing is
    changed)."""
    try:
        with exclusive(db_path, f"study database {db_path}"):
            yield
    except StoreBusy as exc:
        raise StudyError(str(exc)) from None


def _regular(path: Path) -> bool:
    """Whether a regular file is at ``path`` (False: nothing); StudyError for a FIFO, device,
    socket or directory, which sqlite would block on or fail in."""
    try:
        return check_regular_file(path, "study database")
    except ValueError as exc:
        raise StudyError(str(exc)) from None


def _connect(path: Path, create: bool) -> sqlite3.Connection:
    _regular(path)  # before sqlite3.connect opens it
    try:
        if create:
            path.parent.mkdir(parents=True, exist_ok=True)
        conn = sqlite3.connect(path, timeout=30)
        conn.execute("PRAGMA foreign_keys=ON")
        return conn
    except sqlite3.DatabaseError as exc:
        raise StudyError(f"{path}: unreadable study database ({exc})") from None

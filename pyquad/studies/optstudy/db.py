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

from ... import defined_db
from ...defined_db import DefinedDB, dumps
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


class StudyDB(DefinedDB):
    """An open study database. ``StudyDB.open(path, definition)`` creates it or checks that
    it holds the same definition; ``StudyDB.read(path)`` opens an existing one read-only."""

    KIND = "study"
    FORMAT = FORMAT
    SCHEMA = SCHEMA
    TABLES = _TABLES
    SCHEMA_SQL = _SCHEMA_SQL
    DEFINITION_TABLE = "study"
    ANOTHER = "another study definition"
    EXTEND = (
        "A study can be extended with more seeds, optimizers or controllers under the same "
        "definition only; give another --db for this one"
    )
    Error = StudyError

    def _check_meta(self, meta: dict[str, str]) -> None:
        if meta.get("format") == FORMAT and meta.get("schema") == "1":
            raise StudyError(
                f"{self.path}: a study database of schema 1, made before its runs carried "
                f"a digest; check and sign it with `quadbench study migrate --db {self.path}`"
            )

    def _definition_problem(self, d: dict[str, Any]) -> str | None:
        return definition_problem(d)

    def bounds(self) -> dict[str, tuple[list, list]]:
        """Every controller's gain bounds, checked (``rows.check_bounds_row``)."""
        with self._guard():
            rows = self.conn.execute("SELECT controller, lower, upper FROM controllers").fetchall()
        return {c: check_bounds_row(self.path, c, lo, hi) for c, lo, hi in rows}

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
                        (controller, dumps(lower), dumps(upper)),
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
        dumps([float(g) for g in r.best_gains]), int(r.evaluations), int(r.generations),
        int(r.restarts), int(r.diverged), int(r.abandoned), float(r.wall_time),
        dumps(r.settings), str(r.package_version), str(r.finished),
    )  # fmt: skip
    history = [(int(g), int(e), float(b), float(m)) for g, e, b, m in r.history]
    return row, history


@contextlib.contextmanager
def one_writer(db_path: PathLike) -> Iterator[None]:
    """Hold the database's writer lock for the block; StudyError at once if another process
    holds it (nothing is changed)."""
    with defined_db.one_writer(db_path, StudyDB):
        yield


def _connect(path: Path, create: bool) -> sqlite3.Connection:
    """A connection to a study database (migrate.py opens one whose schema is older)."""
    return defined_db.connect(path, StudyDB, create)

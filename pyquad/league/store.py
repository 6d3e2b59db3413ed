"""A league's record: one SQLite database (standard library ``sqlite3``, WAL mode).

Schema (version 1; docs/league.md, "The database"):

- ``meta(key, value)``: ``format`` = ``quadbench-league``, ``schema`` = 1,
  ``created_version``, ``definition_digest`` (SHA-256 of the definition);
- ``league(setting, value)``: the definition (the protocol's tuning, metrics and the
  engine, one JSON value per setting); opening the file under another is refused, naming
  the setting;
- ``laws(law, source, lower, upper)``: each law's search bounds (JSON) and where it came
  from (``built-in`` or a Python file's path and SHA-256);
- ``tests(test, scenario, digest, training_flight)``: each held-out condition's scenario and
  the SHA-256 of its content (a test of the same name over another scenario is refused);
- ``tunings(law, tuner_seed, train_cost, gains, evaluations, generations, wall_time,
  step_us, package_version, finished, digest)``: one row per finished tuning;
- ``flights(law, tuner_seed, test, seed, status, reason, itse, rmse, max_error, failed,
  saturation_time, tilt_time, peak_tw, rotor_energy, message, digest)``: one row per test
  flight of a tuning's gains.

``digest`` is the SHA-256 of the row's other columns; a row whose digest or any value fails
its check is refused with its key. A tuning and its flights are written in one transaction,
so the file never holds a tuning without the flights it was flown on then. Only the
league's parent process writes, one process at a time (``pyquad.locks``).
"""

from __future__ import annotations

import contextlib
import json
import math
import sqlite3
from collections.abc import Iterator, Sequence
from dataclasses import astuple, dataclass, fields
from pathlib import Path
from typing import Any, Union

from .. import defined_db
from ..defined_db import DefinedDB, dumps
from ..digests import value_digest

PathLike = Union[str, Path]

FORMAT = "quadbench-league"
SCHEMA = 1


class LeagueError(ValueError):
    """A league database that cannot be used: the message names the file and what is wrong."""


@dataclass(frozen=True)
class Tuning:
    law: str
    tuner_seed: int
    train_cost: float  # the tuning's best cost: mean ITSE over the training flights
    gains: tuple[float, ...]
    evaluations: int
    generations: int
    wall_time: float  # s
    step_us: float  # the law's compute time per control step (scalar engine), us
    package_version: str
    finished: str


@dataclass(frozen=True)
class FlightRow:
    law: str
    tuner_seed: int
    test: str
    seed: int
    status: str  # ok, diverged, abandoned, error (the law raised or returned bad values)
    reason: str
    itse: float  # NaN for an error
    rmse: float  # m, over the steps flown
    max_error: float  # m
    failed: int  # 1: diverged, an error, or max_error > the protocol's failure_error
    saturation_time: float  # s with some rotor at >= 98 % of its cap
    tilt_time: float  # s with |phi| or |theta| above the tilt limit
    peak_tw: float  # peak U1 over the plant's weight
    rotor_energy: float  # J
    message: str  # the law's error, for status "error"


_TUNING_COLS = tuple(f.name for f in fields(Tuning))
_FLIGHT_COLS = tuple(f.name for f in fields(FlightRow))
_REAL = "REAL"  # NaN is stored as NULL by sqlite3; see _to_db/_from_db

_SCHEMA_SQL = f"""
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS league (setting TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS laws (
    law TEXT PRIMARY KEY, source TEXT NOT NULL, lower TEXT NOT NULL, upper TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS tests (
    test TEXT PRIMARY KEY, scenario TEXT NOT NULL, digest TEXT NOT NULL,
    training_flight INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS tunings (
    law TEXT NOT NULL, tuner_seed INTEGER NOT NULL, train_cost REAL, gains TEXT NOT NULL,
    evaluations INTEGER NOT NULL, generations INTEGER NOT NULL, wall_time REAL NOT NULL,
    step_us REAL, package_version TEXT NOT NULL, finished TEXT NOT NULL,
    digest TEXT NOT NULL, PRIMARY KEY (law, tuner_seed));
CREATE TABLE IF NOT EXISTS flights (
    law TEXT NOT NULL, tuner_seed INTEGER NOT NULL, test TEXT NOT NULL, seed INTEGER NOT NULL,
    status TEXT NOT NULL, reason TEXT NOT NULL, itse {_REAL}, rmse {_REAL}, max_error {_REAL},
    failed INTEGER NOT NULL, saturation_time {_REAL}, tilt_time {_REAL}, peak_tw {_REAL},
    rotor_energy {_REAL}, message TEXT NOT NULL, digest TEXT NOT NULL,
    PRIMARY KEY (law, tuner_seed, test, seed),
    FOREIGN KEY (law, tuner_seed) REFERENCES tunings (law, tuner_seed));
"""
_TABLES = ("meta", "league", "laws", "tests", "tunings", "flights")
STATUSES = ("ok", "diverged", "abandoned", "error")


def _to_db(v: Any) -> Any:
    return None if isinstance(v, float) and math.isnan(v) else v


def _canonical(values: Sequence[Any]) -> list[Any]:
    """The row's values as its digest covers them (NaN as None, as stored)."""
    return [_to_db(v) for v in values]


def _tuning_row(t: Tuning) -> tuple:
    v = list(astuple(t))
    v[_TUNING_COLS.index("gains")] = dumps([float(g) for g in t.gains])
    return tuple(_canonical(v))


def _flight_row(f: FlightRow) -> tuple:
    return tuple(_canonical(astuple(f)))


class LeagueDB(DefinedDB):
    """An open league database: ``LeagueDB.open(path, definition)`` creates it or checks that
    it holds the same definition; ``LeagueDB.read(path)`` opens an existing one."""

    KIND = "league"
    FORMAT = FORMAT
    SCHEMA = SCHEMA
    TABLES = _TABLES
    SCHEMA_SQL = _SCHEMA_SQL
    DEFINITION_TABLE = "league"
    ANOTHER = "another league"
    EXTEND = (
        "A league is extended with more laws, tuner seeds or tests under the same protocol "
        "and engine only; give another --db"
    )
    Error = LeagueError

    def set_provenance(self, key: str, value: str) -> None:
        """A provenance entry of ``meta`` (``protocol_sha256``, ``protocol_source``: the
        protocol file last run into the database, which may differ from the first in its
        comments only - the definition holds every setting that changes a result)."""
        with self._guard(), self.conn:
            self.conn.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (key, value))

    def provenance(self) -> dict[str, str]:
        with self._guard():
            return dict(self.conn.execute("SELECT key, value FROM meta"))

    # ------------------------------------------------------------------ laws, tests
    def check_law(self, law: str, source: str, lower: list[float], upper: list[float]) -> None:
        """Record the law's bounds and source, or refuse if the database has others."""
        with self._guard():
            row = self.conn.execute(
                "SELECT source, lower, upper FROM laws WHERE law = ?", (law,)
            ).fetchone()
            if row is None:
                with self.conn:
                    self.conn.execute(
                        "INSERT INTO laws VALUES (?, ?, ?, ?)",
                        (law, source, dumps(lower), dumps(upper)),
                    )
                return
        if row[0] != source or json.loads(row[1]) != lower or json.loads(row[2]) != upper:
            raise LeagueError(
                f"{self.path}: law {law!r} was tuned as {row[0]} with other gain bounds or "
                f"another source than now ({source}); give another --db"
            )

    def check_test(self, test: str, scenario: str, digest: str, training_flight: bool) -> None:
        with self._guard():
            row = self.conn.execute(
                "SELECT scenario, digest, training_flight FROM tests WHERE test = ?", (test,)
            ).fetchone()
            if row is None:
                with self.conn:
                    self.conn.execute(
                        "INSERT INTO tests VALUES (?, ?, ?, ?)",
                        (test, scenario, digest, int(training_flight)),
                    )
                return
        if row[1] != digest or bool(row[2]) != training_flight:
            raise LeagueError(
                f"{self.path}: test {test!r} was flown on scenario {row[0]!r} with other "
                f"content than {scenario!r} has now (or another training_flight); rename the "
                "test or give another --db"
            )

    def tests(self) -> dict[str, tuple[str, bool]]:
        with self._guard():
            rows = self.conn.execute("SELECT test, scenario, training_flight FROM tests").fetchall()
        return {t: (s, bool(f)) for t, s, f in rows}

    def laws(self) -> dict[str, str]:
        with self._guard():
            return dict(self.conn.execute("SELECT law, source FROM laws ORDER BY rowid"))

    # ------------------------------------------------------------------ rows
    def add(self, tuning: Tuning | None, flights: Sequence[FlightRow]) -> None:
        """A new tuning (or None: one already recorded) and flights, in one transaction."""
        with self._guard(), self.conn:
            if tuning is not None:
                row = _tuning_row(tuning)
                try:
                    self.conn.execute(
                        f"INSERT INTO tunings VALUES ({', '.join('?' * (len(row) + 1))})",
                        (*row, value_digest(list(row))),
                    )
                except sqlite3.IntegrityError:
                    raise LeagueError(
                        f"{self.path}: tuning {tuning.law} seed {tuning.tuner_seed} is already "
                        "recorded"
                    ) from None
            for f in flights:
                row = _flight_row(f)
                self.conn.execute(
                    f"INSERT OR REPLACE INTO flights VALUES ({', '.join('?' * (len(row) + 1))})",
                    (*row, value_digest(list(row))),
                )

    def tunings(self) -> list[Tuning]:
        """Every tuning, each checked (digest, then values); LeagueError naming its key."""
        with self._guard():
            rows = self.conn.execute(
                f"SELECT {', '.join(_TUNING_COLS)}, digest FROM tunings ORDER BY rowid"
            ).fetchall()
        out = []
        for r in rows:
            *values, digest = r
            key = f"tuning {values[0]!r} seed {values[1]!r}"
            if digest != value_digest(list(values)):
                raise LeagueError(
                    f"{self.path}: {key} refused: its row does not match its digest (edited or "
                    "damaged); it is never used"
                )
            try:
                gains = json.loads(values[3])
                ok = isinstance(gains, list) and all(
                    isinstance(g, (int, float)) and math.isfinite(g) for g in gains
                )
            except (TypeError, ValueError):
                ok = False
            if not ok:
                raise LeagueError(f"{self.path}: {key} refused: its gains are not finite numbers")
            d = dict(zip(_TUNING_COLS, values))
            d["gains"] = tuple(float(g) for g in gains)
            d["train_cost"] = math.nan if d["train_cost"] is None else float(d["train_cost"])
            d["step_us"] = math.nan if d["step_us"] is None else float(d["step_us"])
            out.append(Tuning(**d))
        return out

    def flights(self) -> list[FlightRow]:
        with self._guard():
            rows = self.conn.execute(
                f"SELECT {', '.join(_FLIGHT_COLS)}, digest FROM flights "
                "ORDER BY law, tuner_seed, test, seed"
            ).fetchall()
        out = []
        for r in rows:
            *values, digest = r
            key = f"flight {tuple(values[:4])!r}"
            if digest != value_digest(list(values)):
                raise LeagueError(
                    f"{self.path}: {key} refused: its row does not match its digest (edited or "
                    "damaged); it is never used"
                )
            d = dict(zip(_FLIGHT_COLS, values))
            if d["status"] not in STATUSES or d["failed"] not in (0, 1):
                raise LeagueError(f"{self.path}: {key} refused: status or failed out of range")
            for k, f in zip(_FLIGHT_COLS, fields(FlightRow)):
                if f.type == "float":
                    d[k] = math.nan if d[k] is None else float(d[k])
            out.append(FlightRow(**d))
        return out

    def done(self) -> tuple[set[tuple[str, int]], set[tuple[str, int, str, int]]]:
        """The keys recorded: tunings (law, seed) and flights (law, seed, test, test seed)."""
        with self._guard():
            t = {tuple(r) for r in self.conn.execute("SELECT law, tuner_seed FROM tunings")}
            f = {
                tuple(r)
                for r in self.conn.execute("SELECT law, tuner_seed, test, seed FROM flights")
            }
        return t, f  # type: ignore[return-value]


@contextlib.contextmanager
def one_writer(db_path: PathLike) -> Iterator[None]:
    """The database's writer lock for the block; LeagueError at once if another holds it."""
    with defined_db.one_writer(db_path, LeagueDB):
        yield

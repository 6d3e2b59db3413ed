"""What the league's and the optimizer study's records share: one SQLite database (standard
library ``sqlite3``, WAL mode) made under one definition, which every later opening must
match.

A subclass names its kind and schema (the class attributes below); this class opens,
creates and checks the file:

- ``meta(key, value)`` holds ``format``, ``schema``, ``created_version`` and
  ``definition_digest`` (the SHA-256 of the definition);
- the definition table (``DEFINITION_TABLE``: ``setting``, ``value``) holds the definition,
  one JSON value per setting; opening the file with another definition is refused, naming
  each setting that differs;
- ``PRAGMA quick_check`` runs at every opening, and every sqlite3 error (and a value that
  does not parse) becomes the subclass' ``Error`` naming the file.

Only one process writes at a time (``one_writer``).
"""

from __future__ import annotations

import contextlib
import json
import sqlite3
from collections.abc import Iterator
from pathlib import Path
from typing import Any, ClassVar, TypeVar, Union

from ._core import __version__
from .digests import value_digest
from .locks import StoreBusy, exclusive
from .safe_read import check_regular_file

PathLike = Union[str, Path]
D = TypeVar("D", bound="DefinedDB")


def dumps(value: Any) -> str:
    """A value as the databases store it: JSON with sorted keys, no NaN."""
    return json.dumps(value, sort_keys=True, allow_nan=False)


class DefinedDB:
    """An open database of one definition: ``open(path, definition)`` creates it or checks
    that it holds the same definition; ``read(path)`` opens an existing one."""

    KIND: ClassVar[str]  # "league", "study": in messages and the --db hint
    FORMAT: ClassVar[str]
    SCHEMA: ClassVar[int]
    TABLES: ClassVar[tuple[str, ...]]
    SCHEMA_SQL: ClassVar[str]
    DEFINITION_TABLE: ClassVar[str]
    ANOTHER: ClassVar[str]  # "another league": what a file of another definition holds
    EXTEND: ClassVar[str]  # how a database may be extended, said when it holds another
    Error: ClassVar[type[ValueError]]

    def __init__(self, path: Path, conn: sqlite3.Connection) -> None:
        self.path, self.conn = path, conn

    # ------------------------------------------------------------------ opening
    @classmethod
    def open(cls: type[D], path: PathLike, definition: dict[str, Any]) -> D:
        p = Path(path)
        existed = regular(p, cls) and p.stat().st_size > 0
        db = cls(p, connect(p, cls, create=not existed))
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
    def read(cls: type[D], path: PathLike) -> D:
        p = Path(path)
        if not regular(p, cls) or p.stat().st_size == 0:
            raise cls.Error(
                f"{p}: no {cls.KIND} database there (run `quadbench {cls.KIND} --db {p}`)"
            )
        db = cls(p, connect(p, cls, create=False))
        try:
            db._check_format()
        except BaseException:
            db.close()
            raise
        return db

    def close(self) -> None:
        self.conn.close()

    def __enter__(self: D) -> D:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # ------------------------------------------------------------------ format, definition
    def _create(self, definition: dict[str, Any]) -> None:
        with self._guard(), self.conn:
            self.conn.executescript("BEGIN;" + self.SCHEMA_SQL + "COMMIT;")
            self.conn.executemany(
                "INSERT INTO meta VALUES (?, ?)",
                [("format", self.FORMAT), ("schema", str(self.SCHEMA)),
                 ("created_version", __version__),
                 ("definition_digest", value_digest(definition))],
            )  # fmt: skip
            self.conn.executemany(
                f"INSERT INTO {self.DEFINITION_TABLE} VALUES (?, ?)",
                [(k, dumps(v)) for k, v in sorted(definition.items())],
            )

    def _check_meta(self, meta: dict[str, str]) -> None:
        """A subclass' own refusal of a file's meta, before the format check (none here)."""

    def _check_format(self) -> None:
        kind = self.KIND
        with self._guard():
            names = {
                r[0] for r in self.conn.execute("SELECT name FROM sqlite_master WHERE type='table'")
            }
            missing = [t for t in self.TABLES if t not in names]
            if missing:
                raise self.Error(
                    f"{self.path}: not a quadbench {kind} database (no table "
                    f"{', '.join(missing)}); give another --db"
                )
            meta = dict(self.conn.execute("SELECT key, value FROM meta"))
            self._check_meta(meta)
            if meta.get("format") != self.FORMAT or meta.get("schema") != str(self.SCHEMA):
                raise self.Error(
                    f"{self.path}: not a quadbench {kind} database of schema {self.SCHEMA} "
                    f"(format {meta.get('format')!r}, schema {meta.get('schema')!r})"
                )
            check = [r[0] for r in self.conn.execute("PRAGMA quick_check").fetchall()]
            if check != ["ok"]:
                raise self.Error(f"{self.path}: corrupt {kind} database (SQLite: {check[0]})")

    def _definition_problem(self, d: dict[str, Any]) -> str | None:
        """What is wrong with a parsed definition's settings, for a subclass that checks them."""
        return None

    def definition(self, *, signed: bool = True) -> dict[str, Any]:
        """The definition, checked (and, with ``signed``, against its digest); the Error
        naming what is wrong otherwise."""
        with self._guard():
            rows = self.conn.execute(
                f"SELECT setting, value FROM {self.DEFINITION_TABLE}"
            ).fetchall()
            digest = self.conn.execute(
                "SELECT value FROM meta WHERE key = 'definition_digest'"
            ).fetchone()
        try:
            d = {k: json.loads(v) for k, v in rows}
        except (TypeError, ValueError, RecursionError) as exc:
            raise self.Error(f"{self.path}: corrupt {self.KIND} definition ({exc})") from None
        problem = self._definition_problem(d)
        if problem is None and signed and (digest is None or digest[0] != value_digest(d)):
            problem = "the definition does not match meta's definition_digest"
        if problem is not None:
            raise self.Error(
                f"{self.path}: {self.KIND} definition refused: {problem}; the database was "
                "edited or damaged"
            )
        return d

    def _check_definition(self, wanted: dict[str, Any]) -> None:
        saved = self.definition()
        differ = [k for k in sorted(set(saved) | set(wanted)) if saved.get(k) != wanted.get(k)]
        if differ:
            what = "; ".join(
                f"{k}: the database has {saved.get(k)!r}, this {self.KIND} {wanted.get(k)!r}"
                for k in differ
            )
            raise self.Error(f"{self.path} holds {self.ANOTHER} ({what}). {self.EXTEND}")

    def _guard(self) -> _Guard:
        return _Guard(self.path, type(self))


class _Guard:
    """sqlite3's errors, and values that do not parse, as the database's Error naming the
    file."""

    def __init__(self, path: Path, db: type[DefinedDB]) -> None:
        self.path, self.db = path, db

    def __enter__(self) -> None:
        return None

    def __exit__(self, kind: Any, exc: Any, tb: Any) -> bool:
        what = f"{self.db.KIND} database"
        if isinstance(exc, sqlite3.DatabaseError):
            raise self.db.Error(f"{self.path}: unreadable {what} ({exc})") from None
        if isinstance(exc, (ValueError, TypeError, IndexError)) and not isinstance(
            exc, self.db.Error
        ):
            raise self.db.Error(f"{self.path}: corrupt {what} ({exc})") from None
        return False


@contextlib.contextmanager
def one_writer(db_path: PathLike, db: type[DefinedDB]) -> Iterator[None]:
    """Hold the database's writer lock (``pyquad.locks``, on the file itself, created empty
    if missing) for the block; the database's Error at once if another process holds it
    (nothing is changed)."""
    try:
        with exclusive(db_path, f"{db.KIND} database {db_path}"):
            yield
    except StoreBusy as exc:
        raise db.Error(str(exc)) from None


def regular(path: Path, db: type[DefinedDB]) -> bool:
    """Whether a regular file is at ``path`` (False: nothing); the database's Error for a
    FIFO, device, socket or directory, which sqlite would block on or fail in."""
    try:
        return check_regular_file(path, f"{db.KIND} database")
    except ValueError as exc:
        raise db.Error(str(exc)) from None


def connect(path: Path, db: type[DefinedDB], create: bool) -> sqlite3.Connection:
    regular(path, db)  # before sqlite3.connect opens it
    try:
        if create:
            path.parent.mkdir(parents=True, exist_ok=True)
        conn = sqlite3.connect(path, timeout=30)
        conn.execute("PRAGMA foreign_keys=ON")
        return conn
    except sqlite3.DatabaseError as exc:
        raise db.Error(f"{path}: unreadable {db.KIND} database ({exc})") from None

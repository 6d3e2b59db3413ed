"""``migrate``: a study database of schema 1 (made before its runs carried a digest) brought to
schema 2 in place, after every value has passed the checks a schema-2 database's values pass
when read (``rows.py``): the definition, each controller's bounds and each run with its
history. A database with a value that fails is left as it was (StudyError naming it). The
digests then certify what the schema-1 file held; they catch every later change.
"""

from __future__ import annotations

from pathlib import Path
from typing import Union

from ...digests import value_digest
from .db import SCHEMA, StudyDB, _connect, one_writer
from .errors import StudyError
from .rows import row_digest

PathLike = Union[str, Path]


def migrate(db_path: PathLike) -> int:
    """Bring ``db_path`` to the current schema; the number of runs signed (0 if it already
    has the current schema). StudyError for a file that is not a study database or holds a
    value that fails its check; nothing is changed then."""
    p = Path(db_path)
    if not p.is_file():
        raise StudyError(f"{p}: no study database there")
    with one_writer(p):
        db = StudyDB(p, _connect(p, create=False))
        try:
            schema = db.conn.execute("SELECT value FROM meta WHERE key = 'schema'").fetchone()
            if schema is not None and schema[0] == str(SCHEMA):
                db._check_format()
                db.runs()  # everything checked, nothing to do
                return 0
            if schema is None or schema[0] != "1":
                db._check_format()  # names what it is instead
            definition = db.definition(signed=False)
            db.runs(signed=False)  # every value checked
            runs = db.stored_runs(signed=False)
            with db._guard(), db.conn:
                db.conn.execute("ALTER TABLE runs ADD COLUMN digest TEXT NOT NULL DEFAULT ''")
                for row, history, _ in runs:
                    db.conn.execute(
                        "UPDATE runs SET digest = ? WHERE controller = ? AND optimizer = ? "
                        "AND seed = ?",
                        (row_digest(row, history), *row[:3]),
                    )
                db.conn.execute("UPDATE meta SET value = ? WHERE key = 'schema'", (str(SCHEMA),))
                db.conn.execute(
                    "INSERT OR REPLACE INTO meta VALUES ('definition_digest', ?)",
                    (value_digest(definition),),
                )
            db._check_format()
            db.runs()
            with db._guard():
                db.conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        finally:
            db.close()
    return len(runs)

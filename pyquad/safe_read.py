"""The one reader of every file the project reads: scenario TOML, waypoint CSVs, gains
files, checkpoints, result JSONs, readings folders and the study database's path.

- Regular files only: the path is ``stat``-ed first and the opened descriptor ``fstat``-ed
  again (opened with ``O_NONBLOCK``), so a FIFO, a device (a link to ``/dev/zero``
  included), a socket or a directory is refused before a byte is read and never blocks.
- A size limit per kind of file (the ``MAX_*`` constants): a larger file is refused with
  its size and the limit; at most ``max_bytes + 1`` bytes are ever read.
- Text is UTF-8; a byte that is not gives an error naming the file and its offset.
- JSON and TOML are nested at most ``MAX_DEPTH`` levels (counted before the parser sees
  the text, so a 3,000-deep array is a clear error, not a ``RecursionError``); JSON's
  ``NaN``/``Infinity`` constants and duplicate keys are refused unless the caller allows
  them (the project writes strict JSON: ``pyquad.fileio.dumps_json``).
- CSV fields are at most ``MAX_CSV_FIELD`` characters (the error names row and column).

Every refusal is a ``FileReadError`` (a ``ValueError``) whose message names the file, what
is wrong and what is allowed; ``FileMissingError`` (a subclass) for a file that does not
exist. It imports nothing of pyquad.
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
import stat
import tomllib
from pathlib import Path
from typing import Any, Union

import numpy as np

PathLike = Union[str, Path]

KIB = 1024
MIB = 1024 * KIB
GIB = 1024 * MIB

#: Size limits per kind of file (bytes); docs/architecture.md lists them.
MAX_SCENARIO_BYTES = 1 * MIB  # a scenario TOML
MAX_CSV_BYTES = 16 * MIB  # a waypoint CSV
MAX_GAINS_BYTES = 1 * MIB  # a gains JSON
MAX_CHECKPOINT_JSON_BYTES = 256 * MIB  # checkpoint.json of tune/pareto, map checkpoint
MAX_CHECKPOINT_ARRAYS_BYTES = 4 * GIB  # checkpoint.npz
MAX_RESULT_BYTES = 256 * MIB  # result JSONs, reading.json, scenarios written by a study
#: Nesting depth of a JSON or TOML document (arrays and tables/objects).
MAX_DEPTH = 64
#: Characters in one CSV field.
MAX_CSV_FIELD = 4 * KIB


class FileReadError(ValueError):
    """A file that cannot be read as asked: the message names it, the fault and what is
    allowed."""


class FileMissingError(FileReadError):
    """A file that does not exist."""


def _size(n: int) -> str:
    """``n`` bytes, exactly, and in the largest binary unit it reaches."""
    for unit, scale in (("GiB", GIB), ("MiB", MIB), ("KiB", KIB)):
        if n >= scale:
            return f"{n:,} bytes ({n / scale:.4g} {unit})"
    return f"{n:,} bytes"


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _refuse_kind(path: PathLike, what: str, mode: int) -> FileReadError:
    return FileReadError(f"{path}: {what} is {_kind(mode)}; allowed: a regular file")


def _stat(path: PathLike, what: str) -> os.stat_result:
    try:
        return os.stat(path)
    except FileNotFoundError:
        raise FileMissingError(f"{path}: cannot read {what}: no such file") from None
    except OSError as exc:
        raise FileReadError(f"{path}: cannot read {what}: {exc.strerror or exc}") from None


def check_regular_file(path: PathLike, what: str) -> bool:
    """True if ``path`` is a regular file (after links), False if nothing is there;
    FileReadError if it is a FIFO, device, socket or directory, or cannot be examined."""
    try:
        st = _stat(path, what)
    except FileMissingError:
        return False
    if not stat.S_ISREG(st.st_mode):
        raise _refuse_kind(path, what, st.st_mode)
    return True


def read_bytes(path: PathLike, *, what: str, max_bytes: int) -> bytes:
    """The bytes of the regular file ``path`` (``what`` names it in errors, e.g. "gains
    file"), at most ``max_bytes`` of them; FileReadError otherwise, never blocking."""
    st = _stat(path, what)
    if not stat.S_ISREG(st.st_mode):
        raise _refuse_kind(path, what, st.st_mode)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise FileReadError(f"{path}: cannot read {what}: {exc.strerror or exc}") from None
    try:
        st = os.fstat(fd)  # what was opened, should the path have been swapped meanwhile
        if not stat.S_ISREG(st.st_mode):
            raise _refuse_kind(path, what, st.st_mode)
        if st.st_size > max_bytes:
            raise _too_big(path, what, _size(st.st_size), max_bytes)
        chunks, got = [], 0
        while got <= max_bytes:
            chunk = os.read(fd, min(max_bytes + 1 - got, 16 * MIB))
            if not chunk:
                break
            chunks.append(chunk)
            got += len(chunk)
    except OSError as exc:
        raise FileReadError(f"{path}: cannot read {what}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    if got > max_bytes:  # it grew while being read
        raise _too_big(path, what, f"over {_size(max_bytes)}", max_bytes)
    return b"".join(chunks)


def _too_big(path: PathLike, what: str, size: str, limit: int) -> FileReadError:
    return FileReadError(f"{path}: {what} is {size}; allowed: at most {_size(limit)}")


def decode_utf8(data: bytes, path: PathLike, what: str) -> str:
    """``data`` as text; FileReadError naming the first byte that is not UTF-8 and its
    offset."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        bad = data[exc.start : exc.start + 1].hex()
        raise FileReadError(
            f"{path}: {what} is not UTF-8 text (byte 0x{bad} at offset {exc.start}); "
            "allowed: UTF-8 text"
        ) from None


def read_text(path: PathLike, *, what: str, max_bytes: int) -> str:
    """The UTF-8 text of a regular file of at most ``max_bytes`` bytes (``read_bytes``)."""
    return decode_utf8(read_bytes(path, what=what, max_bytes=max_bytes), path, what)


# Strings and comments, which may hold brackets that do not nest.
_JSON_STRING = re.compile(r'"(?:[^"\\]|\\.)*"', re.DOTALL)
_TOML_SKIP = re.compile(
    r'"""(?:[^\\]|\\.)*?"""|\'\'\'.*?\'\'\'|"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'|#[^\n]*',
    re.DOTALL,
)


def nesting_depth(text: str, skip: re.Pattern[str] = _JSON_STRING) -> int:
    """The deepest nesting of [ ] and { } in ``text`` outside what ``skip`` matches."""
    bare = skip.sub("", text).encode("utf-8", "replace")
    b = np.frombuffer(bare, dtype=np.uint8)
    step = np.isin(b, (0x5B, 0x7B)).astype(np.int32) - np.isin(b, (0x5D, 0x7D))
    return int(np.cumsum(step).max(initial=0))


def _check_depth(text: str, path: PathLike, what: str, skip: re.Pattern[str]) -> None:
    if text.count("[") + text.count("{") <= MAX_DEPTH:
        return  # cannot nest deeper than it has brackets
    depth = nesting_depth(text, skip)
    if depth > MAX_DEPTH:
        raise FileReadError(
            f"{path}: {what} is nested {depth} levels deep; allowed: at most {MAX_DEPTH}"
        )


def _constant(name: str) -> Any:
    raise ValueError(f"the constant {name} (non-finite numbers are written as strings)")


def _unique(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"duplicate key {k!r}")
        out[k] = v
    return out


def parse_json(
    text: str, path: PathLike, what: str, *, allow_nan: bool = False, unique_keys: bool = True
) -> Any:
    """A JSON document from ``text`` (``read_json``'s rules); FileReadError otherwise."""
    _check_depth(text, path, what, _JSON_STRING)
    kw: dict[str, Any] = {} if allow_nan else {"parse_constant": _constant}
    if unique_keys:
        kw["object_pairs_hook"] = _unique
    try:
        return json.loads(text, **kw)
    except json.JSONDecodeError as exc:
        where = f"line {exc.lineno} column {exc.colno}"
        raise FileReadError(f"{path}: {what} is not valid JSON ({exc.msg} at {where})") from None
    except (ValueError, RecursionError) as exc:  # the hooks, an integer of > 4300 digits
        raise FileReadError(
            f"{path}: {what} refused ({exc}); allowed: strict JSON (no NaN or Infinity, no "
            "repeated key, integers of at most 4300 digits)"
        ) from None


def read_json(
    path: PathLike,
    *,
    what: str,
    max_bytes: int,
    allow_nan: bool = False,
    unique_keys: bool = True,
) -> Any:
    """The JSON document of a regular UTF-8 file: at most ``max_bytes`` and ``MAX_DEPTH``
    levels, no NaN/Infinity (unless ``allow_nan``), no repeated key (unless not
    ``unique_keys``). FileReadError naming the file otherwise."""
    text = read_text(path, what=what, max_bytes=max_bytes)
    return parse_json(text, path, what, allow_nan=allow_nan, unique_keys=unique_keys)


def read_toml(path: PathLike, *, what: str, max_bytes: int) -> dict[str, Any]:
    """The TOML document of a regular UTF-8 file of at most ``max_bytes``, nested at most
    ``MAX_DEPTH`` levels; FileReadError naming the file otherwise."""
    text = read_text(path, what=what, max_bytes=max_bytes)
    _check_depth(text, path, what, _TOML_SKIP)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise FileReadError(f"{path}: {what} is malformed TOML: {exc}") from None
    except ValueError as exc:  # an integer of more than 4300 digits
        raise FileReadError(f"{path}: {what} refused ({exc})") from None
    except RecursionError:
        raise FileReadError(
            f"{path}: {what} is nested too deeply; allowed: at most {MAX_DEPTH} levels"
        ) from None


def read_csv(
    path: PathLike, *, what: str, max_bytes: int = MAX_CSV_BYTES, max_field: int = MAX_CSV_FIELD
) -> list[tuple[int, list[str]]]:
    """The rows of a regular UTF-8 CSV file, the header first, each as (its line number,
    its fields), blank lines left out; FileReadError naming the file, and the row and
    column of a field over ``max_field`` characters or the line of malformed quoting."""
    text = read_text(path, what=what, max_bytes=max_bytes)
    if text.startswith("\ufeff"):  # a byte-order mark some spreadsheets write
        text = text[1:]
    reader = csv.reader(io.StringIO(text, newline=""))
    rows: list[tuple[int, list[str]]] = []
    # csv's own limit (128 KiB) would stop a long field before it is seen; it is lifted
    # while this file is read, so that the check below names the field's row and column.
    previous = csv.field_size_limit(max(csv.field_size_limit(), len(text) + 1))
    try:
        for row in reader:
            for col, field in enumerate(row, start=1):
                if len(field) > max_field:
                    raise FileReadError(
                        f"{path}: {what} row {len(rows) + 1} (line {reader.line_num}), column "
                        f"{col}: a field of {len(field)} characters; allowed: at most {max_field}"
                    )
            if row:
                rows.append((reader.line_num, row))
    except csv.Error as exc:
        raise FileReadError(
            f"{path}: {what} line {reader.line_num}: malformed CSV ({exc})"
        ) from None
    finally:
        csv.field_size_limit(previous)
    return rows

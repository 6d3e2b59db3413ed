"""pyquad.safe_read, the one reader of every input file: regular files only (a FIFO never
blocks), size limits, UTF-8 errors with the byte offset, nesting depth, strict JSON and the
CSV field limit; and the loaders that use it (results, readings, the study database)."""

from __future__ import annotations

import inspect
import json
import os
import random
from pathlib import Path

import pytest
from conftest import deadline

from pyquad import safe_read
from pyquad.safe_read import (
    MAX_CSV_FIELD,
    MAX_DEPTH,
    FileMissingError,
    FileReadError,
    check_regular_file,
    nesting_depth,
    read_bytes,
    read_csv,
    read_json,
    read_text,
    read_toml,
)


def not_regular(tmp_path: Path) -> dict[str, Path]:
    """A FIFO, a directory and a symbolic link to /dev/zero, each where a file is read."""
    fifo, folder, zero = tmp_path / "fifo.json", tmp_path / "dir.json", tmp_path / "zero.json"
    os.mkfifo(fifo)
    folder.mkdir()
    zero.symlink_to("/dev/zero")
    return {"a FIFO": fifo, "a directory": folder, "a device": zero}


READERS = {
    "bytes": lambda p: read_bytes(p, what="test file", max_bytes=1000),
    "text": lambda p: read_text(p, what="test file", max_bytes=1000),
    "json": lambda p: read_json(p, what="test file", max_bytes=1000),
    "toml": lambda p: read_toml(p, what="test file", max_bytes=1000),
    "csv": lambda p: read_csv(p, what="test file", max_bytes=1000),
    "json 1 MiB": lambda p: read_json(p, what="test file", max_bytes=2**20),
    "toml 1 MiB": lambda p: read_toml(p, what="test file", max_bytes=2**20),
}


@pytest.mark.parametrize("reader", sorted(r for r in READERS if "MiB" not in r))
def test_only_regular_files_are_read_and_nothing_blocks(tmp_path, reader):
    for kind, path in not_regular(tmp_path).items():
        with deadline(10), pytest.raises(FileReadError) as err:
            READERS[reader](path)
        msg = str(err.value)
        assert str(path) in msg and "test file" in msg and kind in msg, msg
        assert "allowed: a regular file" in msg
        with deadline(10), pytest.raises(FileReadError):
            check_regular_file(path, "test file")
    with pytest.raises(FileMissingError, match="no such file"):
        READERS[reader](tmp_path / "missing")
    assert check_regular_file(tmp_path / "missing", "test file") is False


def test_size_limit_exact_and_one_over(tmp_path):
    path = tmp_path / "f.txt"
    path.write_bytes(b"x" * 1000)
    assert read_bytes(path, what="f", max_bytes=1000) == b"x" * 1000
    path.write_bytes(b"x" * 1001)
    with pytest.raises(FileReadError, match="is 1,001 bytes; allowed: at most 1,000 bytes"):
        read_bytes(path, what="f", max_bytes=1000)
    big = tmp_path / "sparse.json"
    with open(big, "wb") as fh:
        fh.truncate(safe_read.MAX_GAINS_BYTES + 1)  # sparse: nothing is read
    with pytest.raises(
        FileReadError, match=r"is 1,048,577 bytes .*at most 1,048,576 bytes \(1 MiB\)"
    ):
        read_json(big, what="gains file", max_bytes=safe_read.MAX_GAINS_BYTES)


def test_non_utf8_names_file_and_offset(tmp_path):
    rng = random.Random(24)
    text = json.dumps({"controller": "bsc", "gains": {f"x.a{i}": i * 0.5 for i in range(9)}})
    path = tmp_path / "g.json"
    for _ in range(20):
        offset = rng.randrange(len(text))
        data = bytearray(text.encode())
        data[offset] = rng.choice([0xFF, 0xFE, 0x80, 0xC3])
        if data[offset] == 0xC3 and offset + 1 < len(data):
            data[offset + 1] = 0x28  # an invalid continuation byte
        path.write_bytes(bytes(data))
        with pytest.raises(FileReadError) as err:
            read_json(path, what="gains file", max_bytes=10_000)
        msg = str(err.value)
        assert str(path) in msg and f"at offset {offset})" in msg, (offset, msg)


@pytest.mark.parametrize("kind", ["json", "toml"])
def test_nesting_depth_limit(tmp_path, kind):
    path = tmp_path / f"deep.{kind}"

    def doc(depth: int) -> str:
        value = "[" * depth + "1" + "]" * depth
        return f'{{"a": {value}}}' if kind == "json" else f"a = {value}"

    read = READERS[kind]
    path.write_text(doc(MAX_DEPTH - 1))  # + the top-level object: MAX_DEPTH levels in JSON
    read(path)
    for depth in (MAX_DEPTH + 1, 3000):
        path.write_text(doc(depth))
        with pytest.raises(FileReadError, match=f"{depth + (kind == 'json')} levels deep; allowed"):
            read(path) if depth < 100 else READERS[kind + " 1 MiB"](path)


def test_brackets_inside_strings_and_comments_do_not_count():
    many = "[" * 500 + "{" * 500
    assert nesting_depth(json.dumps({"s": many, "t": [1, [2]]})) == 3
    toml = f'a = "{many}"\nb = \'{many}\'\nc = """\n{many}\n"""\n# {many}\nd = [[1]]\n'
    assert nesting_depth(toml, safe_read._TOML_SKIP) == 2


def test_strict_json_constants_and_duplicate_keys(tmp_path):
    path = tmp_path / "x.json"
    for text, word in [('{"a": NaN}', "NaN"), ('{"a": -Infinity}', "Infinity")]:
        path.write_text(text)
        with pytest.raises(FileReadError, match=word):
            READERS["json"](path)
        assert read_json(path, what="x", max_bytes=100, allow_nan=True)["a"] != 0
    path.write_text('{"a": 1, "a": 2}')
    with pytest.raises(FileReadError, match="duplicate key 'a'"):
        READERS["json"](path)
    assert read_json(path, what="x", max_bytes=100, unique_keys=False) == {"a": 2}
    path.write_text('{"a": ')
    with pytest.raises(FileReadError, match=r"not valid JSON .* line 1 column 7"):
        READERS["json"](path)


def test_csv_field_limit_names_row_and_column(tmp_path):
    path = tmp_path / "w.csv"
    path.write_text("t,x\n\n0," + "1" * MAX_CSV_FIELD + "\n")
    assert read_csv(path, what="w") == [(1, ["t", "x"]), (3, ["0", "1" * MAX_CSV_FIELD])]
    path.write_text("\ufefft,x\n0,1\n1," + "1" * (MAX_CSV_FIELD + 1) + "\n")
    with pytest.raises(FileReadError, match=r"row 3 \(line 3\), column 2: a field of 4097"):
        read_csv(path, what="w")
    path.write_text('t,x\n0,"' + "1" * 200_000 + '"\n')  # over csv's own 128 KiB limit
    with pytest.raises(FileReadError, match=f"column 2: a field of 200000 .*most {MAX_CSV_FIELD}"):
        read_csv(path, what="w")


def test_result_loaders_refuse_what_is_not_a_regular_json_file(tmp_path):
    from pyquad.render.files import load_result
    from pyquad.render.map_tables import load_map
    from pyquad.render.margin_tables import load_margins

    for path in not_regular(tmp_path).values():
        for load in (load_result, load_map, load_margins):
            with deadline(10), pytest.raises(ValueError, match="regular file"):
                load(path)
    bad = tmp_path / "bad.json"
    docs = [[1, 2], 1, "x", {}, {"kind": "montecarlo"}, {"kind": "margins"}, {"kind": "map"}]
    docs += [{"kind": k, "rows": "x", "controllers": 1} for k in ("montecarlo", "margins", "map")]
    for doc in docs:
        bad.write_text(json.dumps(doc))
        for load in (load_result, load_map, load_margins):
            with pytest.raises(ValueError, match=str(bad)):  # never KeyError, TypeError, ...
                load(bad)


def test_a_reading_result_that_is_not_a_regular_file_is_refused_at_once(tmp_path):
    from pyquad.studies.readings_store import load_reading
    from pyquad.tuning.errors import CheckpointError

    # The file is read before anything else of the call is used: the rest may be None.
    rest = [None] * (len(inspect.signature(load_reading).parameters) - 2)
    for kind, path in not_regular(tmp_path).items():
        with deadline(10), pytest.raises(CheckpointError, match=kind):
            load_reading(path, {}, *rest)


def test_study_database_path_must_be_a_regular_file(tmp_path):
    from pyquad.studies.optstudy.db import StudyDB, StudyError

    for kind, path in not_regular(tmp_path).items():
        with deadline(10), pytest.raises(StudyError, match=kind):
            StudyDB.read(path)

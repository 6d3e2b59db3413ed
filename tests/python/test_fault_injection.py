"""Fault injection: every field of a checkpoint corrupted, random bytes and bit flips of
both files, full and read-only filesystems, outputs under a file, bad plot suffixes, late
validation and non-finite JSON. Each fault must give a clean error (one or two lines, the
right exit status, no traceback, nothing changed) or a resume identical to an
uninterrupted run. The session summary prints how many were tried and handled."""

from __future__ import annotations

import contextlib
import copy
import errno
import json
import os
import random
import shutil
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import record_fault
from quadbench_cli.main import cli

from pyquad.fileio import dumps_json, json_safe
from pyquad.parallel import WorkerError
from pyquad.tuning import TuningInterrupted, read_checkpoint, tune, write_checkpoint

TINY = {"population": 6, "iterations": 3, "duration": 1.0, "workers": 1, "progress": False}
ARGS = ["tune", "--ctrl", "bsc", "--population", "6", "--iterations", "3"]
ARGS += ["--duration", "1", "--workers", "1", "--no-progress"]
CKPT = ("checkpoint.json", "checkpoint.npz")


def snapshot(directory: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(directory)): p.read_bytes()
        for p in sorted(directory.rglob("*"))
        if p.is_file()
    }


def leftovers(directory: Path) -> list[str]:
    """Temporary files or staging directories left behind."""
    return [
        str(p.relative_to(directory))
        for p in directory.rglob("*")
        if p.name.endswith(".tmp") or p.name.startswith(".staging-")
    ]


def outcome_of(run: Any, directory: Path | None = None) -> None:
    """Fails unless the CLI result is a clean error: status 1 or 2, at most two lines, no
    traceback."""
    text = run.output.strip()
    assert run.exit_code in (1, 2), (run.exit_code, run.output, run.exception)
    assert "Traceback" not in run.output
    assert not isinstance(run.exception, Exception) or isinstance(run.exception, SystemExit)
    lines = [line for line in text.splitlines() if line.strip()]
    error = [line for line in lines if not line.startswith(("Usage:", "Try "))]
    assert 1 <= len(error) <= 2, run.output
    if directory is not None:
        assert not leftovers(directory)


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> dict[str, Any]:
    """An uninterrupted run (the reference) and the checkpoint of one cut after generation 1."""
    root = tmp_path_factory.mktemp("fault-base")
    ref = tune("bsc", **dict(TINY, out_dir=root / "ref"))

    def stop(row: dict) -> None:
        if row["generation"] == 1:
            raise KeyboardInterrupt

    with pytest.raises(TuningInterrupted):
        tune("bsc", **dict(TINY, out_dir=root / "cut", callback=stop))
    cut = root / "cut" / "bsc"
    other = tune("bsc", **dict(TINY, seed=5, out_dir=root / "other")).out_dir
    return {
        "ref": ref,
        "ref_gains": json.loads((ref.out_dir / "gains.json").read_text()),
        "ref_history": (ref.out_dir / "history.csv").read_bytes(),
        "files": {name: (cut / name).read_bytes() for name in CKPT},
        "other": {name: (other / name).read_bytes() for name in CKPT},
    }


def resume_outcome(base: dict[str, Any], out: Path, files: dict[str, bytes | None]) -> str:
    """Write ``files`` as out/bsc's checkpoint (None: absent), resume through the CLI and
    return "clean error" or "identical resume"; fails on anything else."""
    run_dir = out / "bsc"
    if out.exists():
        shutil.rmtree(out)
    run_dir.mkdir(parents=True)
    for name, data in files.items():
        if data is not None:
            (run_dir / name).write_bytes(data)
    before = snapshot(run_dir)
    r = CliRunner().invoke(cli, [*ARGS, "--out", str(out), "--resume"])
    if r.exit_code == 0:
        got = json.loads((run_dir / "gains.json").read_text())
        want = base["ref_gains"]
        assert got["gains"] == want["gains"] and got["itse"] == want["itse"], r.output
        assert (run_dir / "history.csv").read_bytes() == base["ref_history"]
        return "identical resume"
    outcome_of(r, run_dir)
    assert r.exit_code == 1 and "checkpoint" in r.output, r.output
    assert snapshot(run_dir) == before, "a refused checkpoint must change nothing"
    return "clean error"


# --------------------------------------------------------------------------- the JSON tree


def leaves(node: Any, path: tuple = ()) -> Iterator[tuple[tuple, Any]]:
    if isinstance(node, dict):
        for k, v in node.items():
            yield from leaves(v, (*path, k))
    elif isinstance(node, list) and node:
        for i, v in enumerate(node):
            yield from leaves(v, (*path, i))
    else:
        yield path, node


def containers(node: Any, path: tuple = ()) -> Iterator[tuple[tuple, Any]]:
    if isinstance(node, (dict, list)):
        yield path, node
        items = node.items() if isinstance(node, dict) else enumerate(node)
        for k, v in items:
            yield from containers(v, (*path, k))


def plausible(value: Any) -> Any:
    """A different value of the same kind."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 1 if value % 7 else value - 1 if value else 1
    if isinstance(value, float):
        return value * 1.000001 + 1e-12
    if isinstance(value, str):
        if value and all(c in "0123456789abcdef" for c in value):
            return ("1" if value[0] != "1" else "2") + value[1:]
        return value + "x"
    if value is None:
        return 1.0
    return [] if isinstance(value, dict) else {}


def wrong_type(value: Any) -> Any:
    if isinstance(value, bool):
        return "true"
    if isinstance(value, (int, float)):
        return str(value)
    if isinstance(value, str):
        return 7
    if value is None:
        return "null"
    return "nothing"


def set_at(doc: Any, path: tuple, value: Any) -> Any:
    doc = copy.deepcopy(doc)
    node = doc
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    return doc


def delete_at(doc: Any, path: tuple) -> Any:
    doc = copy.deepcopy(doc)
    node = doc
    for k in path[:-1]:
        node = node[k]
    del node[path[-1]]
    return doc


def json_edits(doc: dict) -> list[tuple[str, dict]]:
    """Every leaf changed to a plausible value and to a wrong type, every key deleted, an
    unknown key added to every object and a row appended to or removed from every list."""
    edits = []
    for path, value in leaves(doc):
        name = ".".join(map(str, path))
        edits.append((f"{name}=plausible", set_at(doc, path, plausible(value))))
        edits.append((f"{name}=wrong-type", set_at(doc, path, wrong_type(value))))
        edits.append((f"{name} deleted", delete_at(doc, path)))
    for path, node in containers(doc):
        name = ".".join(map(str, path)) or "(top)"
        if isinstance(node, dict):
            edits.append(
                (
                    f"{name}+unknown",
                    set_at(doc, (*path, "unknown"), 1) if path else {**doc, "unknown": 1},
                )
            )
        elif node:
            longer = [*node, node[-1]]
            edits.append((f"{name}+row", set_at(doc, path, longer)))
            edits.append((f"{name}-row", set_at(doc, path, node[:-1])))
    return edits


def _text(doc: dict) -> bytes:
    return (json.dumps(doc, indent=1) + "\n").encode()


def test_every_json_field_edited_by_hand_is_refused(base, tmp_path):
    doc = json.loads(base["files"]["checkpoint.json"])
    edits = json_edits(doc)
    assert len(edits) > 120
    for name, edited in edits:
        files = dict(base["files"], **{"checkpoint.json": _text(edited)})
        outcome = resume_outcome(base, tmp_path / "o", files)
        record_fault("checkpoint.json field edited", outcome)
        assert outcome == "clean error", name


def _signed(base: dict, edited: dict, directory: Path) -> dict[str, bytes]:
    """``edited`` (and the unchanged arrays) as a checkpoint re-signed by write_checkpoint:
    what a forger who recomputes the digest would write."""
    _, arrays = _arrays(base, directory)
    directory.mkdir(parents=True, exist_ok=True)
    body = {k: v for k, v in edited.items() if k not in ("digest", "arrays_sha256")}
    write_checkpoint(directory, body, arrays)
    return {name: (directory / name).read_bytes() for name in CKPT}


def _arrays(base: dict, directory: Path) -> tuple[dict, dict]:
    scratch = directory.parent / "scratch-read"
    scratch.mkdir(parents=True, exist_ok=True)
    for name in CKPT:
        (scratch / name).write_bytes(base["files"][name])
    return read_checkpoint(scratch)


# Fields no check can verify without flying the run again: a re-signed change of a past
# history row (only the last one is checked against the arrays; the RNG state is replayed
# from the seed) is a different, valid checkpoint. The digest refuses it in an edit that
# is not re-signed.
UNVERIFIABLE = ("history.0.best=plausible", "history.0.median=plausible")


def test_every_json_field_re_signed_is_validated(base, tmp_path):
    doc = json.loads(base["files"]["checkpoint.json"])
    for name, edited in json_edits(doc):
        if name.startswith(("digest", "arrays_sha256")):
            continue  # re-signing rewrites both
        files = _signed(base, edited, tmp_path / "signed")
        outcome = resume_outcome_or_different(base, tmp_path / "o", files)
        if outcome == "different resume":
            assert name in UNVERIFIABLE, name
            outcome = "different resume (re-signed past history row)"
        record_fault("checkpoint.json field edited and re-signed", outcome)


def resume_outcome_or_different(base: dict, out: Path, files: dict) -> str:
    try:
        return resume_outcome(base, out, files)
    except AssertionError:
        if (out / "bsc" / "gains.json").exists():
            return "different resume"
        raise


# --------------------------------------------------------------------------- bytes and bits


def flipped(data: bytes, bit: int) -> bytes:
    b = bytearray(data)
    b[bit // 8] ^= 1 << (bit % 8)
    return bytes(b)


@pytest.mark.parametrize("name", CKPT)
def test_random_bit_flips_are_refused_or_resume_identically(base, tmp_path, name):
    data = base["files"][name]
    rng = random.Random(f"flips-{name}")
    bits = rng.sample(range(len(data) * 8), 80)
    for bit in bits:
        files = dict(base["files"], **{name: flipped(data, bit)})
        record_fault(f"{name} bit flip", resume_outcome(base, tmp_path / "o", files))


@pytest.mark.parametrize("name", CKPT)
def test_random_bytes_truncation_and_garbage(base, tmp_path, name):
    data = base["files"][name]
    rng = random.Random(f"bytes-{name}")
    faults: list[bytes | None] = [None, b"", b"\x00" * len(data), data + b"garbage", data * 2]
    faults += [data[: rng.randrange(len(data))] for _ in range(6)]
    for _ in range(12):
        b = bytearray(data)
        at = rng.randrange(len(b))
        for i in range(at, min(at + rng.randint(1, 16), len(b))):
            b[i] = rng.randrange(256)
        faults.append(bytes(b))
    faults.append(bytes(rng.randrange(256) for _ in range(len(data))))
    for fault in faults:
        files = dict(base["files"], **{name: fault})
        record_fault(f"{name} bytes", resume_outcome(base, tmp_path / "o", files))


def test_swapped_and_unsigned_checkpoints(base, tmp_path):
    files, other = base["files"], base["other"]
    cases = {
        "arrays of another run": dict(files, **{"checkpoint.npz": other["checkpoint.npz"]}),
        "json of another run": dict(files, **{"checkpoint.json": other["checkpoint.json"]}),
        "both files of another run (seed 5)": dict(other),
        "files swapped": {
            "checkpoint.json": files["checkpoint.npz"],
            "checkpoint.npz": files["checkpoint.json"],
        },
    }
    doc = json.loads(files["checkpoint.json"])
    del doc["digest"]
    cases["unsigned (older format)"] = dict(files, **{"checkpoint.json": _text(doc)})
    for name, fault in cases.items():
        outcome = resume_outcome(base, tmp_path / "o", fault)
        record_fault("checkpoint swapped or unsigned", outcome)
        assert outcome == "clean error", name
    r = CliRunner().invoke(cli, [*ARGS, "--out", str(tmp_path / "o"), "--resume"])
    assert "no digest" in r.output and r.exit_code == 1


def test_an_intact_checkpoint_resumes_identically(base, tmp_path):
    assert resume_outcome(base, tmp_path / "o", dict(base["files"])) == "identical resume"


@pytest.mark.parametrize("optimizer", ["fpa-ga", "fpa", "ga", "random"])
def test_the_rng_replay_accepts_every_resumable_optimizers_checkpoint(tmp_path, optimizer):
    # The replay tells zeros: the stream must not depend on the costs, for any optimizer.
    kw = dict(TINY, optimizer=optimizer, iterations=6)
    ref = tune("bsc", **dict(kw, out_dir=tmp_path / "ref"))

    def stop(row: dict) -> None:
        if row["generation"] == 3:
            raise KeyboardInterrupt

    with pytest.raises(TuningInterrupted):
        tune("bsc", **dict(kw, out_dir=tmp_path / "cut", callback=stop))
    resumed = tune("bsc", **dict(kw, out_dir=tmp_path / "cut", resume=True))
    assert resumed.history == ref.history
    np.testing.assert_array_equal(resumed.best_gains, ref.best_gains)


# --------------------------------------------------------------------------- filesystems


@contextlib.contextmanager
def tmpfs(directory: Path, options: str) -> Iterator[Path]:
    directory.mkdir(parents=True, exist_ok=True)
    try:
        done = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(directory)],
            capture_output=True,
            text=True,
            timeout=20,
        )
    except (OSError, subprocess.SubprocessError) as exc:
        pytest.skip(f"cannot mount a tmpfs to test a full or read-only disk ({exc})")
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs to test a full or read-only disk: {done.stderr.strip()}")
    try:
        yield directory
    finally:
        subprocess.run(["umount", "-l", str(directory)], capture_output=True, timeout=20)


def fill(directory: Path, leave: int) -> Path:
    """A filler file taking all but about ``leave`` bytes of the filesystem."""
    st = os.statvfs(directory)
    free = st.f_bavail * st.f_frsize
    filler = directory / "filler"
    with open(filler, "wb") as fh:
        with contextlib.suppress(OSError):
            fh.write(b"\0" * max(free - leave, 0))
    return filler


def test_a_disk_that_fills_up_during_the_outputs(base, tmp_path):
    with tmpfs(tmp_path / "disk", "size=256k") as disk:
        filler = fill(disk, 24 * 1024)  # room for the checkpoints, not for the figure
        out = disk / "runs"
        r = CliRunner().invoke(cli, [*ARGS, "--out", str(out), "--plot"])
        outcome_of(r, disk)
        assert r.exit_code == 1 and "No space left on device" in r.output, r.output
        assert "convergence.png" in r.output and "resume with: quadbench tune" in r.output
        doc, _ = read_checkpoint(out / "bsc")  # intact: the last completed generation
        assert doc["generation"] == TINY["iterations"] + 1
        assert not (out / "bsc" / "gains.json").exists()  # no half set of outputs
        filler.unlink()
        r2 = CliRunner().invoke(cli, [*ARGS, "--out", str(out), "--resume"])
        assert r2.exit_code == 0, r2.output
        assert (out / "bsc" / "history.csv").read_bytes() == base["ref_history"]
    record_fault("filesystem", "clean error")


def test_a_disk_full_from_the_start(tmp_path):
    with tmpfs(tmp_path / "disk", "size=64k") as disk:
        fill(disk, 0)
        out = disk / "runs"
        r = CliRunner().invoke(cli, [*ARGS, "--out", str(out)])
        outcome_of(r, disk)
        assert r.exit_code == 1 and "No space left on device" in r.output, r.output
        assert not (out / "bsc" / "checkpoint.json").exists()
    record_fault("filesystem", "clean error")


COMMANDS_WITH_OUT = {
    "tune": [*ARGS, "--out"],
    "nominal": ["nominal", "--ctrl", "bsc", "--duration", "1", "--out"],
    "robustness": ["robustness", "--ctrl", "bsc", "--duration", "1", "--out"],
    "montecarlo": ["montecarlo", "--ctrl", "bsc", "--duration", "1", "--seeds", "2", "--out"],
    "reproduce": ["reproduce", "--ctrl", "bsc", "--population", "6", "--iterations", "1"]
    + ["--duration", "1", "--seeds", "2", "--quiet", "--out"],
    "simulate --plot": ["simulate", "--ctrl", "bsc", "--duration", "1", "--plot"],
}


def _target(command: str, directory: Path) -> str:
    return str(directory / ("run.png" if command == "simulate --plot" else "out"))


def test_read_only_outputs_are_refused_before_anything_runs(tmp_path):
    with tmpfs(tmp_path / "ro", "ro,size=64k") as ro:
        for command, args in COMMANDS_WITH_OUT.items():
            r = CliRunner().invoke(cli, [*args, _target(command, ro)])
            outcome_of(r)
            assert r.exit_code == 2 and "not writable" in r.output, (command, r.output)
            record_fault("read-only output", "clean error")
        assert not any(ro.iterdir())


def test_outputs_under_a_file_are_refused(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    for command, args in COMMANDS_WITH_OUT.items():
        for where in (blocker, blocker / "deeper"):
            r = CliRunner().invoke(cli, [*args, _target(command, where)])
            outcome_of(r)
            assert r.exit_code == 2 and "which is a file" in r.output, (command, r.output)
            record_fault("output under a file", "clean error")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]


@pytest.mark.parametrize("name", ["run.xyz", "run", "run.PNG.bak", "dir.png"])
def test_bad_plot_names_are_refused(tmp_path, name):
    (tmp_path / "dir.png").mkdir()
    r = CliRunner().invoke(cli, ["simulate", "--ctrl", "bsc", "--plot", str(tmp_path / name)])
    outcome_of(r)
    assert r.exit_code == 2 and "--plot" in r.output and "allowed" in r.output
    record_fault("bad --plot", "clean error")


def test_a_plot_in_a_new_directory_is_written_whole(tmp_path):
    target = tmp_path / "new" / "run.svg"
    r = CliRunner().invoke(
        cli, ["simulate", "--ctrl", "bsc", "--duration", "1", "--plot", str(target)]
    )
    assert r.exit_code == 0, r.output
    assert target.read_bytes().lstrip().startswith(b"<?xml") and not leftovers(tmp_path)


# --------------------------------------------------------------------------- late validation


@pytest.mark.parametrize(
    "bad",
    [
        ["--duration", "1e12"],
        ["--duration", "1e300"],
        ["--dt", "1"],
        ["--seed", str(2**63)],
        ["--seed", "-1"],
        ["--max-rotor-speed", "inf"],
        ["--max-rotor-speed", "nan"],
        ["--population", "2"],
    ],
)
def test_late_validation_writes_nothing_and_the_corrected_rerun_works(tmp_path, bad):
    out = tmp_path / "o"
    r = CliRunner().invoke(cli, [*ARGS, "--out", str(out), *bad])
    outcome_of(r)
    assert r.exit_code == 2, r.output
    assert not out.exists(), "a refused option must leave nothing behind"
    record_fault("late validation (tune)", "clean error")
    good = CliRunner().invoke(cli, [*ARGS, "--out", str(out), "--iterations", "0"])
    assert good.exit_code == 0, good.output


@pytest.mark.parametrize("command", ["simulate", "nominal", "montecarlo"])
def test_late_validation_of_the_other_commands(tmp_path, command):
    base_args = {
        "simulate": ["simulate", "--ctrl", "bsc", "--plot", str(tmp_path / "o" / "p.png")],
        "nominal": ["nominal", "--ctrl", "bsc", "--out", str(tmp_path / "o")],
        "montecarlo": ["montecarlo", "--ctrl", "bsc", "--seeds", "2", "--out", str(tmp_path / "o")],
    }[command]
    for bad in (["--duration", "1e12"], ["--dt", "1"], ["--max-rotor-speed", "inf"]):
        r = CliRunner().invoke(cli, [*base_args, *bad])
        outcome_of(r)
        assert r.exit_code == 2, (bad, r.output)
        assert not (tmp_path / "o").exists() or not any((tmp_path / "o").rglob("*.*"))
        record_fault(f"late validation ({command})", "clean error")


# --------------------------------------------------------------------------- JSON output


def strict(text: str) -> Any:
    def refuse(name: str) -> None:
        raise AssertionError(f"not JSON: {name}")

    return json.loads(text, parse_constant=refuse)


def test_json_output_is_always_strict_json(tmp_path):
    r = CliRunner().invoke(cli, ["simulate", "--ctrl", "bsc", "--max-rotor-speed", "inf", "--json"])
    outcome_of(r)
    record_fault("--json non-finite", "clean error")
    diverging = [
        "simulate",
        "--ctrl",
        "smc",
        "--duration",
        "2",
        "--json",
        "--gains",
        str(_diverging_gains(tmp_path)),
    ]
    for args in (["simulate", "--ctrl", "bsc", "--duration", "1", "--json"], diverging):
        r = CliRunner().invoke(cli, args)
        assert r.exit_code == 0, r.output
        strict(r.output)
    assert strict(dumps_json({"a": float("inf"), "b": [float("nan"), np.float64(-np.inf)]})) == {
        "a": "inf",
        "b": ["nan", "-inf"],
    }
    assert json_safe((1, np.int64(2), np.array([0.5]))) == [1, 2, [0.5]]
    record_fault("--json non-finite", "clean error")


def _diverging_gains(tmp_path: Path) -> Path:
    import pyquad

    spec = pyquad.param_spec("smc")
    path = tmp_path / "upper.json"
    pyquad.save_gains(path, "smc", spec.upper)
    return path


# --------------------------------------------------------------------------- run failures


def test_a_worker_failure_keeps_the_checkpoint_and_resumes_exactly(base, tmp_path, monkeypatch):
    from pyquad.tuning import loop

    real = loop.evaluate_generation
    calls = {"n": 0}

    def failing(*args, **kw):
        calls["n"] += 1
        if calls["n"] == 3:
            raise WorkerError("worker process died twice evaluating chunk 1 of 1")
        return real(*args, **kw)

    monkeypatch.setattr(loop, "evaluate_generation", failing)
    out = tmp_path / "o"
    r = CliRunner().invoke(cli, [*ARGS, "--out", str(out)])
    outcome_of(r, out)
    assert r.exit_code == 1 and "resume with: quadbench tune" in r.output, r.output
    assert read_checkpoint(out / "bsc")[0]["generation"] == 2
    monkeypatch.setattr(loop, "evaluate_generation", real)
    assert resume_outcome(base, out, {n: (out / "bsc" / n).read_bytes() for n in CKPT}) == (
        "identical resume"
    )
    record_fault("run failure", "clean error")


def test_a_controller_that_raises_is_one_line_and_debug_shows_the_traceback(tmp_path, monkeypatch):
    from pyquad.tuning import loop

    def raising(*args, **kw):
        raise RuntimeError("my controller: division by zero in update()")

    monkeypatch.setattr(loop, "evaluate_generation", raising)
    r = CliRunner().invoke(cli, [*ARGS, "--out", str(tmp_path / "o")])
    outcome_of(r, tmp_path)
    assert r.exit_code == 1 and "RuntimeError: my controller" in r.output
    d = CliRunner().invoke(cli, ["--debug", *ARGS, "--out", str(tmp_path / "p")])
    assert isinstance(d.exception, RuntimeError)  # --debug lets the traceback through
    record_fault("run failure", "clean error")


def test_a_write_failure_of_the_outputs_leaves_the_earlier_set(base, tmp_path, monkeypatch):
    from pyquad import fileio

    out = tmp_path / "o"
    first = CliRunner().invoke(cli, [*ARGS, "--out", str(out), "--iterations", "1"])
    assert first.exit_code == 0, first.output
    before = {
        n: (out / "bsc" / n).read_bytes() for n in ("gains.json", "history.csv", "metadata.json")
    }
    real = fileio.atomic_write_bytes

    def full(path, data):
        if Path(path).name == "metadata.json":
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        return real(path, data)

    monkeypatch.setattr("pyquad.tuning.outputs.atomic_write_bytes", full)
    r = CliRunner().invoke(cli, [*ARGS, "--out", str(out), "--resume"])
    outcome_of(r, out)
    assert r.exit_code == 1 and "No space left on device" in r.output
    after = {n: (out / "bsc" / n).read_bytes() for n in before}
    assert after == before, "the outputs of two runs must never be mixed"
    monkeypatch.setattr("pyquad.tuning.outputs.atomic_write_bytes", real)
    r2 = CliRunner().invoke(cli, [*ARGS, "--out", str(out), "--resume"])
    assert r2.exit_code == 0 and (out / "bsc" / "history.csv").read_bytes() == base["ref_history"]
    record_fault("run failure", "clean error")


REPRODUCE = ["reproduce", "--ctrl", "bsc", "--ctrl", "ibsc", "--population", "6"]
REPRODUCE += ["--iterations", "1", "--duration", "1", "--seeds", "2", "--quiet", "--no-figures"]


@pytest.mark.parametrize("bad", [["--duration", "1e12"], ["--dt", "1"], ["--seed", str(2**63)]])
def test_late_validation_of_reproduce_writes_nothing(tmp_path, bad):
    out = tmp_path / "o"
    r = CliRunner().invoke(cli, [*REPRODUCE, "--out", str(out), *bad])
    outcome_of(r)
    assert r.exit_code == 2 and not out.exists(), r.output
    record_fault("late validation (reproduce)", "clean error")


def test_reproduce_checks_every_run_directory_before_tuning(tmp_path):
    out = tmp_path / "o"
    tune("ibsc", **dict(TINY, iterations=0, out_dir=out / "tuning"))  # the second one
    before = snapshot(out)
    r = CliRunner().invoke(cli, [*REPRODUCE, "--out", str(out)])
    outcome_of(r)
    assert r.exit_code == 1 and "already holds a tuning run" in r.output, r.output
    assert snapshot(out) == before and not (out / "tuning" / "bsc").exists()
    record_fault("late validation (reproduce)", "clean error")


# --------------------------------------------------------------------------- the file helpers


def test_a_failed_set_of_outputs_changes_nothing_and_leaves_no_staging(tmp_path):
    from pyquad.fileio import atomic_write_bytes, staged_directory

    (tmp_path / "a.txt").write_text("old a")
    with pytest.raises(RuntimeError):
        with staged_directory(tmp_path) as stage:
            atomic_write_bytes(stage / "a.txt", b"new a")
            (stage / "sub").mkdir()
            atomic_write_bytes(stage / "sub" / "b.txt", b"new b")
            raise RuntimeError("the figure could not be drawn")
    assert snapshot(tmp_path) == {"a.txt": b"old a"} and not leftovers(tmp_path)
    with staged_directory(tmp_path) as stage:
        atomic_write_bytes(stage / "a.txt", b"new a")
        (stage / "sub").mkdir()
        atomic_write_bytes(stage / "sub" / "b.txt", b"new b")
    assert snapshot(tmp_path) == {"a.txt": b"new a", "sub/b.txt": b"new b"}
    assert not leftovers(tmp_path)
    record_fault("output set interrupted", "clean error")


def test_an_atomic_write_that_fails_leaves_the_old_file_and_no_temporary(tmp_path):
    from pyquad.fileio import atomic_write_bytes

    target = tmp_path / "f.json"
    target.write_text("old")

    with pytest.raises(TypeError):
        atomic_write_bytes(target, "not bytes")  # type: ignore[arg-type]
    assert target.read_text() == "old" and not leftovers(tmp_path)
    record_fault("output set interrupted", "clean error")


def dead_pid() -> int:
    """The PID of a process that has ended and been reaped."""
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_only_leftovers_of_dead_writers_are_removed(tmp_path):
    from pyquad.fileio import atomic_write_bytes, remove_leftovers

    dead, live = dead_pid(), os.getpid()
    for pid in (dead, live):
        (tmp_path / f".f.json.{pid}.tmp").write_text("half")
        (tmp_path / f".staging-{pid}").mkdir()
        (tmp_path / f".staging-{pid}" / "a.csv").write_text("half")
    others = [".staging-x", f".staging-{dead}x", f"f.json.{dead}.tmp", f".f.{dead}.tmpx"]
    others += [f".{dead}.tmp", "keep.txt", f".staging-{dead}-old"]
    for name in others:
        (tmp_path / name).write_text("not ours")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / f".g.{dead}.tmp").write_text("below: another directory's")
    (tmp_path / f".link.{dead}.tmp").symlink_to(tmp_path / "keep.txt")
    before = snapshot(tmp_path)
    atomic_write_bytes(tmp_path / "new.json", b"{}")
    gone = {f".f.json.{dead}.tmp", f".staging-{dead}/a.csv"}
    assert set(before) - set(snapshot(tmp_path)) == gone
    assert not (tmp_path / f".staging-{dead}").exists()
    assert (tmp_path / f".staging-{live}" / "a.csv").exists()
    assert os.path.islink(tmp_path / f".link.{dead}.tmp")
    assert remove_leftovers(tmp_path) == []  # nothing more of ours
    record_fault("leftovers of a killed writer", "clean error")


def test_saving_gains_removes_a_dead_writers_temporary_file(tmp_path):
    import pyquad

    left = tmp_path / f".gains.json.{dead_pid()}.tmp"
    left.write_text("{")
    pyquad.save_gains(tmp_path / "gains.json", "bsc", pyquad.example_gains("bsc"))
    assert not left.exists() and not leftovers(tmp_path)
    assert pyquad.load_gains(tmp_path / "gains.json")[0] == "bsc"
    record_fault("leftovers of a killed writer", "clean error")


KILLED_WRITER = """
import os, signal, sys
from pyquad import fileio
out = sys.argv[1]
def die(*args):
    os.kill(os.getpid(), signal.SIGKILL)
with fileio.staged_directory(out) as stage:
    fileio.atomic_write_bytes(stage / "table.csv", b"a,b")
    fileio.os.replace = die  # the next rename never happens
    fileio.atomic_write_bytes(os.path.join(out, "report.md"), b"# half")
"""


def test_a_writer_killed_mid_write_leaves_what_the_next_write_removes(tmp_path):
    from pyquad.fileio import staged_directory

    out = tmp_path / "out"
    (out / "old.md").parent.mkdir()
    (out / "old.md").write_text("earlier")
    killed = subprocess.Popen([sys.executable, "-c", KILLED_WRITER, str(out)], cwd=tmp_path)
    killed.wait()
    assert killed.returncode == -signal.SIGKILL
    assert sorted(leftovers(out)) == [f".report.md.{killed.pid}.tmp", f".staging-{killed.pid}"]
    with staged_directory(out) as stage:
        (stage / "new.md").write_text("next run")
    assert snapshot(out) == {"old.md": b"earlier", "new.md": b"next run"}
    record_fault("leftovers of a killed writer", "clean error")


def test_resuming_a_run_on_a_filesystem_turned_read_only(tmp_path):
    with tmpfs(tmp_path / "disk", "size=256k") as disk:
        out = disk / "runs"
        first = CliRunner().invoke(cli, [*ARGS, "--out", str(out), "--iterations", "1"])
        assert first.exit_code == 0, first.output
        before = snapshot(out)
        done = subprocess.run(["mount", "-o", "remount,ro", str(disk)], capture_output=True)
        if done.returncode != 0:
            pytest.skip(f"cannot remount the tmpfs read-only: {done.stderr.decode().strip()}")
        r = CliRunner().invoke(cli, [*ARGS, "--out", str(out), "--resume"])
        outcome_of(r)
        assert r.exit_code == 2 and "not writable" in r.output, r.output
        assert snapshot(out) == before
    record_fault("read-only output", "clean error")


def test_ctrl_c_in_any_command_exits_130_without_a_traceback(monkeypatch):
    from quadbench_cli import table_commands

    def interrupted(*args, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(table_commands, "run_scenario", interrupted)
    r = CliRunner().invoke(cli, ["nominal", "--ctrl", "bsc", "--no-figures"])
    assert r.exit_code == 130 and "Traceback" not in r.output, r.output
    record_fault("run failure", "clean error")

"""The checkpoint store of a tuning run: ``checkpoint.json`` + ``checkpoint.npz`` in the run
directory, written atomically (by ``GenerationLoop``: at most once a second and at every
stop), read back and matched on resume.

JSON holds the settings, generation, history, counters, the optimizer's state (RNG
included) and the SHA-256 of the arrays; the npz holds the arrays. Never pickle. The last
field of the JSON, ``digest``, is the SHA-256 of the document's canonical form (every other
field, sorted keys, compact separators), so it covers the arrays' SHA-256 too: it is checked
first on reading, and any change to either file refuses the checkpoint. Every field is then
checked for type, range and consistency (``validate.py``) before anything runs.
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import io
import json
import math
import re
import signal
import threading
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._core import __version__
from ..digests import DIGEST_FIELD, document_digest
from ..fileio import atomic_write_bytes
from ..locks import StoreBusy, exclusive
from ..optim import Optimizer
from ..safe_read import (
    MAX_CHECKPOINT_ARRAYS_BYTES,
    MAX_CHECKPOINT_JSON_BYTES,
    FileReadError,
    read_bytes,
    read_json,
)
from .errors import CheckpointError
from .validate import MATCHED_FIELDS, check_rng_replay, replayed_rng_state, validate_checkpoint

CHECKPOINT_FORMAT = "quadbench-tune-checkpoint"
CHECKPOINT_VERSION = 1
_SHA256 = re.compile(r"[0-9a-f]{64}")


@contextlib.contextmanager
def _sigint_deferred() -> Iterator[None]:
    """Hold back Ctrl-C while the two checkpoint files are replaced, then deliver it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[Any] = []
    previous = signal.signal(signal.SIGINT, lambda *a: caught.append(a))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        raise KeyboardInterrupt


def _npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **{k: np.asarray(v) for k, v in arrays.items()})
    return buf.getvalue()


# The arrays of a checkpoint whose JSON is written but whose npz is not yet in place.
NEXT_ARRAYS = "checkpoint.next.npz"


def write_checkpoint(directory: Path, doc: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
    """Replace the checkpoint so that a crash at any moment leaves a readable one.

    The new arrays go to checkpoint.next.npz, then checkpoint.json (naming their SHA-256)
    replaces the old JSON, then the arrays replace checkpoint.npz; every write is atomic.
    A crash before the JSON's rename leaves the old pair; one after it leaves the new
    JSON with its arrays in checkpoint.next.npz, which ``read_checkpoint`` then uses.
    """
    data = _npz_bytes(arrays)
    doc = {k: v for k, v in doc.items() if k != DIGEST_FIELD}
    doc["arrays_sha256"] = hashlib.sha256(data).hexdigest()
    doc[DIGEST_FIELD] = document_digest(doc)  # last: it covers everything above it
    text = (json.dumps(doc, indent=1) + "\n").encode()
    nxt = directory / NEXT_ARRAYS
    with _sigint_deferred():
        atomic_write_bytes(nxt, data)
        try:
            atomic_write_bytes(directory / "checkpoint.json", text)
        except BaseException:
            nxt.unlink(missing_ok=True)  # the old pair stays, as if nothing was written
            raise
        nxt.replace(directory / "checkpoint.npz")


_REQUIRED = (
    "format",
    "version",
    "settings",
    "generation",
    "history",
    "optimizer_state",
    "arrays_sha256",
    "evaluations",
    "wall_time",
    "resumable",
)
_HINT = "delete the run directory or choose another --out to start afresh"


@contextlib.contextmanager
def one_writer(directory: Path, what: str) -> Iterator[None]:
    """Hold ``directory``'s writer lock (``pyquad.locks``: flock, released when the process
    ends) for the block, creating the directory; CheckpointError at once if another process
    writes it. ``what`` names the store in the message ("tuning run", "map", ...)."""
    Path(directory).mkdir(parents=True, exist_ok=True)
    try:
        with exclusive(directory, f"{what} {directory}"):
            yield
    except StoreBusy as exc:
        raise CheckpointError(str(exc)) from None


def _read_document(
    jpath: Path, fmt: str = CHECKPOINT_FORMAT, what: str = "quadbench tuning checkpoint"
) -> dict[str, Any]:
    """The checkpoint's JSON, its format (``fmt``), version and digest checked (in that
    order), the digest removed. CheckpointError for anything else."""
    try:  # a regular file (never a FIFO), its size, UTF-8, depth and repeated keys
        doc = read_json(jpath, what=what, max_bytes=MAX_CHECKPOINT_JSON_BYTES, allow_nan=True)
    except FileReadError as exc:
        raise CheckpointError(f"{exc}; {_HINT}") from None
    if not isinstance(doc, dict) or doc.get("format") != fmt:
        raise CheckpointError(f"{jpath}: not a {what}; {_HINT}")
    if doc.get("version") != CHECKPOINT_VERSION:
        raise CheckpointError(
            f"{jpath}: checkpoint version {doc.get('version')!r} is not supported "
            f"(this quadbench writes version {CHECKPOINT_VERSION})"
        )
    digest = doc.get(DIGEST_FIELD)
    if digest is None:
        raise CheckpointError(
            f"{jpath}: checkpoint refused: it has no digest (written by a quadbench before "
            f"checkpoints were signed), so it cannot be verified; {_HINT}, or finish it with "
            f"the quadbench that wrote it"
        )
    if not isinstance(digest, str) or document_digest(doc) != digest:
        raise CheckpointError(
            f"{jpath}: corrupt checkpoint (its content does not match its digest: the file "
            f"was edited or damaged); {_HINT}"
        )
    del doc[DIGEST_FIELD]
    missing = [k for k in _REQUIRED if k not in doc]
    if missing:
        raise CheckpointError(
            f"{jpath}: corrupt checkpoint (missing {', '.join(missing)}); {_HINT}"
        )
    if not isinstance(doc["arrays_sha256"], str) or not _SHA256.fullmatch(doc["arrays_sha256"]):
        raise CheckpointError(f"{jpath}: corrupt checkpoint (field arrays_sha256); {_HINT}")
    return doc


def _read_arrays(directory: Path, sha256: str) -> dict[str, np.ndarray]:
    npath = directory / "checkpoint.npz"
    limit = MAX_CHECKPOINT_ARRAYS_BYTES
    try:
        data: bytes | None = read_bytes(npath, what="checkpoint arrays", max_bytes=limit)
    except FileReadError as exc:
        data = None
        failure: FileReadError | None = exc
    else:
        failure = None
    if data is None or hashlib.sha256(data).hexdigest() != sha256:
        # A write interrupted between the JSON's rename and the arrays' (write_checkpoint).
        nxt = directory / NEXT_ARRAYS
        try:
            pending = read_bytes(nxt, what="checkpoint arrays", max_bytes=limit)
        except FileReadError:
            pending = None
        if pending is not None and hashlib.sha256(pending).hexdigest() == sha256:
            data = pending
    if data is None:
        raise CheckpointError(f"cannot read the checkpoint's arrays: {failure}; {_HINT}") from None
    if hashlib.sha256(data).hexdigest() != sha256:
        raise CheckpointError(
            f"{npath}: corrupt checkpoint (its arrays do not match "
            f"checkpoint.json's SHA-256); {_HINT}"
        )
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except Exception as exc:  # zipfile, numpy format and pickle refusals alike
        raise CheckpointError(f"{npath}: corrupt checkpoint arrays ({exc}); {_HINT}") from exc


def read_checkpoint(
    directory: Path, fmt: str = CHECKPOINT_FORMAT, what: str = "quadbench tuning checkpoint"
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The checkpoint's JSON document (without its digest) and arrays; CheckpointError if
    either is corrupt, edited or unsigned. ``fmt`` and ``what``: another command's
    checkpoint written by ``write_checkpoint`` (``quadbench pareto``'s)."""
    doc = _read_document(directory / "checkpoint.json", fmt, what)
    return doc, _read_arrays(directory, doc["arrays_sha256"])


def check_match(directory: Path, saved: dict[str, Any], wanted: dict[str, Any]) -> None:
    """CheckpointError naming the first setting a resumed run does not share with its checkpoint
    (``saved`` also holds ``generations_done``), or an ``iterations`` below what is done."""
    for name in MATCHED_FIELDS:
        if saved.get(name) != wanted[name]:
            raise CheckpointError(
                f"{directory / 'checkpoint.json'}: the checkpoint was made with "
                f"{name}={saved.get(name)!r}, this run asks for {name}={wanted[name]!r}; "
                f"resume with the checkpoint's settings, or use another --out"
            )
    if wanted["iterations"] < saved["generations_done"] - 1:
        raise CheckpointError(
            f"{directory / 'checkpoint.json'}: the checkpoint already has "
            f"{saved['generations_done'] - 1} iterations, more than iterations="
            f"{wanted['iterations']}; ask for at least that many"
        )


def new_counters() -> dict[str, int]:
    return {"evaluations": 0, "rk4_steps": 0, "rk4_steps_full": 0, "abandoned": 0, "diverged": 0}


@dataclass
class RunState:
    """What a run carries from generation to generation besides the optimizer's own state."""

    history: list[dict] = field(default_factory=list)  # per generation: best, median, ...
    counters: dict[str, int] = field(default_factory=new_counters)
    wall_before: float = 0.0  # s spent by earlier sessions of a resumed run


class CheckpointStore:
    """The checkpoint of the run in ``run_dir``: refuse to overwrite it, resume from it,
    snapshot and write the state after a generation."""

    def __init__(self, run_dir: Path) -> None:
        self.run_dir = Path(run_dir)
        self.json_path = self.run_dir / "checkpoint.json"

    def holds_a_run(self) -> bool:
        return self.json_path.exists() or (self.run_dir / "checkpoint.npz").exists()

    def start(self, settings: dict[str, Any], opt: Optimizer, *, resume: bool) -> RunState:
        """A fresh state (CheckpointError if a run is already here), or with ``resume`` the
        checkpoint's, loaded into ``opt``. Writes nothing."""
        if resume:
            return self.resume(settings, opt)
        if self.holds_a_run():
            raise CheckpointError(
                f"{self.run_dir} already holds a tuning run; pass --resume to continue it, or "
                f"choose another --out (nothing was overwritten)"
            )
        return RunState()

    def resume(self, settings: dict[str, Any], opt: Optimizer) -> RunState:
        """The checkpoint's state after checking that it matches ``settings``; ``opt`` gets
        the optimizer's state. CheckpointError, with nothing changed, for a mismatch or a
        checkpoint that is corrupt, edited, unsigned or inconsistent in any field."""
        ckpt = self.json_path
        if not opt.resumable:
            raise CheckpointError(
                f"optimizer {settings['optimizer']!r} cannot resume (its state can only be "
                f"saved by pickle); rerun it into another --out"
            )
        if not ckpt.exists():
            raise CheckpointError(
                f"--resume: no checkpoint in {self.run_dir}; run without --resume to start"
            )
        doc, arrays = read_checkpoint(self.run_dir)
        if doc["resumable"] is not True:
            raise CheckpointError(
                f"{ckpt}: the run used optimizer {doc['settings'].get('optimizer')!r},"
                f" which cannot resume; use another --out"
            )
        if not isinstance(doc["settings"], dict) or not isinstance(doc["generation"], int):
            raise CheckpointError(f"{ckpt}: corrupt checkpoint (settings or generation)")
        # Checkpoints older than the rotor-speed limit were all made without one.
        saved = {"max_rotor_speed": None, **doc["settings"], "generations_done": doc["generation"]}
        # bounds and per-scenario seeds are stored only when set
        settings = {"max_effort": None, "scenario_seeds": None, **settings}
        check_match(self.run_dir, saved, settings)
        k = 1 if isinstance(settings["scenario"], str) else len(settings["scenario"])
        # An upper bound on the RK4 steps of one run, whatever the engine's rounding.
        full_steps = math.ceil(settings["duration"] / settings["dt"]) + 1
        validate_checkpoint(ckpt, doc, arrays, (opt.lower, opt.upper), k, full_steps)
        # The RNG state is not free: it is what the seed gives after that many generations.
        expected = replayed_rng_state(copy.deepcopy(opt), doc["generation"])
        check_rng_replay(ckpt, doc["optimizer_state"]["rng"], expected, settings["seed"])
        try:
            opt.set_state(doc["optimizer_state"], arrays)
        except (KeyError, ValueError, TypeError) as exc:
            raise CheckpointError(f"{ckpt}: corrupt optimizer state ({exc})") from exc
        state = RunState([dict(row) for row in doc["history"]])
        if len(state.history) != opt.generation:
            raise CheckpointError(
                f"{ckpt}: corrupt checkpoint (history has {len(state.history)} rows, "
                f"the state {opt.generation} generations)"
            )
        for name in state.counters:
            state.counters[name] = int(doc.get("counters", {}).get(name, 0))
        state.counters["evaluations"] = int(doc["evaluations"])
        state.wall_before = float(doc["wall_time"])
        return state

    def snapshot(
        self, settings: dict[str, Any], opt: Optimizer, state: RunState, wall_time: float
    ) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """The checkpoint of the state after ``opt.generation`` generations (``wall_time``
        in s) as (document, arrays), copied: later generations do not change it. Cheap: the
        encoding and the writes are ``write``'s."""
        if not opt.resumable:
            # Still mark the directory as used, so a rerun does not overwrite it silently.
            meta, arrays = {}, {}
        else:
            meta, arrays = opt.get_state()
        doc = {
            "format": CHECKPOINT_FORMAT,
            "version": CHECKPOINT_VERSION,
            "settings": settings,
            "resumable": opt.resumable,
            "generation": opt.generation,
            "history": list(state.history),  # rows are appended, never changed
            "evaluations": state.counters["evaluations"],
            "counters": dict(state.counters),
            "wall_time": wall_time,
            "optimizer_state": copy.deepcopy(meta),
            "package_version": __version__,
        }
        return doc, {k: np.array(v, copy=True) for k, v in arrays.items()}

    def write(self, doc: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        """Replace the checkpoint by a ``snapshot`` (atomically, ``write_checkpoint``)."""
        write_checkpoint(self.run_dir, doc, arrays)

    def save(
        self, settings: dict[str, Any], opt: Optimizer, state: RunState, wall_time: float
    ) -> None:
        """Checkpoint the state after ``opt.generation`` generations (``wall_time`` in s)."""
        self.write(*self.snapshot(settings, opt, state, wall_time))

"""The checkpoint store of a tuning run: ``checkpoint.json`` + ``checkpoint.npz`` in the run
directory, written atomically after every generation, read back and matched on resume.

JSON holds the settings, generation, history, counters, the optimizer's state (RNG
included) and the SHA-256 of the arrays; the npz holds the arrays. Never pickle.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import signal
import threading
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._core import __version__
from ..optim import Optimizer
from .errors import TuningError

CHECKPOINT_FORMAT = "quadbench-tune-checkpoint"
CHECKPOINT_VERSION = 1
# Settings a resumed run must share with its checkpoint (iterations may grow: nothing an
# optimizer draws depends on the target, so continuing further stays exact).
MATCHED_FIELDS = (
    "controller",
    "scenario",
    "optimizer",
    "optimizer_settings",
    "duration",
    "dt",
    "seed",
    "population",
    "max_rotor_speed",
)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    tmp.replace(path)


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
    doc = dict(doc, arrays_sha256=hashlib.sha256(data).hexdigest())
    text = (json.dumps(doc, indent=1) + "\n").encode()
    with _sigint_deferred():
        atomic_write_bytes(directory / NEXT_ARRAYS, data)
        atomic_write_bytes(directory / "checkpoint.json", text)
        (directory / NEXT_ARRAYS).replace(directory / "checkpoint.npz")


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


def _read_document(jpath: Path) -> dict[str, Any]:
    try:
        doc = json.loads(jpath.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise TuningError(f"{jpath}: corrupt checkpoint ({exc}); {_HINT}") from exc
    if not isinstance(doc, dict) or doc.get("format") != CHECKPOINT_FORMAT:
        raise TuningError(f"{jpath}: not a quadbench tuning checkpoint; {_HINT}")
    missing = [k for k in _REQUIRED if k not in doc]
    if missing:
        raise TuningError(f"{jpath}: corrupt checkpoint (missing {', '.join(missing)}); {_HINT}")
    if doc["version"] != CHECKPOINT_VERSION:
        raise TuningError(
            f"{jpath}: checkpoint version {doc['version']!r} is not supported "
            f"(this quadbench writes version {CHECKPOINT_VERSION})"
        )
    return doc


def _read_arrays(directory: Path, sha256: str) -> dict[str, np.ndarray]:
    npath = directory / "checkpoint.npz"
    try:
        data = npath.read_bytes()
    except OSError as exc:
        data = None
        failure: OSError | None = exc
    else:
        failure = None
    if data is None or hashlib.sha256(data).hexdigest() != sha256:
        # A write interrupted between the JSON's rename and the arrays' (write_checkpoint).
        nxt = directory / NEXT_ARRAYS
        pending = nxt.read_bytes() if nxt.is_file() else None
        if pending is not None and hashlib.sha256(pending).hexdigest() == sha256:
            data = pending
    if data is None:
        raise TuningError(
            f"{npath}: cannot read the checkpoint's arrays ({failure}); {_HINT}"
        ) from failure
    if hashlib.sha256(data).hexdigest() != sha256:
        raise TuningError(
            f"{npath}: corrupt checkpoint (its arrays do not match "
            f"checkpoint.json's SHA-256); {_HINT}"
        )
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise TuningError(f"{npath}: corrupt checkpoint arrays ({exc}); {_HINT}") from exc


def read_checkpoint(directory: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The checkpoint's JSON document and arrays; TuningError if either is corrupt."""
    doc = _read_document(directory / "checkpoint.json")
    return doc, _read_arrays(directory, doc["arrays_sha256"])


def check_match(directory: Path, saved: dict[str, Any], wanted: dict[str, Any]) -> None:
    """TuningError naming the first setting a resumed run does not share with its checkpoint
    (``saved`` also holds ``generations_done``), or an ``iterations`` below what is done."""
    for name in MATCHED_FIELDS:
        if saved.get(name) != wanted[name]:
            raise TuningError(
                f"{directory / 'checkpoint.json'}: the checkpoint was made with "
                f"{name}={saved.get(name)!r}, this run asks for {name}={wanted[name]!r}; "
                f"resume with the checkpoint's settings, or use another --out"
            )
    if wanted["iterations"] < saved["generations_done"] - 1:
        raise TuningError(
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
    save after every generation."""

    def __init__(self, run_dir: Path) -> None:
        self.run_dir = Path(run_dir)
        self.json_path = self.run_dir / "checkpoint.json"

    def holds_a_run(self) -> bool:
        return self.json_path.exists() or (self.run_dir / "checkpoint.npz").exists()

    def start(self, settings: dict[str, Any], opt: Optimizer, *, resume: bool) -> RunState:
        """A fresh state (TuningError if a run is already here), or with ``resume`` the
        checkpoint's, loaded into ``opt``. Writes nothing."""
        if resume:
            return self.resume(settings, opt)
        if self.holds_a_run():
            raise TuningError(
                f"{self.run_dir} already holds a tuning run; pass --resume to continue it, or "
                f"choose another --out (nothing was overwritten)"
            )
        return RunState()

    def resume(self, settings: dict[str, Any], opt: Optimizer) -> RunState:
        """The checkpoint's state after checking that it matches ``settings``; ``opt`` gets
        the optimizer's state. TuningError, with nothing changed, for any mismatch."""
        ckpt = self.json_path
        if not opt.resumable:
            raise TuningError(
                f"optimizer {settings['optimizer']!r} cannot resume (its state can only be "
                f"saved by pickle); rerun it into another --out"
            )
        if not ckpt.exists():
            raise TuningError(
                f"--resume: no checkpoint in {self.run_dir}; run without --resume to start"
            )
        doc, arrays = read_checkpoint(self.run_dir)
        if not doc["resumable"]:
            raise TuningError(
                f"{ckpt}: the run used optimizer {doc['settings'].get('optimizer')!r},"
                f" which cannot resume; use another --out"
            )
        # Checkpoints older than the rotor-speed limit were all made without one.
        saved = {"max_rotor_speed": None, **doc["settings"], "generations_done": doc["generation"]}
        check_match(self.run_dir, saved, settings)
        try:
            opt.set_state(doc["optimizer_state"], arrays)
        except (KeyError, ValueError, TypeError) as exc:
            raise TuningError(f"{ckpt}: corrupt optimizer state ({exc})") from exc
        state = RunState(list(doc["history"]))
        if len(state.history) != opt.generation:
            raise TuningError(
                f"{ckpt}: corrupt checkpoint (history has {len(state.history)} rows, "
                f"the state {opt.generation} generations)"
            )
        for k in state.counters:
            state.counters[k] = int(doc.get("counters", {}).get(k, 0))
        state.counters["evaluations"] = int(doc["evaluations"])
        state.wall_before = float(doc["wall_time"])
        return state

    def save(
        self, settings: dict[str, Any], opt: Optimizer, state: RunState, wall_time: float
    ) -> None:
        """Checkpoint the state after ``opt.generation`` generations (``wall_time`` in s)."""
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
            "history": state.history,
            "evaluations": state.counters["evaluations"],
            "counters": state.counters,
            "wall_time": wall_time,
            "optimizer_state": meta,
            "package_version": __version__,
        }
        write_checkpoint(self.run_dir, doc, arrays)

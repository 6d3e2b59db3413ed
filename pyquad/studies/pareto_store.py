"""The checkpoint of a ``quadbench pareto`` run: the tuning store's scheme (``checkpoint.json``
+ ``checkpoint.npz``, atomic, SHA-256 digests, never pickle) with its own format name.

The arrays are NSGA-II's population (X, F, CV, rank, crowding, in survival's order) and the
archive of every point evaluated so far (its gains, raw objectives, violation and
generation). With (seed, generation) that is the whole state (``pyquad.optim.nsga``), so a
resumed run equals the uninterrupted one bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .._core import __version__
from ..optim.nsga import STATE_ARRAYS, Nsga2
from ..tuning.errors import CheckpointError
from ..tuning.store import CHECKPOINT_VERSION, one_writer, read_checkpoint, write_checkpoint
from .pareto_validate import ARCHIVE, _is_int, validate

FORMAT = "quadbench-pareto-checkpoint"
WHAT = "quadbench pareto checkpoint"
_HINT = "delete the run directory or choose another --out to start afresh"


@dataclass
class Archive:
    """Every point evaluated: gains (n x p), raw objectives (n x m: ITSE and effort for a
    controller), constraint violation (0 = stable) and the generation that asked it."""

    x: np.ndarray
    f: np.ndarray
    cv: np.ndarray
    gen: np.ndarray

    @classmethod
    def empty(cls, p: int, m: int) -> Archive:
        return cls(np.empty((0, p)), np.empty((0, m)), np.empty(0), np.empty(0, dtype=np.int64))

    def add(self, x: np.ndarray, f: np.ndarray, cv: np.ndarray, generation: int) -> None:
        self.x = np.vstack([self.x, x])
        self.f = np.vstack([self.f, f])
        self.cv = np.concatenate([self.cv, cv])
        self.gen = np.concatenate([self.gen, np.full(len(x), generation, dtype=np.int64)])

    def __len__(self) -> int:
        return len(self.cv)


@dataclass
class ParetoState:
    """What a run carries besides NSGA-II's population."""

    archive: Archive
    history: list[dict] = field(default_factory=list)
    wall_before: float = 0.0


def save(run_dir: Path, settings: dict[str, Any], opt: Nsga2, state: ParetoState, wall: float):
    """Checkpoint the run after ``opt.generation`` generations (``wall``: seconds so far)."""
    meta, arrays = opt.get_state()
    a = state.archive
    arrays = {**arrays, "archive_x": a.x, "archive_f": a.f, "archive_cv": a.cv}
    arrays["archive_gen"] = a.gen
    doc = {
        "format": FORMAT,
        "version": CHECKPOINT_VERSION,
        "settings": settings,
        "resumable": True,
        "generation": opt.generation,
        "history": state.history,
        "evaluations": len(a),
        "wall_time": wall,
        "optimizer_state": meta,
        "package_version": __version__,
    }
    write_checkpoint(run_dir, doc, arrays)


__all__ = ["Archive", "ParetoState", "holds_a_run", "one_writer", "resume", "save"]


def holds_a_run(run_dir: Path) -> bool:
    return (run_dir / "checkpoint.json").exists() or (run_dir / "checkpoint.npz").exists()


def _refuse(run_dir: Path, what: str) -> CheckpointError:
    return CheckpointError(f"{run_dir / 'checkpoint.json'}: corrupt checkpoint ({what}); {_HINT}")


def resume(
    run_dir: Path,
    settings: dict[str, Any],
    opt: Nsga2,
    generations: int,
    searched: Callable[[np.ndarray], np.ndarray] | None = None,
) -> ParetoState:
    """The checkpoint's state, after matching ``settings`` (every key but ``generations``)
    and checking every field (``pareto_validate``; ``searched``: how the run turns raw
    objectives into the search's); ``opt`` gets NSGA-II's population. CheckpointError,
    nothing changed, otherwise."""
    ckpt = run_dir / "checkpoint.json"
    if not ckpt.exists():
        raise CheckpointError(f"--resume: no checkpoint in {run_dir}; run without --resume")
    doc, arrays = read_checkpoint(run_dir, FORMAT, WHAT)
    saved = doc["settings"]
    if not isinstance(saved, dict):
        raise _refuse(run_dir, "settings")
    for name, value in settings.items():
        if name != "generations" and saved.get(name) != value:
            raise CheckpointError(
                f"{ckpt}: the checkpoint was made with {name}={saved.get(name)!r}, this run "
                f"asks for {name}={value!r}; resume with the checkpoint's settings, or use "
                f"another --out"
            )
    g = doc["generation"]
    if _is_int(g) and generations + 1 < g:
        raise CheckpointError(
            f"{ckpt}: the checkpoint already has {g - 1} generations after the initial "
            f"population, more than generations={generations}; ask for at least that many"
        )
    shape = (opt.lower, opt.upper, opt.population)
    validate(ckpt, doc, arrays, settings, shape, generations, searched)
    try:
        opt.set_state(doc["optimizer_state"], {k: arrays[k] for k in STATE_ARRAYS if g})
    except (KeyError, ValueError, TypeError) as exc:
        raise _refuse(run_dir, f"population: {exc}") from None
    archive = Archive(*(np.array(arrays[k]) for k in ARCHIVE))
    history = [dict(r) for r in doc["history"]]
    return ParetoState(archive, history, float(doc["wall_time"]))

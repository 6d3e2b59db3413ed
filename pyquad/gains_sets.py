"""Gains of several controllers at once, and where they came from.

A gains set maps a controller to a ``GainsEntry``: the shipped tuned gains, those of a
tuning directory (the ``--out`` of ``quadbench tune``) or the hand-chosen example gains.
Its provenance goes into every result a study makes from it.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Union

import numpy as np

from ._core import __version__
from .engine import CONTROLLERS
from .gains import example_gains, load_gains, parse_gains
from .names import check_controller, check_controllers, controller_label
from .safe_read import MAX_GAINS_BYTES, check_regular_file, read_json
from .shipped import shipped_document, shipped_file, shipped_relpath, tuned_gains

PathLike = Union[str, Path]


class GainsError(ValueError):
    """A gains directory or file that cannot be used; the message names the file."""


@dataclass(frozen=True, repr=False)
class GainsEntry:
    """One controller's gains and where they came from."""

    controller: str
    gains: np.ndarray
    source: str  # file (as given, or package-relative for shipped files) or "example gains"
    provenance: dict = field(default_factory=dict)  # the gains file's extra keys

    def __repr__(self) -> str:
        return f"GainsEntry({self.controller}, {len(self.gains)} gains from {self.source})"


GainsSet = Mapping[str, GainsEntry]

_PROVENANCE_SKIP = ("controller", "gains")


def _file_gains(path: Path, controller: str) -> tuple[str, np.ndarray]:
    """(the file's controller label, its gains); GainsError if it cannot be read. A built-in
    law's file is read on its own (the caller names a mismatch); a Python law's file names
    only a label, so it is read with the law itself (pyquad.gains.parse_gains)."""
    try:
        return load_gains(path, None if controller in CONTROLLERS else controller)
    except ValueError as exc:
        raise GainsError(str(exc)) from exc


def _entry_from_file(path: Path, controller: str, source: str) -> GainsEntry:
    file_ctrl, gains = _file_gains(path, controller)
    if file_ctrl != controller_label(controller):
        raise GainsError(f"{source}: holds gains for {file_ctrl!r}, expected {controller!r}")
    try:
        doc = read_json(path, what="gains file", max_bytes=MAX_GAINS_BYTES)
    except ValueError as exc:  # replaced since it was read a moment ago
        raise GainsError(str(exc)) from exc
    prov = {k: v for k, v in doc.items() if k not in _PROVENANCE_SKIP}
    return GainsEntry(controller, gains, source, prov)


def _shipped_entry(controller: str) -> GainsEntry:
    rel = shipped_relpath(controller)
    if not shipped_file(controller).is_file():
        raise GainsError(
            f"{rel}: the shipped tuned gains for {controller} are not in this package; "
            "pass --gains-dir DIR (the --out of `quadbench tune`) or use the example gains"
        )
    try:
        data = shipped_document(controller)
        file_ctrl, gains = parse_gains(data, rel)
    except ValueError as exc:
        raise GainsError(f"{rel}: {exc}") from exc
    if file_ctrl != controller:
        raise GainsError(f"{rel}: holds gains for {file_ctrl!r}, expected {controller!r}")
    prov = {k: v for k, v in data.items() if k not in _PROVENANCE_SKIP}
    return GainsEntry(controller, gains, f"shipped tuned gains ({rel})", prov)


def gains_file_in(gains_dir: PathLike, controller: str) -> Path:
    """The gains file of ``controller`` in a directory: ``DIR/<ctrl>/gains.json`` (the layout
    ``quadbench tune --out DIR`` writes) or ``DIR/<ctrl>.json`` (the shipped layout)."""
    d = Path(gains_dir)
    if not d.exists():
        raise GainsError(f"{d}: gains directory does not exist")
    if not d.is_dir():
        raise GainsError(f"{d}: is not a directory (expected the --out of quadbench tune)")
    label = controller_label(controller)
    candidates = (d / label / "gains.json", d / f"{label}.json")
    for p in candidates:
        try:
            if check_regular_file(p, "gains file"):
                return p
        except ValueError as exc:  # a FIFO, device or directory in its place
            raise GainsError(str(exc)) from None
    raise GainsError(
        f"{d}: no gains for {controller} (looked for {candidates[0]} and {candidates[1]})"
    )


def _example_entry(controller: str) -> GainsEntry:
    return GainsEntry(
        controller,
        example_gains(controller),
        "example gains (pyquad/data/example_gains)",
        {"note": "hand-chosen, not tuned"},
    )


#: The shipped league gains: one folder per protocol (``quadbench league export`` of the
#: committed league, docs/league.md), each holding ``<ctrl>.json``.
LEAGUE_GAINS_DIR = "league_gains"
#: The name of the paper's shipped tuned gains as a gains set (``--tuned`` alone).
PAPER_SET = "paper"


def gains_set_names() -> tuple[str, ...]:
    """The shipped gains sets: "paper" (the paper's tuned gains, pyquad/data/tuned_gains) and
    every shipped league's (pyquad/data/league_gains/<protocol>)."""
    from importlib import resources

    root = Path(str(resources.files("pyquad") / "data" / LEAGUE_GAINS_DIR))
    leagues = sorted(p.name for p in root.iterdir() if p.is_dir()) if root.is_dir() else []
    return (PAPER_SET, *(n for n in leagues if n != PAPER_SET))


def gains_set_dir(name: str) -> Path | None:
    """The folder of a shipped league's gains set (None for "paper": the tuned gains);
    GainsError naming the allowed sets for an unknown name."""
    from importlib import resources

    names = gains_set_names()
    if name not in names:
        raise GainsError(f"gains set: unknown name {name!r}; allowed: {', '.join(names)}")
    if name == PAPER_SET:
        return None
    return Path(str(resources.files("pyquad") / "data" / LEAGUE_GAINS_DIR / name))


def load_gains_set(
    gains_dir: PathLike | None = None,
    controllers: Iterable[str] = CONTROLLERS,
    *,
    example: bool = False,
    gains_set: str | None = None,
) -> dict[str, GainsEntry]:
    """Gains of several controllers: the shipped tuned gains by default, those of a tuning
    directory (``gains_dir``), a shipped gains set (``gains_set``: "paper" or a league's,
    ``gains_set_names()``), or the hand-chosen example gains (``example=True``).

    Raises GainsError naming the file for a missing directory or file, a malformed file
    or one that holds another controller's gains.
    """
    ctrls = check_controllers(controllers)
    if sum((example, gains_dir is not None, gains_set is not None)) > 1:
        raise ValueError(
            "gains: give one of a gains directory, a gains set or example=True, not several"
        )
    if gains_set is not None:
        gains_dir = gains_set_dir(gains_set)
    out: dict[str, GainsEntry] = {}
    for c in ctrls:
        if example:
            out[c] = _example_entry(c)
        elif gains_dir is not None:
            p = gains_file_in(gains_dir, c)
            # a shipped set is named by its place in the package, never a machine's path
            where = str(p) if gains_set is None else f"{LEAGUE_GAINS_DIR}/{gains_set}/{p.name}"
            source = (
                str(p) if gains_set is None else f"shipped {gains_set} gains (pyquad/data/{where})"
            )
            out[c] = _entry_from_file(p, c, source)
        else:
            out[c] = _shipped_entry(c)
    return out


def load_one(
    controller: str, gains_file: PathLike | None = None, *, tuned: bool | str = False
) -> np.ndarray:
    """One controller's gains: a gains file, the shipped tuned gains (``tuned`` True or
    "paper"; or a shipped league's, ``tuned`` its gains set's name) or, with neither, the
    example gains. GainsError for a file that cannot be used or an unknown set; ValueError
    for both sources at once or tuned gains not shipped."""
    check_controller(controller)
    if tuned and gains_file is not None:
        raise ValueError("give --gains FILE or --tuned, not both")
    if tuned is True or tuned == PAPER_SET:
        return tuned_gains(controller)
    if tuned:
        folder = gains_set_dir(str(tuned))
        assert folder is not None
        gains_file = gains_file_in(folder, controller)
    if gains_file is None:
        return example_gains(controller)
    file_ctrl, gains = _file_gains(Path(gains_file), controller)
    if file_ctrl != controller_label(controller):
        raise GainsError(f"{gains_file} holds gains for {file_ctrl}, not {controller}")
    return gains


def gains_provenance(gains_set: GainsSet) -> dict[str, dict]:
    """Per controller: the gains' source and the provenance keys their file carries
    (seed, budget, optimizer, wall time, ITSE reached, command; a history is left out)."""
    return {
        c: {"source": e.source, **{k: v for k, v in e.provenance.items() if k != "history"}}
        for c, e in gains_set.items()
    }


def provenance(gains_set: GainsSet, command: str | None = None, **extra: Any) -> dict:
    """The provenance block of a result: package, version, command, ``extra``, the gains."""
    d: dict[str, Any] = {"package": "quadbench", "version": __version__}
    if command:
        d["command"] = command
    d.update(extra)
    d["gains"] = gains_provenance(gains_set)
    return d

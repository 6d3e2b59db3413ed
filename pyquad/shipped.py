"""The tuned gains shipped in the package (``pyquad/data/tuned_gains/<ctrl>.json``).

Made by ``quadbench tune`` with the paper's full budget (nominal, seed 0); each file keeps
the command and provenance of its run. ``pyquad.tuning.tuned_gains`` is this module's.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .gains import parse_gains
from .names import check_controller, controller_label
from .safe_read import MAX_GAINS_BYTES, FileMissingError, read_json

if TYPE_CHECKING:
    from importlib.resources.abc import Traversable

#: Where the shipped files are, relative to the repository (for messages and provenance).
SHIPPED_DIR = "pyquad/data/tuned_gains"


def shipped_file(controller: str) -> Traversable:
    """The package resource of ``controller``'s shipped tuned gains (it may not exist)."""
    name = f"{controller_label(controller)}.json"
    return resources.files("pyquad") / "data" / "tuned_gains" / name


def shipped_relpath(controller: str) -> str:
    return f"{SHIPPED_DIR}/{controller_label(controller)}.json"


def shipped_gains_available(controller: str) -> bool:
    return shipped_file(controller).is_file()


def shipped_document(controller: str) -> dict[str, Any]:
    """The parsed JSON of the shipped file; FileReadError (a ValueError) if unreadable."""
    path = Path(str(shipped_file(controller)))
    return read_json(path, what="shipped tuned gains file", max_bytes=MAX_GAINS_BYTES)


def tuned_gains(controller: str) -> np.ndarray:
    """The gains shipped with the package, tuned by the full paper budget (nominal, seed 0)."""
    check_controller(controller)
    try:
        doc = shipped_document(controller)
    except FileMissingError as exc:
        raise ValueError(
            f"no tuned gains are shipped for {controller}; run "
            f"'quadbench tune --ctrl {controller}' to make them"
        ) from exc
    return parse_gains(doc, f"tuned gains for {controller}")[1]

"""Controller names as users give them: the one place that says what a valid controller is.

Every study, the tuner and the CLI check a controller through ``check_controller``, and
every file or directory named after a controller gets its name from ``controller_label``.
Controllers beyond the engine's built-in laws (a Python class, or a ``file.py:Class``
string) are to be accepted here, and nowhere else.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from .engine import CONTROLLERS


def _allowed() -> str:
    return ", ".join(CONTROLLERS)


def check_controller(controller: Any) -> str:
    """The controller's canonical name; ValueError naming the allowed ones if it is unknown."""
    if not isinstance(controller, str) or controller not in CONTROLLERS:
        raise ValueError(f"controller: unknown name {controller!r}; allowed: {_allowed()}")
    return controller


def check_controllers(controllers: Iterable[Any]) -> tuple[str, ...]:
    """Several controllers (at least one), each through ``check_controller``."""
    given = tuple(controllers)
    out, bad = [], []
    for c in given:
        try:
            out.append(check_controller(c))
        except ValueError:
            bad.append(c)
    if bad:
        raise ValueError(
            f"controller: unknown name(s) {', '.join(map(repr, bad))}; allowed: {_allowed()}"
        )
    if not out:
        raise ValueError("controller: at least one is needed")
    return tuple(out)


def controller_label(controller: str) -> str:
    """The name a controller's files and directories carry (``DIR/<label>/gains.json``,
    ``<label>.json``, ``runs/nominal_<label>.png``); a built-in law's label is its name."""
    return check_controller(controller)

"""Controllers as users give them: the one place that says what a valid controller is.

Every study, the tuner and the CLI check a controller through ``check_controller``, and
every file or directory named after a controller gets its name from ``controller_label``.
A controller is a built-in law's name (``pyquad.CONTROLLERS``), a law written in Python
as a ``"path/to/file.py:Class"`` or ``"package.module:Class"`` key, or such a class, or a
C++ plugin's law as ``"path/to/law.so:NAME"``.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from . import controllers as _controllers
from .engine import CONTROLLERS, PAPER_CONTROLLERS


def _allowed() -> str:
    return (
        f"{', '.join(CONTROLLERS)}, a Python law as file.py:Class or module:Class, or a C++ "
        "plugin's law as law.so:NAME"
    )


def check_controller(controller: Any) -> str:
    """The controller's canonical form: a built-in name, or the key of a Python or plugin
    law (a string another process resolves to the same law). ValueError says what is
    allowed."""
    if isinstance(controller, str) and controller in CONTROLLERS:
        return controller
    if not isinstance(controller, (str, type, _controllers.PluginLaw)):
        raise ValueError(f"controller: unknown name {controller!r}; allowed: {_allowed()}")
    return _controllers.controller_key(controller)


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


def controller_label(controller: Any) -> str:
    """The name a controller's files and directories carry (``DIR/<label>/gains.json``,
    ``<label>.json``, ``runs/nominal_<label>.png``): a built-in law's name, or a Python
    law's ``name`` attribute (its class name, lowercased, by default)."""
    return _controllers.controller_label(check_controller(controller))


def beyond_paper(controller: Any) -> bool:
    """True for every law the paper did not compare (geo, Python and plugin laws)."""
    return check_controller(controller) not in PAPER_CONTROLLERS

"""Control laws in C++ plugins: a shared object built from one .cpp against
:func:`get_include`'s headers (``cpp/control/plugin.hpp``), flown at engine speed.

A plugin law is named ``"path/to/law.so:NAME"`` wherever a controller is taken. The file
is loaded once per process (and kept loaded: rebuild it under a new name, or restart, to
fly a changed law); every law in it is checked when it loads (the factory symbol, the
interface version, the C++ ABI, names and bounds), so that a bad file is a
:class:`ControllerError` naming it and what was expected, never a crash. Its runs take
the scalar engine, as Python laws do (the batched engine has kernels for built-in laws
only). docs/extending.md, "A law in C++".
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from . import _core
from .safe_read import check_regular_file

ControllerError = _core.ControllerError

#: The suffix that marks a controller key's file as a C++ plugin (a versioned name such as
#: ``libfoo.so.1`` too).
PLUGIN_SUFFIX = ".so"
_PLUGIN_NAME = re.compile(r"\.so(\.\d+)*$")

_laws: dict[tuple[Path, str], PluginLaw] = {}


def get_include() -> str:
    """The directory of the controller interface's headers (``control/plugin.hpp`` and what
    it includes), for ``-I``: the installed copy in the package, or in a source checkout
    (an editable install) the source tree's ``cpp/``."""
    here = Path(__file__).resolve().parent
    for root in (here / "include", here.parent / "cpp"):
        if (root / "control" / "plugin.hpp").is_file():
            return str(root)
    raise RuntimeError(
        "pyquad: the controller headers are missing (expected pyquad/include/control/"
        "plugin.hpp); reinstall quadbench"
    )


def is_plugin_ref(where: str) -> bool:
    """True if a controller key's part before ':' names a plugin file (``law.so``,
    ``law.so.1``)."""
    return _PLUGIN_NAME.search(where) is not None


class PluginLaw:
    """One law of a C++ plugin: its name (``name``), parameters (``params``, as a Python
    law's: (name, lower, upper)), example gains (``defaults``, or None), ``description``,
    the resolved ``path`` and ``key`` (``"path:NAME"``), and ``engine``, the
    ``_core.PluginController`` the engine flies. Instances are shared per (file, name);
    they pickle as their key."""

    def __init__(self, engine: Any) -> None:
        self.engine = engine
        self.name: str = engine.label
        self.description: str = engine.description
        self.path = Path(engine.path)
        self.params: list[tuple[str, float, float]] = list(engine.params)
        self.defaults: list[float] | None = engine.defaults
        self.key = f"{self.path}:{self.name}"

    def __repr__(self) -> str:
        return f"PluginLaw({self.key!r})"

    def __reduce__(self) -> tuple[Any, tuple[str]]:
        return (load_plugin_law, (self.key,))


def _load_laws(path: Path) -> list[Any]:
    try:
        regular = check_regular_file(path, "plugin file")  # a directory, FIFO: never opened
    except ValueError as exc:
        raise ControllerError(f"controller: {exc}") from None
    if not regular:
        raise ControllerError(f"controller: no such plugin file {str(path)!r}")
    resolved = path.resolve()
    try:
        with open(resolved, "rb") as f:
            f.read(1)
    except OSError as exc:
        raise ControllerError(
            f"controller: plugin {str(resolved)!r}: cannot read it ({exc.strerror})"
        ) from None
    return list(_core.load_plugin(str(resolved)))


def load_plugin_law(ref: str) -> PluginLaw:
    """The law named by ``"path/to/law.so:NAME"``, loaded and checked (ControllerError)."""
    where, sep, name = ref.rpartition(":")
    if not sep or not where or not name:
        raise ControllerError(f"controller: {ref!r} must be 'path/to/law.so:NAME'")
    path = Path(where)
    cached = _laws.get((path.resolve(), name))
    if cached is not None:
        return cached
    laws = _load_laws(path)
    for engine in laws:
        _laws.setdefault((Path(engine.path), engine.label), PluginLaw(engine))
    found = _laws.get((path.resolve(), name))
    if found is None:
        names = ", ".join(e.label for e in laws)
        raise ControllerError(
            f"controller: plugin {str(path.resolve())!r} has no law {name!r}; it has: {names}"
        )
    return found


__all__ = ["PLUGIN_SUFFIX", "PluginLaw", "get_include", "is_plugin_ref", "load_plugin_law"]

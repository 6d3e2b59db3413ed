"""Control laws written in Python, flown by the C++ simulator.

A Python law is a class with a parameter spec and an ``update`` method::

    class PD:
        name = "pd"                          # optional; default: the class name, lowercased
        params = [("x.kp", 0.0, 50.0), ...]  # (name, lower, upper) per gain, in gains order
        defaults = [...]                     # optional: example gains, in params order

        def __init__(self, gains): ...       # gains: 1-D float64 array in params order

        def update(self, t, state, reference):
            # state: (12,) measured state; reference: (3, 4), rows value, first and second
            # derivative, columns x, y, z, psi. Return U1..U4, or U1..U4, phi_d, theta_d.
            ...

The engine instantiates the class once per run and calls ``update`` once per control step,
taking the GIL only for that call. ``update`` must return 4 (or 6) finite real numbers: a
tuple, list or 1-D array of ints, floats or NumPy numbers, never strings, booleans or None.
A law that raises (any BaseException but KeyboardInterrupt: ``sys.exit`` and
``GeneratorExit`` included, in ``update``, its constructor or at import of its file),
returns anything else or a non-finite value stops the run with :class:`ControllerError`
naming the law, the time and the value (:func:`python_controller` wraps the class so). When
``update`` returns only U1..U4, the ITSE's attitude terms use the reference's own attitude:
Eq. 10 applied to the reference acceleration (ux, uy, uz = acc_d), tilt-limited.

A class with ``compiled = True`` gives a function ``step(t, state, reference, gains, memory,
out)`` in place of ``update`` and is flown as native code compiled with Numba
(:mod:`pyquad.jit`).

Everywhere pyquad takes a controller it accepts a built-in name (``"bsc"``), a key string
(``"package.module:Class"`` or ``"path/to/file.py:Class"``) or the class itself, and a law
in a C++ plugin as ``"path/to/law.so:NAME"`` (:mod:`pyquad.plugins`).
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import math
import numbers
import re
import reprlib
import sys
from pathlib import Path
from typing import Any, Union

import numpy as np

from . import _core
from .jit import check_compiled_class, compile_law, interpreted, is_compiled_law
from .plugins import PluginLaw, is_plugin_ref, load_plugin_law
from .safe_read import check_regular_file

ControllerError = _core.ControllerError

#: A controller argument: a built-in name, a "module:Class" / "file.py:Class" / "law.so:NAME"
#: key, a class, or a plugin's law.
ControllerLike = Union[str, type, PluginLaw]

_LABEL = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
_FILE_MODULE_PREFIX = "_quadbench_law_"
_file_modules: dict[Path, Any] = {}
_python_controllers: dict[type, Any] = {}  # class -> its _core.PythonController


def builtin_names() -> tuple[str, ...]:
    """The registry's controllers (the paper's five, then geo)."""
    return tuple(_core.controller_names())


def _load_file(path: Path) -> Any:
    """The module of a Python file, executed once per process (cached by resolved path)."""
    try:
        regular = check_regular_file(path, "controller file")  # the path as given, named
    except ValueError as exc:  # a FIFO, device or directory: never read, never blocks
        raise ControllerError(f"controller: {exc}") from None
    path = path.resolve()
    if path in _file_modules:
        return _file_modules[path]
    if not regular:
        raise ControllerError(f"controller: no such file {str(path)!r}")
    digest = hashlib.sha1(str(path).encode()).hexdigest()[:12]
    stem = re.sub(r"\W", "_", path.stem)
    name = f"{_FILE_MODULE_PREFIX}{stem}_{digest}"
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ControllerError(f"controller: cannot load {str(path)!r} as a Python file")
    module = importlib.util.module_from_spec(spec)
    # Registered so that the module's classes are picklable and found again by name.
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except KeyboardInterrupt:
        del sys.modules[name]
        raise
    except BaseException as exc:  # SystemExit and GeneratorExit too: a law may not exit
        del sys.modules[name]
        raise ControllerError(
            f"controller: importing {str(path)!r} raised {type(exc).__name__}: {exc}"
        ) from exc
    _file_modules[path] = module
    return module


def _is_file_ref(where: str) -> bool:
    return where.endswith(".py") or "/" in where or "\\" in where


def load_controller(ref: str) -> type | PluginLaw:
    """The class named by ``"path/to/file.py:Class"`` or ``"package.module:Class"``, validated,
    or the law of a C++ plugin named by ``"path/to/law.so:NAME"``."""
    if not isinstance(ref, str) or ":" not in ref:
        raise ControllerError(
            f"controller: unknown name {ref!r}; allowed: {', '.join(builtin_names())}, a "
            "Python law as 'path/to/file.py:Class' or 'package.module:Class', or a C++ "
            "plugin's law as 'path/to/law.so:NAME'"
        )
    where, _, qualname = ref.rpartition(":")
    if is_plugin_ref(where):
        return load_plugin_law(ref)
    if not where or not qualname:
        raise ControllerError(f"controller: {ref!r} must be 'file.py:Class' or 'module:Class'")
    if _is_file_ref(where):
        module = _load_file(Path(where))
    else:
        try:
            module = importlib.import_module(where)
        except KeyboardInterrupt:
            raise
        except BaseException as exc:  # SystemExit and GeneratorExit too
            raise ControllerError(
                f"controller: cannot import module {where!r} ({type(exc).__name__}: {exc})"
            ) from exc
    obj: Any = module
    for part in qualname.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise ControllerError(
                f"controller: {where!r} has no class {qualname!r} (from {ref!r})"
            ) from None
    return check_controller_class(obj)


def _label_of(cls: type | PluginLaw) -> Any:
    if isinstance(cls, PluginLaw):
        return cls.name
    return getattr(cls, "name", cls.__name__.lower())


def check_controller_class(cls: Any) -> type:
    """``cls`` if it is a valid Python law class; else ControllerError saying what is wrong."""
    if not isinstance(cls, type):
        raise ControllerError(f"controller: expected a class, got {cls!r}")
    who = f"controller class {cls.__qualname__}"
    label = _label_of(cls)
    if not isinstance(label, str) or not _LABEL.match(label):
        raise ControllerError(
            f"{who}: name {label!r} is not allowed; allowed: letters, digits, '_', '.', '-'"
        )
    if label in builtin_names():
        raise ControllerError(f"{who}: name {label!r} is a built-in controller's; choose another")
    params = getattr(cls, "params", None)
    if isinstance(params, (str, bytes)) or not hasattr(params, "__len__") or not len(params):
        raise ControllerError(
            f"{who}: params must be a non-empty sequence of (name, lower, upper), got {params!r}"
        )
    seen: set[str] = set()
    for i, entry in enumerate(params):
        if not isinstance(entry, (tuple, list)) or len(entry) != 3:
            raise ControllerError(f"{who}: params[{i}] must be (name, lower, upper), got {entry!r}")
        name, lower, upper = entry
        if not isinstance(name, str) or not name:
            raise ControllerError(f"{who}: params[{i}] name must be a non-empty string: {name!r}")
        if name in seen:
            raise ControllerError(f"{who}: parameter {name!r} is declared twice")
        seen.add(name)
        for what, v in (("lower", lower), ("upper", upper)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ControllerError(f"{who}: {name} {what} bound {v!r} is not a finite number")
        if lower > upper:
            raise ControllerError(f"{who}: {name} has lower {lower!r} > upper {upper!r}")
    if is_compiled_law(cls):
        check_compiled_class(cls, who)
    elif not callable(getattr(cls, "update", None)):
        raise ControllerError(f"{who}: it has no update(t, state, reference) method")
    return cls


def resolve_controller(ctrl: ControllerLike) -> str | type | PluginLaw:
    """A built-in name as is, the validated class of a key string or class, or a plugin's
    law (:class:`pyquad.plugins.PluginLaw`)."""
    if isinstance(ctrl, str):
        if ctrl in builtin_names():
            return ctrl
        return load_controller(ctrl)
    if isinstance(ctrl, PluginLaw):
        return ctrl
    return check_controller_class(ctrl)


def controller_label(ctrl: ControllerLike) -> str:
    """Short name for directories, tables and gains files: a built-in name or the class's name."""
    c = resolve_controller(ctrl)
    return c if isinstance(c, str) else _label_of(c)


def controller_key(ctrl: ControllerLike) -> str:
    """A string that resolves to the same controller in another process.

    A built-in name; ``"module:Class"`` for a class importable by its module's name; else
    the absolute ``"file.py:Class"`` it was defined in.
    """
    c = resolve_controller(ctrl)
    if isinstance(c, str):
        return c
    if isinstance(c, PluginLaw):
        return c.key
    qualname = c.__qualname__
    if "<locals>" in qualname:
        raise ControllerError(
            f"controller class {qualname}: defined inside a function, so no other process can "
            "find it; define it at a module's top level"
        )
    module_name = c.__module__
    module = sys.modules.get(module_name)
    is_file_module = module_name.startswith(_FILE_MODULE_PREFIX) or module_name == "__main__"
    if not is_file_module:
        try:
            found: Any = importlib.import_module(module_name)
            for part in qualname.split("."):
                found = getattr(found, part)
            if found is c:
                return f"{module_name}:{qualname}"
        except Exception:  # not importable by name here: fall back to its file
            pass
    path = getattr(module, "__file__", None)
    if not path:
        raise ControllerError(
            f"controller class {qualname}: its module {module_name!r} has no file, so no other "
            "process can find it; define it in a .py file or an importable module"
        )
    return f"{Path(path).resolve()}:{qualname}"


def python_controller(cls: type) -> Any:
    """The engine's wrapper of a validated class (``_core.PythonController``), cached."""
    pc = _python_controllers.get(cls)
    if pc is None:
        check_controller_class(cls)
        names = [p[0] for p in cls.params]
        lower = [float(p[1]) for p in cls.params]
        upper = [float(p[2]) for p in cls.params]
        label = controller_label(cls)
        native = compile_law(cls, label) if is_compiled_law(cls) else None
        if native is not None:  # flown natively: no GIL, no Python frame per step
            address, owner = native
            memory, outputs = int(getattr(cls, "memory_size", 0)), int(getattr(cls, "outputs", 4))
            pc = _core.PythonController(label, names, lower, upper, owner, address, memory, outputs)
        else:
            law = interpreted(cls) if is_compiled_law(cls) else cls
            pc = _core.PythonController(label, names, lower, upper, _Guarded(law))
        _python_controllers[cls] = pc
    return pc


def engine_controller(ctrl: ControllerLike) -> Any:
    """What ``_core.simulate`` / ``evaluate`` take: a built-in name, a PythonController or a
    PluginController."""
    c = resolve_controller(ctrl)
    if isinstance(c, PluginLaw):
        return c.engine
    return c if isinstance(c, str) else python_controller(c)


# --- The contract of a law's run, enforced around the class the engine flies -------------

_OUTPUT_NAMES = ("U1", "U2", "U3", "U4", "phi_d", "theta_d")
_FAST_TYPES = frozenset({float, int, np.float64})
_PLAIN_SEQUENCES = frozenset({tuple, list})
_short = reprlib.Repr()
_short.maxlist = _short.maxtuple = 6
_short.maxstring = _short.maxother = 40


class LawBaseException(Exception):
    """A BaseException other than KeyboardInterrupt (``SystemExit`` from ``sys.exit``,
    ``GeneratorExit``, a user's subclass) raised by a Python law, carried as an Exception so
    that the engine stops the run with ControllerError; its ``__cause__`` is the original.
    Each original type gets a subclass of its own name, so the error reads
    "update raised SystemExit: 0"."""


_escaped_types: dict[type, type] = {}


def _escaped(exc: BaseException) -> LawBaseException:
    kind = type(exc)
    sub = _escaped_types.get(kind)
    if sub is None:
        sub = type(kind.__name__, (LawBaseException,), {"__module__": __name__})
        _escaped_types[kind] = sub
    out = sub(*exc.args) if isinstance(exc, SystemExit) else sub(str(exc))
    out.__cause__ = exc
    return out


def _is_real(v: Any) -> bool:
    """A real number the engine may take: int, float, Fraction, NumPy integer or floating
    (0-d arrays of those too); not bool, numpy.bool_, str, None or a container."""
    if isinstance(v, np.ndarray):
        return v.ndim == 0 and v.dtype.kind in "iuf"
    return isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_))


class _Refused:
    """What a law's bad return value is handed to the engine as: not convertible to an
    array, so the engine refuses it ("update must return 4 numbers ... got <this repr>")."""

    __slots__ = ("text",)

    def __init__(self, value: Any, why: str) -> None:
        self.text = " ".join(f"{_short.repr(value)} ({why})".split())  # one line

    def __repr__(self) -> str:
        return self.text


def check_output(out: Any) -> Any:
    """``out`` if a law's ``update`` result is made of real numbers (its size and
    finiteness are the engine's checks), else a value the engine refuses, whose repr
    says which element is not a real number."""
    kind = type(out)
    if kind is tuple or kind is list:
        if _FAST_TYPES.issuperset(map(type, out)):
            return out
    elif kind is np.ndarray:
        if out.ndim != 1:
            return _Refused(out, f"an array of shape {out.shape}, not of 4 or 6 numbers")
        if out.dtype.kind in "iuf":
            return out
        if out.dtype.kind != "O":  # an object array's elements are checked one by one
            return _Refused(out, f"an array of dtype {out.dtype}, not of real numbers")
    elif isinstance(out, (str, bytes, dict, set, frozenset)) or not hasattr(out, "__len__"):
        return _Refused(out, f"a {kind.__name__}, not a sequence of real numbers")
    try:
        n = len(out)
        items = list(out) if n <= len(_OUTPUT_NAMES) else None
    except Exception:
        return _Refused(out, f"a {kind.__name__} that cannot be iterated")
    if items is None:  # too long: the engine says so; never copied
        return _Refused(out, f"{n} values")
    for i, v in enumerate(items):
        if not _is_real(v):
            name = _OUTPUT_NAMES[i] if i < len(_OUTPUT_NAMES) else f"element {i}"
            return _Refused(out, f"{name} is a {type(v).__name__}, not a real number")
    # A plain list of the numbers: the engine never calls into a law's own container.
    return out if kind in _PLAIN_SEQUENCES or kind is np.ndarray else items


class _Guarded:
    """What the engine instantiates in place of a law's class: ``cls(gains)`` and its
    ``update`` with any BaseException but KeyboardInterrupt turned into LawBaseException
    (so the run stops with ControllerError, never exits the process) and the result
    checked by :func:`check_output`."""

    __slots__ = ("cls",)

    def __init__(self, cls: type) -> None:
        self.cls = cls

    def __call__(self, gains: np.ndarray) -> Any:
        try:
            instance = self.cls(gains)
            raw = instance.update
        except (Exception, KeyboardInterrupt):
            raise
        except BaseException as exc:
            raise _escaped(exc) from exc
        return _GuardedRun(instance, raw)


class _GuardedRun:
    __slots__ = ("instance", "update")

    def __init__(self, instance: Any, raw: Any) -> None:
        self.instance = instance

        def update(t: float, state: np.ndarray, reference: np.ndarray) -> Any:
            try:
                out = raw(t, state, reference)
                if type(out) in _PLAIN_SEQUENCES and _FAST_TYPES.issuperset(map(type, out)):
                    return out  # the common case, checked inline: this runs once per step
                return check_output(out)  # may run the law's own __len__, __iter__, __repr__
            except (Exception, KeyboardInterrupt):
                raise
            except BaseException as exc:
                raise _escaped(exc) from exc

        self.update = update


__all__ = [
    "ControllerError",
    "ControllerLike",
    "LawBaseException",
    "PluginLaw",
    "check_output",
    "check_controller_class",
    "controller_key",
    "controller_label",
    "engine_controller",
    "load_controller",
    "resolve_controller",
]

"""Python laws compiled with Numba, flown at engine speed with no GIL and no Python frame.

A compiled law is a class like any Python law (``name``, ``params``, ``defaults``) that
sets ``compiled = True`` and gives, in place of ``update``, a plain function::

    class PD:
        name = "pd_jit"
        params = [...]                 # (name, lower, upper) per gain, as for any law
        compiled = True                # fly step as native code (Numba)
        memory_size = 0                # optional: doubles of memory, zeroed at each run's start
        outputs = 6                    # optional: 4 (U1..U4, the default) or 6 (and phi_d, theta_d)
        interpreted_fallback = False   # optional: True runs step interpreted if Numba cannot

        @staticmethod
        def step(t, state, reference, gains, memory, out):
            # t: float (s); state: (12,) measured state; reference: (3, 4) as for update;
            # gains: (p,) in params order; memory: (memory_size,), the law's own, kept
            # between steps; out: (6,), write U1..U4 (and phi_d, theta_d when outputs = 6).
            ...

Every array is float64 and C-contiguous; ``step`` returns nothing. The engine compiles it
once per process (``numba.njit(cache=True)``, so later processes read Numba's on-disk cache)
and calls it through a ``numba.cfunc`` wrapper. ``out`` is NaN before each call: a slot the
law does not write, NaN or inf stops the run with ControllerError naming the law, the time
and the value, as for any Python law; an exception raised in ``step`` stops it too.

A law Numba cannot compile (or Numba missing) raises ControllerError naming the law and
Numba's reason, the offending line included - unless the class sets
``interpreted_fallback = True``: then it runs interpreted (``step`` over NumPy arrays,
once per step with the GIL) after a :class:`JitFallbackWarning` giving the same reason.
:func:`interpreted` gives that interpreted twin explicitly.
"""

from __future__ import annotations

import inspect
import re
import warnings
from typing import Any

import numpy as np

from . import _core

ControllerError = _core.ControllerError

_STEP_ARGS = ("t", "state", "reference", "gains", "memory", "out")
_ANSI = re.compile(r"\x1b\[[0-9;]*m")
_MAX_REASON = 1500
_compiled: dict[type, tuple[int, Any]] = {}  # class -> (address, the cfunc owning it)
_interpreted: dict[type, type] = {}


class JitFallbackWarning(UserWarning):
    """A compiled law that Numba could not compile runs interpreted (its
    ``interpreted_fallback = True``)."""


def is_compiled_law(cls: Any) -> bool:
    """Whether ``cls`` declares the compiled form (``compiled = True``)."""
    return isinstance(cls, type) and getattr(cls, "compiled", False) is True


def _step_of(cls: type) -> Any:
    return getattr(cls, "step", None)


def _python_function(step: Any) -> Any:
    """The plain Python function of ``step`` (a Numba dispatcher's ``py_func``)."""
    return getattr(step, "py_func", step)


def check_compiled_class(cls: type, who: str) -> None:
    """ControllerError saying what is wrong with a compiled law's declarations."""
    fn = _python_function(_step_of(cls))
    if not inspect.isfunction(fn):
        raise ControllerError(
            f"{who}: compiled = True needs a function step(t, state, reference, gains, memory, "
            f"out) (a @staticmethod), got {fn!r}"
        )
    try:
        args = tuple(inspect.signature(fn).parameters)
    except (TypeError, ValueError):
        args = ()
    if len(args) != len(_STEP_ARGS):
        raise ControllerError(
            f"{who}: step must take 6 arguments (t, state, reference, gains, memory, out), "
            f"takes {args!r}"
        )
    memory = getattr(cls, "memory_size", 0)
    if isinstance(memory, bool) or not isinstance(memory, int) or not 0 <= memory <= 1_000_000:
        raise ControllerError(f"{who}: memory_size must be an int from 0 to 1000000: {memory!r}")
    outputs = getattr(cls, "outputs", 4)
    if isinstance(outputs, bool) or outputs not in (4, 6):
        raise ControllerError(f"{who}: outputs must be 4 (U1..U4) or 6 (and phi_d, theta_d)")
    fallback = getattr(cls, "interpreted_fallback", False)
    if not isinstance(fallback, bool):
        raise ControllerError(f"{who}: interpreted_fallback must be True or False: {fallback!r}")


def _reason(exc: BaseException) -> str:
    """Numba's message, short: its first two lines and the source it quotes (the last
    'File "...", line N:' block, the offending line and its caret)."""
    lines = [ln for ln in _ANSI.sub("", str(exc)).splitlines() if ln.strip()]
    quoted = [i for i, ln in enumerate(lines) if ln.lstrip().startswith('File "')]
    if quoted and quoted[-1] > 2:
        block = [ln for ln in lines[quoted[-1] :] if not ln.startswith("During: Pass")]
        lines = lines[:2] + ["..."] + block
    text = "\n".join(lines)
    if len(text) > _MAX_REASON:
        text = text[:_MAX_REASON] + " ..."
    return f"{type(exc).__name__}: {text}"


def _compile(cls: type) -> tuple[int, Any]:
    """The address of a law's native step and the object that owns it (cached per class)."""
    found = _compiled.get(cls)
    if found is None:
        from . import jit_native  # imports numba: only when a compiled law is flown

        owner = jit_native.compile_step(_step_of(cls))
        found = (int(owner.address), owner)
        _compiled[cls] = found
    return found


def compile_law(cls: type, label: str) -> tuple[int, Any] | None:
    """``(address, owner)`` of a compiled law's native step, or None when Numba cannot
    compile it and the law asks for ``interpreted_fallback``; else ControllerError naming
    the law and Numba's reason."""
    try:
        return _compile(cls)
    except ImportError as exc:
        why = f"numba is not installed ({exc}); install it: pip install 'quadbench[jit]'"
    except Exception as exc:  # Numba's TypingError, UnsupportedError, LoweringError ...
        why = f"Numba cannot compile {cls.__qualname__}.step: {_reason(exc)}"
    if getattr(cls, "interpreted_fallback", False):
        warnings.warn(
            f"controller {label!r}: {why}; running it interpreted (interpreted_fallback)",
            JitFallbackWarning,
            stacklevel=3,
        )
        return None
    raise ControllerError(
        f"controller {label!r}: {why}\n(set interpreted_fallback = True on the class to run "
        "it interpreted instead)"
    )


def interpreted(cls: type) -> type:
    """The interpreted twin of a compiled law: a Python law (``update``) running its
    ``step`` over NumPy arrays, same name, parameters and outputs (for this process only:
    other processes get the compiled law from its key)."""
    twin = _interpreted.get(cls)
    if twin is not None:
        return twin
    step = _python_function(_step_of(cls))
    memory_size = int(getattr(cls, "memory_size", 0))
    n_out = int(getattr(cls, "outputs", 4))

    def __init__(self: Any, gains: np.ndarray) -> None:
        self.gains = np.array(gains, dtype=np.float64)
        self.memory = np.zeros(memory_size)

    def update(self: Any, t: float, state: np.ndarray, reference: np.ndarray) -> np.ndarray:
        out = np.full(6, np.nan)
        step(t, state.copy(), reference.copy(), self.gains, self.memory, out)
        return out[:n_out]

    attrs = {
        "name": getattr(cls, "name", cls.__name__.lower()),
        "params": cls.params,
        "__init__": __init__,
        "update": update,
        "__module__": cls.__module__,
        "__qualname__": f"{cls.__qualname__}.interpreted",
    }
    if hasattr(cls, "defaults"):
        attrs["defaults"] = cls.defaults
    twin = type(cls.__name__, (), attrs)
    _interpreted[cls] = twin
    return twin


__all__ = [
    "JitFallbackWarning",
    "check_compiled_class",
    "compile_law",
    "interpreted",
    "is_compiled_law",
]

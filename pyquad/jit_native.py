"""The Numba side of compiled laws (:mod:`pyquad.jit`): a law's ``step`` jitted for its
one signature, and the C-callable wrapper the engine calls. Imports numba; imported only
when a compiled law is first flown."""

from __future__ import annotations

import hashlib
import warnings
from typing import Any

import numba
from numba import carray, types

_PTR = types.CPointer(types.float64)
#: The engine's view: int32 (t, state*, reference*, gains*, n_gains, memory*, n_memory, out*).
NATIVE_SIGNATURE = types.int32(
    types.float64, _PTR, _PTR, _PTR, types.int64, _PTR, types.int64, _PTR
)
#: The law's view: step(t, state (12,), reference (3, 4), gains, memory, out (6,)) -> None.
STEP_SIGNATURE = types.void(
    types.float64,
    types.float64[::1],
    types.float64[:, ::1],
    types.float64[::1],
    types.float64[::1],
    types.float64[::1],
)


def _wrapper(jitted: Any) -> Any:
    def native(t, state, reference, gains, n_gains, memory, n_memory, out):  # pragma: no cover
        try:
            jitted(
                t,
                carray(state, 12),
                carray(reference, (3, 4)),
                carray(gains, n_gains),
                carray(memory, n_memory),
                carray(out, 6),
            )
        except Exception:
            return 1
        return 0

    return native


_jitted: dict[Any, Any] = {}  # a law's step function -> its dispatcher


def _stable_identity(jitted: Any) -> bool:
    """Give the dispatcher an identity that is the same in every process: the wrapper's
    on-disk cache is keyed on it (Numba hashes a closure's contents, and a dispatcher
    pickles with a random per-process id otherwise). False if it already has one."""
    fn = jitted.py_func
    code = fn.__code__
    text = repr((fn.__module__, fn.__qualname__, code.co_filename, code.co_firstlineno))
    digest = hashlib.sha256(text.encode() + code.co_code + repr(code.co_consts).encode())
    try:
        jitted._set_uuid(f"quadbench-jit-{digest.hexdigest()}")
    except (AssertionError, AttributeError):
        return False
    return True


def compile_step(step: Any) -> Any:
    """The ``numba.cfunc`` of a law's step (a function or a Numba dispatcher); Numba's
    errors (TypingError with the offending line, ...) propagate. Both parts ask for Numba's
    on-disk cache; where it cannot be written they are compiled anew in each process."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", numba.NumbaWarning)
        jitted = _jitted.get(step)
        if jitted is None:
            jitted = step if hasattr(step, "py_func") else numba.njit(cache=True)(step)
            jitted.compile(STEP_SIGNATURE)
            _jitted[step] = jitted
            _jitted[(step, "cacheable")] = _stable_identity(jitted)
        cache = _jitted[(step, "cacheable")]
        return numba.cfunc(NATIVE_SIGNATURE, cache=cache)(_wrapper(jitted))

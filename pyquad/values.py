"""What the engine face accepts as a number: real numbers (never booleans, complex numbers,
strings or None), seeds in the engine's range, and the size a recording may take."""

from __future__ import annotations

import math

import numpy as np

#: Largest recording ``simulate`` builds unless told otherwise (bytes; one control step
#: takes RECORDING_BYTES_PER_STEP in the engine and again in the returned arrays).
MAX_RECORDING_BYTES = 2 * 1024**3
RECORDING_BYTES_PER_STEP = 2 * 8 * (1 + 12 + 4 + 2 + 4 + 6 + 4)
SEED_MAX = 2**64 - 1
MAX_THREADS = 256  # the engine's bound (bindings/fly_rows.hpp)


def is_real(v: object) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(
        v, (bool, np.bool_)
    )


def real_number(name: str, value: object, allowed: str, *, finite: bool = True) -> float:
    """``value`` as a float if it is a real number (not a bool, complex or string)."""
    if not is_real(value) or math.isnan(value) or (finite and not math.isfinite(value)):
        raise ValueError(f"{name}: {value!r} is not allowed; allowed: {allowed}")
    return float(value)


def real_array(name: str, values: object, *, finite: bool = True) -> np.ndarray:
    """A float array of real numbers: booleans, complex numbers, strings, None and other
    objects are refused (numpy would convert "1.5" and True silently); with ``finite``,
    NaN and infinities too (without it they pass on to a check that names them better,
    e.g. the engine's bounds, which name the parameter)."""
    try:
        # Lists are read element by element: np.asarray would turn [1.0, True] into floats.
        raw = values if isinstance(values, np.ndarray) else np.asarray(values, dtype=object)
        if raw.dtype.kind == "O" and raw.size and all(is_real(v) for v in raw.flat):
            raw = np.asarray(values)
    except (TypeError, ValueError) as exc:  # ragged nesting
        raise ValueError(f"{name}: expected an array of numbers: {exc}") from None
    if raw.dtype.kind == "O":
        bad = next((v for v in raw.flat if not is_real(v)), None)
        if bad is not None:
            raise ValueError(f"{name}: {bad!r} is not a real number")
    elif raw.dtype.kind not in "iuf":
        what = {"b": "booleans", "c": "complex numbers", "U": "strings", "S": "bytes"}
        raise ValueError(
            f"{name}: expected real numbers, got {what.get(raw.dtype.kind, raw.dtype.name)}"
        )
    arr = raw.astype(float)
    bad_mask = ~np.isfinite(arr)
    if finite and np.any(bad_mask):
        where = tuple(int(i) for i in np.argwhere(bad_mask)[0])
        raise ValueError(
            f"{name}: entry {where if len(where) > 1 else where[0]} is {arr[where]!r}; "
            "allowed: finite numbers"
        )
    return arr


def whole_number(name: str, value: object, lo: int, hi: int | None, allowed: str) -> int:
    """``value`` as an int if it is an integer (not a bool) from ``lo`` to ``hi`` (None: no
    upper bound); else ValueError "NAME: VALUE is not allowed; allowed: ALLOWED"."""
    if (
        isinstance(value, (bool, np.bool_))
        or not isinstance(value, (int, np.integer))
        or not lo <= int(value)
        or (hi is not None and int(value) > hi)
    ):
        raise ValueError(f"{name}: {value!r} is not allowed; allowed: {allowed}")
    return int(value)


def seed_value(seed: int) -> int:
    """``seed`` as an int if it is an integer in 0 .. 2**64 - 1 (ValueError otherwise)."""
    return whole_number("seed", seed, 0, SEED_MAX, "an integer >= 0, < 2**64")


def thread_count(threads: int) -> int:
    """``threads`` as an int if it is an integer from 1 to MAX_THREADS (ValueError otherwise)."""
    return whole_number("threads", threads, 1, MAX_THREADS, f"an integer from 1 to {MAX_THREADS}")

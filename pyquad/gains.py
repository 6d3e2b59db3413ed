"""Gains files: JSON ``{"controller": "bsc", "gains": {"x.a1": 2.0, ...}}``.

The ``controller`` field holds the controller's label: a built-in name, or a Python
law's ``name`` (see ``pyquad.controllers``). A file for a Python law is read by passing
its class (or key string) as ``controller``: the file alone never names code to run.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path
from typing import Any, Union

import numpy as np

from .controllers import ControllerLike, controller_label, resolve_controller
from .engine import CONTROLLERS, GainsLike, gains_vector, param_spec
from .fileio import atomic_write_bytes
from .safe_read import MAX_GAINS_BYTES, read_json

PathLike = Union[str, Path]


def gains_dict(controller: ControllerLike, gains: GainsLike) -> dict[str, float]:
    """Gains as an ordered name -> value mapping."""
    vec = gains_vector(controller, gains)
    return {n: float(v) for n, v in zip(param_spec(controller).names, vec)}


def parse_gains(
    data: Any, source: str = "gains", controller: ControllerLike | None = None
) -> tuple[str, np.ndarray]:
    """(controller label, gains vector) from an already-parsed gains document.

    ``controller`` (a name, key or class) is required for a Python law's file and, when
    given, must be the controller the file names.
    """
    if not isinstance(data, dict) or "controller" not in data or "gains" not in data:
        raise ValueError(
            f"{source}: expected a JSON object with keys 'controller' and 'gains', "
            'e.g. {"controller": "bsc", "gains": {"x.a1": 2.0, ...}}'
        )
    named = data["controller"]
    if controller is not None:
        label = controller_label(controller)
        if named != label:
            raise ValueError(f"{source}: holds gains for {named!r}, not {label!r}")
        ctrl: ControllerLike = controller
    elif named in CONTROLLERS:
        ctrl = named
    else:
        raise ValueError(
            f"{source}: unknown controller {named!r}; allowed: {', '.join(CONTROLLERS)} "
            "(for a Python law, pass its class or key as controller)"
        )
    values = data["gains"]
    for name, v in values.items() if isinstance(values, dict) else ():
        if isinstance(v, int) and not isinstance(v, bool) and not _fits_a_double(v):
            raise ValueError(
                f"{source}: gains: {name} = an integer of {len(str(abs(v)))} digits is not "
                "allowed; allowed: a real number within its bounds"
            )
    try:  # every value a finite real within its bounds, named with the file
        return controller_label(ctrl), checked_gains(ctrl, values)
    except (ValueError, OverflowError) as exc:
        raise ValueError(f"{source}: {exc}") from None


def _fits_a_double(v: int) -> bool:
    try:
        float(v)
    except OverflowError:
        return False
    return True


def load_gains(path: PathLike, controller: ControllerLike | None = None) -> tuple[str, np.ndarray]:
    """Read a gains file; a clear ValueError if it is unreadable or malformed.

    Pass ``controller`` (class or key) to read a Python law's file; see ``parse_gains``.
    """
    p = Path(path)
    data = read_json(p, what="gains file", max_bytes=MAX_GAINS_BYTES)  # FileReadError
    return parse_gains(data, str(p), controller)


def checked_gains(controller: ControllerLike, gains: GainsLike) -> np.ndarray:
    """The gains vector, each value finite and within its bounds (the engine's own rule),
    or a ValueError naming the first parameter that is not."""
    g = gains_vector(controller, gains)
    spec = param_spec(controller)
    for name, v, lo, hi in zip(spec.names, g, spec.lower, spec.upper):
        if not lo <= v <= hi:  # NaN fails too
            raise ValueError(f"gains: {name} = {v!r} is outside its range [{lo:g}, {hi:g}]")
    return g


def gains_document(controller: ControllerLike, gains: GainsLike, **extra: Any) -> dict[str, Any]:
    """The JSON document for a gains file; ``extra`` keys (e.g. provenance) are kept."""
    doc: dict[str, Any] = {
        "controller": controller_label(controller),
        "gains": gains_dict(controller, checked_gains(controller, gains)),
    }
    doc.update(extra)
    return doc


def save_gains(path: PathLike, controller: ControllerLike, gains: GainsLike, **extra: Any) -> Path:
    """Write a gains file atomically (temp file, then rename); only valid gains (finite,
    within bounds) and strict JSON are written, and nothing is left behind on failure."""
    p = Path(path)
    try:
        text = json.dumps(gains_document(controller, gains, **extra), indent=2, allow_nan=False)
    except ValueError as exc:
        raise ValueError(f"{p}: {exc}") from None
    p.parent.mkdir(parents=True, exist_ok=True)
    # A temporary name of this process's own (.NAME.PID.tmp), removed by the next write if
    # this process is killed before the rename.
    return atomic_write_bytes(p, (text + "\n").encode())


def example_gains(controller: ControllerLike) -> np.ndarray:
    """Hand-chosen gains that track the spiral stably (nominal).

    Built-in controllers: the files shipped with the package. A Python law: its class's
    ``defaults`` (in ``params`` order), checked against its bounds.
    """
    c = resolve_controller(controller)
    if isinstance(c, str):
        ref = Path(str(resources.files("pyquad") / "data" / "example_gains" / f"{c}.json"))
        doc = read_json(ref, what="example gains file", max_bytes=MAX_GAINS_BYTES)
        return parse_gains(doc, f"example gains for {c}")[1]
    label = controller_label(c)
    defaults = getattr(c, "defaults", None)
    if defaults is None:
        raise ValueError(f"controller {label!r}: the class defines no defaults (example gains)")
    g = gains_vector(c, defaults)
    spec = param_spec(c)
    bad = [n for n, v, lo, hi in zip(spec.names, g, spec.lower, spec.upper) if not lo <= v <= hi]
    if bad:
        raise ValueError(f"controller {label!r}: defaults outside their bounds: {', '.join(bad)}")
    return g

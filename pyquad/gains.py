"""Gains files: JSON ``{"controller": "bsc", "gains": {"x.a1": 2.0, ...}}``."""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path
from typing import Any, Union

import numpy as np

from .engine import CONTROLLERS, GainsLike, gains_vector, param_spec

PathLike = Union[str, Path]


def gains_dict(controller: str, gains: GainsLike) -> dict[str, float]:
    """Gains as an ordered name -> value mapping."""
    vec = gains_vector(controller, gains)
    return {n: float(v) for n, v in zip(param_spec(controller).names, vec)}


def parse_gains(data: Any, source: str = "gains") -> tuple[str, np.ndarray]:
    """(controller, gains vector) from an already-parsed gains document."""
    if not isinstance(data, dict) or "controller" not in data or "gains" not in data:
        raise ValueError(
            f"{source}: expected a JSON object with keys 'controller' and 'gains', "
            'e.g. {"controller": "bsc", "gains": {"x.a1": 2.0, ...}}'
        )
    controller = data["controller"]
    if controller not in CONTROLLERS:
        raise ValueError(
            f"{source}: unknown controller {controller!r}; allowed: {', '.join(CONTROLLERS)}"
        )
    try:
        return controller, gains_vector(controller, data["gains"])
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from exc


def load_gains(path: PathLike) -> tuple[str, np.ndarray]:
    """Read a gains file; a clear ValueError if it is unreadable or malformed."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise ValueError(f"{p}: cannot read gains file: {exc.strerror or exc}") from exc
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{p}: not valid JSON ({exc.msg} at line {exc.lineno})") from exc
    return parse_gains(data, str(p))


def gains_document(controller: str, gains: GainsLike, **extra: Any) -> dict[str, Any]:
    """The JSON document for a gains file; ``extra`` keys (e.g. provenance) are kept."""
    doc: dict[str, Any] = {"controller": controller, "gains": gains_dict(controller, gains)}
    doc.update(extra)
    return doc


def save_gains(path: PathLike, controller: str, gains: GainsLike, **extra: Any) -> Path:
    """Write a gains file atomically (temp file, then rename)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(p.name + ".tmp")
    tmp.write_text(json.dumps(gains_document(controller, gains, **extra), indent=2) + "\n")
    tmp.replace(p)
    return p


def example_gains(controller: str) -> np.ndarray:
    """Hand-chosen gains shipped with the package that track the spiral stably (nominal)."""
    if controller not in CONTROLLERS:
        raise ValueError(
            f"controller: unknown name {controller!r}; allowed: {', '.join(CONTROLLERS)}"
        )
    ref = resources.files("pyquad") / "data" / "example_gains" / f"{controller}.json"
    return parse_gains(json.loads(ref.read_text()), f"example gains for {controller}")[1]

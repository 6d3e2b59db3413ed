"""A Python law that flies like examples/pd.py and records what it is shown."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

_spec = importlib.util.spec_from_file_location(
    "_example_pd", Path(__file__).parents[2] / "examples" / "pd.py"
)
_pd = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_pd)


class Spy(_pd.PD):
    """The example PD law; every state it is given is kept in ``Spy.seen`` (class-wide,
    since the engine builds the instance)."""

    name = "spy"
    seen: list[np.ndarray] = []

    def update(self, t, state, reference):
        Spy.seen.append(np.array(state))
        return super().update(t, state, reference)

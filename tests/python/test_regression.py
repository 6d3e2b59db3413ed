"""Committed reference runs catch unintended changes to the engine's numbers.

Regenerate after an intended model change (and say why in the commit):
    python tests/python/test_regression.py --regenerate
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import pyquad

DATA = Path(__file__).with_name("data") / "reference_runs.npz"
EVERY = 250  # keep one control step in 250: 80 rows a run


def _runs() -> dict[str, np.ndarray]:
    out = {}
    for ctrl in pyquad.CONTROLLERS:
        for scenario in pyquad.SCENARIOS:
            res = pyquad.simulate(ctrl, pyquad.example_gains(ctrl), scenario, seed=5)
            key = f"{ctrl}_{scenario}"
            out[f"{key}_state"] = res.state[::EVERY]
            out[f"{key}_U"] = res.U[::EVERY]
            out[f"{key}_gains"] = res.gains
            out[f"{key}_itse"] = np.array(res.itse)
    return out


@pytest.mark.parametrize("ctrl", pyquad.CONTROLLERS)
@pytest.mark.parametrize("scenario", pyquad.SCENARIOS)
def test_matches_committed_reference_run(ctrl, scenario):
    ref = np.load(DATA, allow_pickle=False)
    key = f"{ctrl}_{scenario}"
    gains = ref[f"{key}_gains"]
    if not np.array_equal(gains, pyquad.example_gains(ctrl)):
        pytest.fail(f"example gains of {ctrl} changed: regenerate {DATA.name}")
    res = pyquad.simulate(ctrl, gains, scenario, seed=5)
    assert res.itse == pytest.approx(float(ref[f"{key}_itse"]), rel=1e-9)
    assert_allclose(res.state[::EVERY], ref[f"{key}_state"], rtol=1e-8, atol=1e-9)
    assert_allclose(res.U[::EVERY], ref[f"{key}_U"], rtol=1e-8, atol=1e-8)


if __name__ == "__main__" and "--regenerate" in sys.argv:
    DATA.parent.mkdir(exist_ok=True)
    np.savez_compressed(DATA, **_runs())
    print(f"wrote {DATA}")

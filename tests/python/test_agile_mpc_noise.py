"""What makes mpc lose the agile league's slow circle (docs/league.md, "At speed"): the
motion capture's velocity noise. The shipped agile gains (the median tuner seed's) on
copies of ``realistic-circle-2`` with one sensor setting changed: they hold the circle
with the velocity noise off and fail it with it on, whichever other noise is off. When
the agile league is re-run and mpc's gains change, this test and that paragraph are
re-checked together."""

from __future__ import annotations

from pathlib import Path

import pytest

import pyquad
from pyquad.gains_sets import load_one

SOURCE = Path(pyquad.__file__).parent / "data" / "scenarios" / "realistic-circle-2.toml"
SETTINGS = {
    "velocity": "velocity_noise = 0.02",
    "position": "position_noise = 0.0005",
    "attitude": "attitude_noise = 0.002",
    "rate": "rate_noise = 0.0055",
}


def _without(tmp_path: Path, noise: str | None) -> Path:
    """The slow circle's file with one sensor's noise set to 0 (None: as shipped)."""
    text = SOURCE.read_text()
    if noise is not None:
        line = SETTINGS[noise]
        assert text.count(line) == 1, f"{SOURCE.name} no longer has {line!r}"
        text = text.replace(line, line.split("=")[0] + "= 0.0")
    path = tmp_path / f"circle-2-{noise or 'shipped'}.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("seed", [0, 1])
def test_mpc_agile_gains_lose_the_slow_circle_to_the_velocity_noise(tmp_path, seed):
    gains = load_one("mpc", tuned="agile")
    status = {
        noise: pyquad.simulate("mpc", gains, _without(tmp_path, noise), seed=seed).status
        for noise in (None, *SETTINGS)
    }
    assert status[None] == "diverged"  # as shipped: the league's failed flights
    assert status["velocity"] == "ok"  # the velocity noise alone off: it holds
    assert status["position"] == status["attitude"] == status["rate"] == "diverged"

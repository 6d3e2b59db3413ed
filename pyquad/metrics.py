"""What tracking cost: actuator effort and attitude reached by one run.

The paper states no actuator limits, so a low ITSE can rest on thrust or rotor
speeds no real 5.2 kg vehicle has. These figures sit beside ITSE in every table
so that a reader sees it at a glance.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from . import _core
from .engine import PARAMS, SimResult

#: Thrust that holds the nominal vehicle in hover, m g (N).
HOVER_THRUST: float = PARAMS["m"] * PARAMS["g"]
#: Rotor speed at hover, sqrt(m g / (4 kt)) (rad/s), the scale for ``rotor_speed_ratio``.
HOVER_ROTOR_SPEED: float = math.sqrt(HOVER_THRUST / (4.0 * PARAMS["kt"]))


@dataclass(frozen=True)
class TrackingCost:
    """Effort of one run over the steps it ran. U1 in N, U2..U4 in N m, angles in degrees."""

    U_peak: tuple[float, float, float, float]  # max |Ui|
    U_rms: tuple[float, float, float, float]
    rotor_speed_peak: float  # rad/s, max over the four rotors
    tilt_peak_deg: float  # max of |phi| and |theta|
    thrust_to_weight: float  # peak U1 over the nominal hover thrust m g
    rotor_speed_ratio: float  # peak rotor speed over the hover rotor speed
    negative_thrust_time: float = 0.0  # s during which U needs some rotor's w^2 < 0

    def as_dict(self) -> dict:
        d = asdict(self)
        d["U_peak"] = list(self.U_peak)
        d["U_rms"] = list(self.U_rms)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> TrackingCost:
        return cls(
            U_peak=tuple(float(v) for v in d["U_peak"]),  # type: ignore[arg-type]
            U_rms=tuple(float(v) for v in d["U_rms"]),  # type: ignore[arg-type]
            rotor_speed_peak=float(d["rotor_speed_peak"]),
            tilt_peak_deg=float(d["tilt_peak_deg"]),
            thrust_to_weight=float(d["thrust_to_weight"]),
            rotor_speed_ratio=float(d["rotor_speed_ratio"]),
            negative_thrust_time=float(d.get("negative_thrust_time", 0.0)),
        )

    def __repr__(self) -> str:
        up = ", ".join(f"{v:.3g}" for v in self.U_peak)
        return (
            f"TrackingCost(peak |U| [{up}], peak rotor speed {self.rotor_speed_peak:.0f} rad/s "
            f"({self.rotor_speed_ratio:.2f}x hover), T/W {self.thrust_to_weight:.2f}, "
            f"tilt {self.tilt_peak_deg:.1f} deg, negative rotor thrust for "
            f"{self.negative_thrust_time:g} s)"
        )


def rotor_speeds_squared(U: np.ndarray) -> np.ndarray:
    """(n x 4) w_i^2 that produce U by the "+" mixing of SPEC (before any clipping)."""
    return _core.rotor_speeds_squared(np.asarray(U, dtype=float))


def tracking_cost(res: SimResult) -> TrackingCost:
    """Peak and RMS of U1..U4, peak rotor speed and peak tilt of a recorded run.

    Taken over the steps the run actually took (up to divergence for a diverged run);
    NaN throughout for a run with no steps.
    """
    if len(res.t) == 0:
        nan4 = (math.nan,) * 4
        return TrackingCost(
            nan4,
            nan4,
            math.nan,
            math.nan,
            math.nan,
            math.nan,  # type: ignore[arg-type]
            math.nan,
        )
    U = np.asarray(res.U, dtype=float)
    peak = np.max(np.abs(U), axis=0)
    rms = np.sqrt(np.mean(U**2, axis=0))
    w_peak = float(np.max(res.rotor_speeds))
    return TrackingCost(
        U_peak=tuple(float(v) for v in peak),  # type: ignore[arg-type]
        U_rms=tuple(float(v) for v in rms),  # type: ignore[arg-type]
        rotor_speed_peak=w_peak,
        tilt_peak_deg=float(np.degrees(np.max(np.abs(res.state[:, 3:5])))),
        thrust_to_weight=float(peak[0] / HOVER_THRUST),
        rotor_speed_ratio=w_peak / HOVER_ROTOR_SPEED,
        negative_thrust_time=_negative_time(res),
    )


def _negative_time(res: SimResult) -> float:
    # Where U asks a rotor for negative thrust, no real (fixed-pitch) rotor delivers it; the
    # paper's model applies U regardless. A small relative tolerance ignores round-off.
    w2 = rotor_speeds_squared(np.asarray(res.U, dtype=float))
    tol = 1e-9 * np.max(np.abs(w2), axis=1, initial=1.0)
    steps = int(np.sum(np.any(w2 < -tol[:, None], axis=1)))
    dt = float(res.t[1] - res.t[0]) if len(res.t) > 1 else 0.0
    return steps * dt


def verdict(status: str, itse: float, t_end: float, reason: str, digits: int = 4) -> str:
    """ITSE as a table reads it: the number, or "unstable (t = 3.2 s, |phi| reached pi/2)"."""
    if status == "diverged":
        why = f", {reason}" if reason else ""
        return f"unstable (t = {t_end:.3g} s{why})"
    if status == "abandoned":
        return f"> {itse:.{digits}g} (abandoned at t = {t_end:.3g} s)"
    return f"{itse:.{digits}g}"

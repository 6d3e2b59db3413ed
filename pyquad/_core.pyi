"""Type stub of the compiled engine module (bindings/)."""

from typing import Any

import numpy as np
import numpy.typing as npt

__version__: str
PARAMS: dict[str, float]
TILT_LIMIT: float
THRUST_FLOOR: float
POSITION_ERROR_BOUND: float
YAW_ERROR_BOUND: float
SCENARIOS: list[str]

def controller_names() -> list[str]: ...
def param_spec(controller: str) -> dict[str, Any]: ...
def simulate(
    controller: str,
    gains: npt.ArrayLike,
    scenario: str = "nominal",
    duration: float = 20.0,
    dt: float = 0.001,
    seed: int = 0,
    itse_threshold: float | None = None,
    max_rotor_speed: float | None = None,
) -> dict[str, Any]: ...
def evaluate(
    controller: str,
    gains_batch: npt.ArrayLike,
    scenario: str = "nominal",
    duration: float = 20.0,
    dt: float = 0.001,
    seed: int = 0,
    thresholds: npt.ArrayLike | None = None,
    max_rotor_speed: float | None = None,
) -> dict[str, np.ndarray]: ...
def integrate_plant(
    state0: npt.ArrayLike,
    inputs: npt.ArrayLike,
    dt: float = 0.001,
    mass: float = 5.2,
    disturbance: npt.ArrayLike | None = None,
) -> np.ndarray: ...
def rotor_speeds_squared(U: npt.ArrayLike) -> np.ndarray: ...  # (4,) or (n, 4)
def stable_itse_bound(duration: float = 20.0) -> float: ...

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

class ControllerError(ValueError):
    """A controller could not go on: a Python law raised, returned the wrong shape or NaN/inf."""

class PythonController:
    """A validated Python law class; built by pyquad.controllers.python_controller."""

    def __init__(
        self, label: str, names: list[str], lower: list[float], upper: list[float], cls: type
    ) -> None: ...
    @property
    def label(self) -> str: ...
    @property
    def cls(self) -> type: ...

class PluginController:
    """One law of a C++ plugin (cpp/control/plugin.hpp); made by load_plugin."""

    @property
    def label(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def path(self) -> str: ...
    @property
    def params(self) -> list[tuple[str, float, float]]: ...
    @property
    def defaults(self) -> list[float] | None: ...

PLUGIN_API_VERSION: int

# The laws of a plugin file, loaded once per process; ControllerError naming what is wrong.
def load_plugin(path: str) -> list[PluginController]: ...
def controller_names() -> list[str]: ...
def controller_info() -> list[dict[str, Any]]: ...  # name, description, beyond_paper

# controller, symbols, axis_symbols, names, lower, upper, description
def param_spec(controller: str) -> dict[str, Any]: ...
def python_param_spec(controller: PythonController | PluginController) -> dict[str, Any]: ...
def simulate(
    controller: str | PythonController | PluginController,
    gains: npt.ArrayLike,
    scenario: str | dict[str, Any] = "nominal",  # a built-in name or a scenario file's data
    duration: float = 20.0,
    dt: float = 0.001,
    seed: int = 0,
    itse_threshold: float | None = None,
    max_rotor_speed: float | None = None,
) -> dict[str, Any]: ...
def evaluate(
    controller: str | PythonController | PluginController,
    gains_batch: npt.ArrayLike,
    scenario: str | dict[str, Any] = "nominal",  # a built-in name or a scenario file's data
    duration: float = 20.0,
    dt: float = 0.001,
    seed: int = 0,
    thresholds: npt.ArrayLike | None = None,
    max_rotor_speed: float | None = None,
    engine: str = "auto",  # "auto", "scalar" or "batched"
    threads: int = 1,  # the batched engine's kernels sharing the rows
) -> dict[str, np.ndarray]: ...
def evaluate_rows(
    controller: str | PythonController,
    gains_batch: npt.ArrayLike,
    runs: list[tuple[str | dict[str, Any], int, float | None]],  # (scenario, seed, rotor limit)
    run_of: npt.ArrayLike,  # row i flies runs[run_of[i]]
    thresholds: npt.ArrayLike | None = None,
    duration: float = 20.0,
    dt: float = 0.001,
    engine: str = "auto",  # "auto", "scalar" or "batched"
    threads: int = 1,
) -> dict[str, np.ndarray]: ...
def simd_targets() -> list[str]: ...
def simd_target() -> str: ...
def simd_lanes() -> int: ...
def batched_controllers() -> list[str]: ...
def set_simd_target(name: str) -> None: ...
def integrate_plant(
    state0: npt.ArrayLike,
    inputs: npt.ArrayLike,
    dt: float = 0.001,
    mass: float = 5.2,
    disturbance: npt.ArrayLike | None = None,
) -> np.ndarray: ...
def rotor_speeds_squared(U: npt.ArrayLike) -> np.ndarray: ...  # (4,) or (n, 4)
def stable_itse_bound(duration: float = 20.0) -> float: ...

# The lqr law's design on the nominal model: A, B (discrete, step dt), Q, R, K, P as arrays,
# iterations, residual, spectral_radius.
def lqr_design(gains: npt.ArrayLike, dt: float = 0.001) -> dict[str, Any]: ...

# The mpc's QP solver (cpp/control/qp.hpp), cold-started: (solution, duals).
def qp_solve(
    H: npt.ArrayLike,
    f: npt.ArrayLike,
    A: npt.ArrayLike,
    l: npt.ArrayLike,  # noqa: E741
    h: npt.ArrayLike,
    iterations: int = 50,
    rho: float = 0.4,
    sigma: float = 1e-6,
    alpha: float = 1.6,
    scaling: int = 10,
    unconstrained_check: bool = True,
) -> tuple[np.ndarray, np.ndarray]: ...

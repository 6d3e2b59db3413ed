"""quadbench's Python library: the engine's typed API, gains files, tuning and reports."""

from ._core import __version__
from .engine import (
    AXES,
    CONTROLLERS,
    PARAMS,
    SCENARIOS,
    STATE_NAMES,
    EvalResult,
    ParamSpec,
    SimResult,
    evaluate,
    gains_vector,
    integrate_plant,
    param_spec,
    simulate,
    stable_itse_bound,
)
from .gains import example_gains, gains_dict, load_gains, save_gains
from .tuning import tuned_gains

__all__ = [
    "AXES",
    "CONTROLLERS",
    "PARAMS",
    "SCENARIOS",
    "STATE_NAMES",
    "EvalResult",
    "ParamSpec",
    "SimResult",
    "__version__",
    "evaluate",
    "example_gains",
    "gains_dict",
    "gains_vector",
    "integrate_plant",
    "load_gains",
    "param_spec",
    "save_gains",
    "simulate",
    "stable_itse_bound",
    "tuned_gains",
]

"""quadbench's Python library: the engine's API, Python and C++ plugin laws, gains files,
tuning, reports."""

try:
    from ._core import __version__
except ModuleNotFoundError as _missing:  # a source tree without the compiled engine
    if _missing.name != f"{__name__}._core":
        raise
    raise ImportError(
        f"pyquad's compiled engine (pyquad._core) is not in {__path__[0]}: this is quadbench's "
        "source tree, shadowing the installed package (the current directory comes first on "
        "the module path). Run from another directory, use python -P (Python 3.11+), or "
        "install the tree itself: pip install -e ."
    ) from None
from .controllers import (
    ControllerError,
    controller_key,
    controller_label,
    load_controller,
    resolve_controller,
)
from .engine import (
    AXES,
    CONTROLLERS,
    PAPER_CONTROLLERS,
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
from .plugins import get_include
from .shipped import tuned_gains

__all__ = [
    "AXES",
    "CONTROLLERS",
    "PAPER_CONTROLLERS",
    "PARAMS",
    "SCENARIOS",
    "STATE_NAMES",
    "EvalResult",
    "ParamSpec",
    "SimResult",
    "ControllerError",
    "__version__",
    "controller_key",
    "controller_label",
    "evaluate",
    "example_gains",
    "gains_dict",
    "gains_vector",
    "get_include",
    "integrate_plant",
    "load_controller",
    "load_gains",
    "param_spec",
    "resolve_controller",
    "save_gains",
    "simulate",
    "stable_itse_bound",
    "tuned_gains",
]

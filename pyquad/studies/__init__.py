"""The studies: each experiment in its own module, each returning a result of
``pyquad.results``. ``paper_tables`` (Tables 3 and 4), ``montecarlo`` (the robust scenario
over many disturbance seeds), ``margins`` (robustness margins along uncertainty axes),
``maps`` (a grid of two of them), ``reproduction`` (everything, tuning included, into one
report), ``single_run`` (one simulation and what it cost) and ``bench`` (engine speed).
"""

from .maps import robustness_map
from .margins import DEFAULT_MARGIN_SEEDS, margins
from .montecarlo import DEFAULT_MC_SEEDS, monte_carlo
from .paper_tables import nominal_table, robustness_table, run_scenario
from .reproduction import ROTOR_LIMIT_OVER_HOVER, reproduce

__all__ = [
    "DEFAULT_MARGIN_SEEDS",
    "DEFAULT_MC_SEEDS",
    "ROTOR_LIMIT_OVER_HOVER",
    "margins",
    "monte_carlo",
    "nominal_table",
    "reproduce",
    "robustness_map",
    "robustness_table",
    "run_scenario",
]

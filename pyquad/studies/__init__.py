"""The studies: each experiment in its own module, each returning a result of
``pyquad.results``. ``paper_tables`` (Tables 3 and 4), ``montecarlo`` (the robust scenario
over many disturbance seeds), ``reproduction`` (everything, tuning included, into one
report), ``single_run`` (one simulation and what it cost) and ``bench`` (engine speed).
"""

from .montecarlo import DEFAULT_MC_SEEDS, monte_carlo
from .paper_tables import nominal_table, robustness_table, run_scenario
from .reproduction import ROTOR_LIMIT_OVER_HOVER, reproduce

__all__ = [
    "DEFAULT_MC_SEEDS",
    "ROTOR_LIMIT_OVER_HOVER",
    "monte_carlo",
    "nominal_table",
    "reproduce",
    "robustness_table",
    "run_scenario",
]

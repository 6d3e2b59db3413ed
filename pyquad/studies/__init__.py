"""The studies: each experiment in its own module, each returning a result of
``pyquad.results``. ``paper_tables`` (Tables 3 and 4), ``montecarlo`` (the robust scenario
over many disturbance seeds), ``margins`` (robustness margins along uncertainty axes),
``maps`` (a grid of two of them), ``reproduction`` (everything, tuning included, into one
report), ``single_run`` (one simulation and what it cost) and ``bench`` (engine speed).

The names below are imported on first use, so importing one study imports only what it
needs. The margins function is ``pyquad.studies.margins.margins`` (its module has its name).
"""

from ..lazy import lazy_exports

# name -> the module that defines it, imported on first use (pyquad.lazy)
_EXPORTS = {
    "robustness_map": "maps",
    "DEFAULT_MARGIN_SEEDS": "margins",
    "DEFAULT_MC_SEEDS": "montecarlo",
    "monte_carlo": "montecarlo",
    "nominal_table": "paper_tables",
    "robustness_table": "paper_tables",
    "run_scenario": "paper_tables",
    "ROTOR_LIMIT_OVER_HOVER": "reproduction",
    "reproduce": "reproduction",
}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

__all__ = [
    "DEFAULT_MARGIN_SEEDS",
    "DEFAULT_MC_SEEDS",
    "ROTOR_LIMIT_OVER_HOVER",
    "monte_carlo",
    "nominal_table",
    "reproduce",
    "robustness_map",
    "robustness_table",
    "run_scenario",
]

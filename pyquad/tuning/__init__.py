"""Tuning a controller's gains: ``tune`` and the pieces it is made of.

- ``options``: ``TuneOptions``, every option checked before anything is written;
- ``store``: the checkpoint (atomic JSON + npz with SHA-256), resume and its matching;
- ``cost``: the cost of one generation, several scenarios and early abandon;
- ``loop``: ``GenerationLoop`` and ``tune``;
- ``outputs``: gains.json, history.csv, convergence.png, metadata.json.

``tuned_gains`` gives the gains shipped in the package (``pyquad.shipped``).
"""

from ..lazy import lazy_exports
from ..shipped import tuned_gains

# name -> the module that defines it, imported on first use (pyquad.lazy)
_EXPORTS = {
    "combined_cost": "cost",
    "evaluate_generation": "cost",
    "TuningError": "errors",
    "TuningInterrupted": "errors",
    "GenerationLoop": "loop",
    "TuneResult": "loop",
    "tune": "loop",
    "TuneOptions": "options",
    "check_max_rotor_speed": "options",
    "check_scenarios": "options",
    "resume_command": "options",
    "scenario_setting": "options",
    "plot_convergence": "outputs",
    "CheckpointStore": "store",
    "RunState": "store",
    "read_checkpoint": "store",
    "write_checkpoint": "store",
}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

__all__ = [
    "CheckpointStore",
    "GenerationLoop",
    "RunState",
    "TuneOptions",
    "TuneResult",
    "TuningError",
    "TuningInterrupted",
    "check_max_rotor_speed",
    "check_scenarios",
    "combined_cost",
    "evaluate_generation",
    "plot_convergence",
    "read_checkpoint",
    "resume_command",
    "scenario_setting",
    "tune",
    "tuned_gains",
    "write_checkpoint",
]

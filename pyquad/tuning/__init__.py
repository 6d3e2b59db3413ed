"""Tuning a controller's gains: ``tune`` and the pieces it is made of.

- ``options``: ``TuneOptions``, every option checked before anything is written;
- ``store``: the checkpoint (atomic JSON + npz with SHA-256), resume and its matching;
- ``cost``: the cost of one generation, several scenarios and early abandon;
- ``loop``: ``GenerationLoop`` and ``tune``;
- ``outputs``: gains.json, history.csv, convergence.png, metadata.json.

``tuned_gains`` gives the gains shipped in the package (``pyquad.shipped``).
"""

from ..shipped import tuned_gains
from .cost import combined_cost, evaluate_generation
from .errors import TuningError, TuningInterrupted
from .loop import GenerationLoop, TuneResult, tune
from .options import (
    TuneOptions,
    check_max_rotor_speed,
    check_scenarios,
    resume_command,
    scenario_setting,
)
from .outputs import plot_convergence
from .store import CheckpointStore, RunState, read_checkpoint, write_checkpoint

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

"""The optimizer study (docs/optimizers.md): every (controller, optimizer, seed) tuning run
in one SQLite database (``db``), run and resumed by ``runner``, reported by ``report``."""

from .db import RunRecord, StudyDB, StudyError
from .report import load_study, study_report
from .runner import parse_optimizers, run_study, scratch_dir

__all__ = [
    "RunRecord",
    "StudyDB",
    "StudyError",
    "load_study",
    "parse_optimizers",
    "run_study",
    "scratch_dir",
    "study_report",
]

"""The optimizer study (docs/optimizers.md): every (controller, optimizer, seed) tuning run
in one SQLite database (``db``, every value checked on read by ``rows``, schema 1 brought to
2 by ``migrate``), run and resumed by ``runner``, reported by ``report``."""

from .db import RunRecord, StudyDB, StudyError
from .migrate import migrate
from .report import load_study, study_report
from .runner import parse_optimizers, run_study, scratch_dir

__all__ = [
    "RunRecord",
    "StudyDB",
    "StudyError",
    "load_study",
    "migrate",
    "parse_optimizers",
    "run_study",
    "scratch_dir",
    "study_report",
]

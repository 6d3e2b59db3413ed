"""``quadbench study report``: the study database's runs turned into statistics
(``pyquad.results.optstudy``) and written as tables, figures, JSON and report.md."""

from __future__ import annotations

from pathlib import Path
from typing import Union

from ..._core import __version__
from ...optim import OPTIMIZERS
from ...render.study_tables import write_optstudy
from ...results.optstudy import OptStudyResult, StudyRun, analyse
from .db import StudyDB, StudyError

PathLike = Union[str, Path]


def load_study(db_path: PathLike) -> OptStudyResult:
    """The statistics of every run the database holds; StudyError if it holds none or
    cannot be read."""
    with StudyDB.read(db_path) as db:
        definition = db.definition()
        records = db.runs()
    if not records:
        raise StudyError(f"{db_path}: the study database holds no finished run yet")
    runs = []
    order = {name: i for i, name in enumerate(OPTIMIZERS)}
    records.sort(key=lambda r: (r.controller, order.get(r.optimizer, len(order)), r.seed))
    for r in records:
        if len(r.history) != r.generations or not r.history:
            raise StudyError(
                f"{db_path}: corrupt study database (run {r.key} has {len(r.history)} "
                f"history rows, {r.generations} expected)"
            )
        runs.append(
            StudyRun(
                r.controller,
                r.optimizer,
                r.seed,
                r.best_cost,
                r.evaluations,
                tuple(h[1] for h in r.history),
                tuple(h[2] for h in r.history),
            )  # fmt: skip
        )
    provenance = {
        "database": str(db_path),
        "runs": len(records),
        "version": __version__,
        "run_wall_time": sum(r.wall_time for r in records),
        "run_versions": sorted({r.package_version for r in records}),
    }
    return analyse(runs, definition, provenance)


def study_report(db_path: PathLike, out_dir: PathLike, *, figures: bool = True) -> list[Path]:
    """Write the report of the study in ``db_path`` into ``out_dir``; the files written."""
    return write_optstudy(load_study(db_path), out_dir, figures=figures)

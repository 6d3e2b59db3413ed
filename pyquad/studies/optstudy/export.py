"""Gains files from a study database: each run's best gains, loadable by
``quadbench simulate --gains``."""

from __future__ import annotations

from pathlib import Path
from typing import Union

from ...gains import save_gains
from ...names import controller_label
from .db import StudyDB

PathLike = Union[str, Path]


def export_gains(db_path: PathLike, out_dir: PathLike) -> list[Path]:
    """``out_dir/<optimizer>-seed<N>/<ctrl>/gains.json`` for every run; the files written."""
    with StudyDB.read(db_path) as db:
        definition, runs = db.definition(), db.runs()
    out = Path(out_dir)
    paths = []
    for r in runs:
        path = out / f"{r.optimizer}-seed{r.seed}" / controller_label(r.controller) / "gains.json"
        paths.append(
            save_gains(
                path,
                r.controller,
                list(r.best_gains),
                itse=r.best_cost,
                seed=r.seed,
                optimizer=r.optimizer,
                evaluations=r.evaluations,
                scenario="+".join(definition["scenario"]),
                max_rotor_speed=definition["max_rotor_speed"],
                study=str(db_path),
            )  # fmt: skip
        )
    return paths

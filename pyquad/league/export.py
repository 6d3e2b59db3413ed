"""``quadbench league export``: each law's gains of its median tuner seed as a gains file
``<label>.json`` (the format of ``pyquad/data/tuned_gains``, read by
``pyquad.gains.load_gains``), with where they came from: ``protocol``, ``tuner_seed``,
``score`` (that seed's league score), ``league`` (the database's file name), ``version``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Union

from ..fileio import atomic_write_bytes, moved, staged_directory
from ..render.league_tables import law_label
from .report import gains_documents, load_league
from .store import LeagueError

PathLike = Union[str, Path]


def export_gains(db_path: PathLike, out_dir: PathLike) -> list[Path]:
    """Write every law's median-seed gains file into ``out_dir``; the files written.
    LeagueError if the database cannot be read, holds no finished tuning, or a law's gains
    cannot be written (a Python law whose file is gone)."""
    result, _ = load_league(db_path)
    documents = gains_documents(result, db_path)
    missing = [s.law for s in result.laws if s.law not in documents]
    if missing:
        raise LeagueError(
            f"{db_path}: cannot write the gains of {', '.join(missing)} (the law cannot be "
            "loaded here: a Python law's file must be where it was when it was tuned)"
        )
    out = Path(out_dir)
    with staged_directory(out) as stage:
        paths = []
        for s in result.laws:
            text = json.dumps(documents[s.law], indent=2, allow_nan=False) + "\n"
            paths.append(atomic_write_bytes(stage / f"{law_label(s.law)}.json", text.encode()))
    return moved(paths, stage, out)


__all__ = ["export_gains"]

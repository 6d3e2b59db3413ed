"""``quadbench league report``: a league database's leaderboard (``analysis.py``) written as
tables, JSON, figures and one self-contained web page.

``league_report`` writes into ``out_dir``: ``leaderboard``, ``pairs`` and ``conditions``
(.md, .csv; the leaderboard also .tex and .json, the JSON holding the provenance and every
figure of the analysis), with ``figures`` ``league_scores``, ``league_heatmap``,
``league_tradeoff`` and ``league_hardest`` (.png), and ``index.html``. Everything is written
into a staging directory and renamed into place together.
"""

from __future__ import annotations

import math
import subprocess
from pathlib import Path
from typing import Any, Union

from .._core import __version__
from ..engine import SimResult, simulate
from ..fileio import atomic_write_bytes, dumps_json, moved, staged_directory
from ..gains import gains_document
from ..render.league_tables import (
    conditions_table,
    law_cell,
    law_label,
    leaderboard_table,
    league_dict,
    pairs_table,
)
from ..render.tables import to_csv, to_markdown, write_table
from .analysis import LeagueResult, analyse
from .store import FlightRow, LeagueDB, LeagueError

PathLike = Union[str, Path]

#: Figure stems and captions, in the page's order.
FIGURES = (
    ("league_scores", "Median score per law over tuner seeds, with its bootstrap 95 % interval"),
    ("league_heatmap", "Median score per law and test condition"),
    ("league_tradeoff", "Score against peak T/W, one point per law and tuner seed"),
    ("league_hardest", "Each law's median-seed flight on the hardest condition (x-y path)"),
)


def load_league(db_path: PathLike) -> tuple[LeagueResult, dict[str, Any]]:
    """The analysis of the database and what else the report needs of it: ``tests``
    (test -> (scenario, training_flight)), ``flights``, ``tunings``, ``laws``; LeagueError
    if the database cannot be read or holds no tuning with all its test flights."""
    with LeagueDB.read(db_path) as db:
        data = {
            "definition": db.definition(),
            "tunings": db.tunings(),
            "flights": db.flights(),
            "tests": db.tests(),
            "laws": db.laws(),
            "meta": db.provenance(),
            "db_dir": str(Path(db_path).resolve().parent),
        }
    result = analyse(data["definition"], data["tunings"], data["flights"], data["tests"])
    if not result.laws:
        raise LeagueError(
            f"{db_path}: the league database holds no tuning with all its test flights yet "
            "(run `quadbench league` first)"
        )
    return result, data


def git_commit() -> str | None:
    """The source tree's commit, if the package runs from a git checkout (else None)."""
    try:
        r = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=Path(__file__).resolve().parent,
            capture_output=True, text=True, timeout=10, check=False,
        )  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return None
    out = r.stdout.strip()
    return out if r.returncode == 0 and len(out) == 40 else None


def provenance(db_path: PathLike, result: LeagueResult, data: dict[str, Any]) -> dict[str, Any]:
    d = result.definition
    digest = data.get("meta", {}).get("protocol_sha256")
    return {
        "database": Path(db_path).name,
        "protocol": d["protocol"],
        "protocol_sha256": digest,
        "quadbench_version": __version__,
        "git_commit": git_commit(),
        "engine": d.get("engine"),
        "tuner_seeds": sorted({s.tuner_seed for s in result.seeds}),
        "tunings": len(result.seeds),
        "flights": sum(s.flights for s in result.seeds),
        "tuning_versions": sorted({t.package_version for t in data["tunings"]}),
        "law_sources": {law: data["laws"].get(law, "") for law in (s.law for s in result.laws)},
        "tests": {t: data["tests"][t][0] for t in result.tests if t in data["tests"]},
    }


def provenance_lines(prov: dict[str, Any], definition: dict[str, Any]) -> list[str]:
    lines = [f"{k}: {v}" for k, v in prov.items() if v is not None and k != "law_sources"]
    lines += [f"law {k}: {v}" for k, v in prov["law_sources"].items()]
    lines += [f"protocol setting {k}: {dumps_json(v)}" for k, v in sorted(definition.items())
              if k not in ("engine", "protocol")]  # fmt: skip
    return lines


def median_gains(result: LeagueResult) -> dict[str, tuple[float, ...]]:
    """Each law's gains of its median tuner seed."""
    return {s.law: result.gains[(s.law, s.median_seed)] for s in result.laws}


def gains_documents(result: LeagueResult, db_path: PathLike) -> dict[str, dict[str, Any]]:
    """Each law's median-seed gains as a gains file's document, with its provenance (laws
    whose Python file can no longer be loaded are left out)."""
    out = {}
    for s in result.laws:
        try:
            out[s.law] = gains_document(
                s.law, result.gains[(s.law, s.median_seed)],
                protocol=result.definition["protocol"], tuner_seed=s.median_seed,
                score=s.score if math.isfinite(s.score) else None, league=Path(db_path).name,
                version=__version__,
            )  # fmt: skip
        except (ValueError, ImportError, OSError):
            continue
    return out


def hardest_flights(
    result: LeagueResult, data: dict[str, Any]
) -> tuple[str, int, dict[str, SimResult]]:
    """The hardest condition's scenario, its first seed and each law's median-seed flight
    of it (no flight for a law that cannot fly it any more)."""
    test = result.hardest_test
    scenario = data["tests"][test][0]
    if "/" in scenario or scenario.endswith(".toml"):  # a file, from the database's folder
        scenario = str(Path(data["db_dir"]) / scenario)
    rows: list[FlightRow] = data["flights"]
    seed = min(f.seed for f in rows if f.test == test)
    runs = {}
    for s in result.laws:
        try:
            runs[s.law] = simulate(s.law, result.gains[(s.law, s.median_seed)], scenario, seed=seed)
        except (ValueError, ArithmeticError, RuntimeError, OSError):
            continue
    return scenario, seed, runs


def _figures(result: LeagueResult, data: dict[str, Any], stage: Path) -> list[Path]:
    from ..render import league_figures as lf  # matplotlib only when figures are drawn

    paths = lf.score_figure(result, stage / FIGURES[0][0])
    paths += lf.heatmap_figure(result, stage / FIGURES[1][0])
    paths += lf.tradeoff_figure(result, stage / FIGURES[2][0])
    if result.hardest_test:
        try:
            scenario, seed, runs = hardest_flights(result, data)
        except (ValueError, OSError):  # a scenario file no longer there: no such figure
            runs = {}
        if runs:
            title = f"Hardest condition: {result.hardest_test} ({scenario}, seed {seed})"
            paths += lf.hardest_figure(runs, title, stage / FIGURES[3][0])
    return paths


def _paper_tables(result: LeagueResult, data: dict[str, Any]) -> list:
    """The paper protocol's check of Tables 3 and 4 over tuner seeds (none for others)."""
    from .paper_check import NOMINAL_TEST, ROBUST_TEST, check_paper

    if not {NOMINAL_TEST, ROBUST_TEST} <= set(result.tests):
        return []
    from ..render.league_paper import paper_tables

    try:
        check = check_paper(data["flights"], sorted({s.tuner_seed for s in result.seeds}))
    except ValueError:  # not every paper law is in the league yet
        return []
    return paper_tables(check)


def _paper_sections(tables: list) -> tuple:
    from ..render.html import Section, SortableTable

    if not tables:
        return ()
    return (Section("The paper's Tables 3 and 4 over tuner seeds",
                    tuple(SortableTable.of(t) for t in tables)),)  # fmt: skip


def _report_md(
    result: LeagueResult, prov_lines: list[str], figures: list[Path], paper: list = ()
) -> str:
    out = [f"# League {result.definition['protocol']}", ""]
    tables = (leaderboard_table(result), pairs_table(result), conditions_table(result), *paper)
    for table in tables:
        out += [to_markdown(table)]
    out += [f"![{p.stem}]({p.name})" for p in figures] + ["", "## Provenance", ""]
    out += [f"- {line}" for line in prov_lines]
    return "\n".join(out) + "\n"


def league_report(db_path: PathLike, out_dir: PathLike, *, figures: bool = True) -> list[Path]:
    """Write the report of the league in ``db_path`` into ``out_dir``; the files written."""
    from ..render.league_page import write_league_page

    result, data = load_league(db_path)
    prov = provenance(db_path, result, data)
    documents = gains_documents(result, db_path)
    names = {law: doc["gains"] for law, doc in documents.items()}
    lines = provenance_lines(prov, result.definition)
    out = Path(out_dir)
    with staged_directory(out) as stage:
        paths = write_table(leaderboard_table(result), stage / "leaderboard")
        text = dumps_json(league_dict(result, prov, names), indent=1) + "\n"
        paths.append(atomic_write_bytes(stage / "leaderboard.json", text.encode()))
        for stem, table in (("pairs", pairs_table(result)),
                            ("conditions", conditions_table(result))):  # fmt: skip
            paths.append(atomic_write_bytes(stage / f"{stem}.md", to_markdown(table).encode()))
            paths.append(atomic_write_bytes(stage / f"{stem}.csv", to_csv(table).encode()))
        pngs = _figures(result, data, stage) if figures else []
        paper = _paper_tables(result, data)
        for i, table in enumerate(paper):
            stem = ("paper_pairs", "paper_verdicts", "paper_seeds")[i]
            paths.append(atomic_write_bytes(stage / f"{stem}.md", to_markdown(table).encode()))
            paths.append(atomic_write_bytes(stage / f"{stem}.csv", to_csv(table).encode()))
        paths += pngs
        report = _report_md(result, lines, pngs, paper)
        paths.append(atomic_write_bytes(stage / "report.md", report.encode()))
        captions = dict(FIGURES)
        paths.append(write_league_page(
            result, stage, provenance=lines, documents=documents,
            figures=[(p, captions.get(p.stem, p.stem)) for p in pngs],
            extra=_paper_sections(paper),
        ))  # fmt: skip
    return moved(paths, stage, out)


__all__ = ["league_report", "load_league", "median_gains", "law_cell", "law_label"]

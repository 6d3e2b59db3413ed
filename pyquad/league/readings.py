"""``quadbench readings --tuner-seeds K``: each reading's Tables 3 and 4 over K tuner seeds,
through the league's machinery (docs/readings.md, "Over tuner seeds").

A reading becomes a protocol of the paper's shape (``pyquad/data/protocols/paper.toml``):
its nominal scenario as the one training flight, tested on that flight (Table 3) and on its
robust scenario over the disturbance seeds (Table 4), at the budget asked for. It is run
into ``OUT/readings/NAME/league.sqlite`` (resumable, as every league is), and checked
against the paper by ``pyquad.league.paper_check``: how often each verdict and each of
Table 3's pairs come out, and which pairs the seeds' distributions separate.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..fileio import atomic_write_bytes
from ..results import Budget
from ..studies.readings import BASELINE, Reading, check_readings


@dataclass(frozen=True)
class ReadingSeeds:
    reading: Reading
    db: Path
    check: Any  # pyquad.league.paper_check.PaperCheck


def _toml_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def reading_protocol(reading: Reading, b: Budget, tuner_seeds: int, seeds: int, out: Path) -> Path:
    """Write (or check) ``OUT/readings/NAME/protocol.toml``: the reading as a paper-shaped
    protocol. Its scenario files are the reading's own (``readings_run``'s)."""
    from ..studies.readings_run import _scenario_file

    folder = out / "readings" / reading.name
    folder.mkdir(parents=True, exist_ok=True)
    nominal = _scenario_file(reading, "nominal", folder)
    robust = _scenario_file(reading, "robust", folder)
    if reading.name != BASELINE:  # the files, relative to the protocol: the folder can move
        nominal, robust = Path(nominal).name, Path(robust).name
    text = f"""\
name = {_toml_string("reading-" + reading.name)}
description = {_toml_string("Tables 3 and 4 under reading " + reading.name + ": " + reading.text)}

[tuning]
flights = [{{ scenario = {_toml_string(nominal)}, seeds = [0] }}]
optimizer = "fpa-ga"
population = {b.population}
budget = {b.population * (b.iterations + 1)}
tuner_seeds = {tuner_seeds}

[[test]]
name = "Table 3: nominal"
scenario = {_toml_string(nominal)}
seeds = [0]
training_flight = true

[[test]]
name = "Table 4: robust"
scenario = {_toml_string(robust)}
seeds = {seeds}

[metrics]
rank = "itse"
failure_error = 5.0
"""
    path = folder / "protocol.toml"
    atomic_write_bytes(path, text.encode())
    return path


def run_reading_seeds(
    names: Sequence[str] | None,
    b: Budget,
    out_dir: Path,
    *,
    tuner_seeds: int,
    seeds: int,
    controllers: Sequence[str],
    workers: int = 2,
    dask_address: str | None = None,
    progress: bool = True,
) -> list[ReadingSeeds]:
    """Every reading of ``names`` as a league of ``tuner_seeds`` seeds; its paper check."""
    from .paper_check import check_paper
    from .runner import run_league
    from .store import LeagueDB

    if isinstance(tuner_seeds, bool) or not isinstance(tuner_seeds, int) or tuner_seeds < 2:
        raise ValueError(f"tuner_seeds: {tuner_seeds!r} is not allowed; allowed: 2 or more")
    out = []
    for reading in check_readings(names):
        protocol = reading_protocol(reading, b, tuner_seeds, seeds, Path(out_dir))
        db = protocol.with_name("league.sqlite")
        run_league(db, list(controllers), protocol, workers=workers,
                   dask_address=dask_address, progress=progress)  # fmt: skip
        with LeagueDB.read(db) as store:
            check = check_paper(store.flights(), list(range(tuner_seeds)))
        out.append(ReadingSeeds(reading, db, check))
    return out


def seeds_summary_rows(results: Sequence[ReadingSeeds]) -> tuple[tuple[str, ...], list[tuple]]:
    """The summary table's columns and one row per reading."""
    from ..studies.readings_agreement import paper_verdicts

    pv = paper_verdicts()
    columns = (
        "Reading", "Tuner seeds", "Median Table 3 pairs", "P(chance, PID last)",
        "Pairs reproduced (separated)", "Median Table 4 verdicts",
        *(f"{c.upper()} {pv[c]}" for c in pv),
    )  # fmt: skip
    rows = []
    for r in results:
        c = r.check
        verdicts = sorted(s.verdicts for s in c.seeds)
        median_v = verdicts[len(verdicts) // 2]
        rows.append((
            r.reading.name, str(len(c.seeds)), f"{c.median_pairs:g} of 10",
            f"{c.chance_pid_last:.2f}", f"{c.pairs_reproduced} of 10", f"{median_v} of 5",
            *(f"{100 * c.verdict_share[law]:.0f} %" for law in pv),
        ))  # fmt: skip
    return columns, rows


def write_reading_seeds(results: Sequence[ReadingSeeds], out_dir: Path) -> list[Path]:
    """OUT/readings_seeds.md: per reading, how often the paper's Tables 3 and 4 come out."""
    from ..render.league_paper import paper_tables
    from ..render.tables import to_markdown

    columns, rows = seeds_summary_rows(results)
    lines = [
        "# The readings over tuner seeds",
        "",
        "| " + " | ".join(columns) + " |",
        "|" + "---|" * len(columns),
        *("| " + " | ".join(row) + " |" for row in rows),
        "",
        "A verdict's column: the share of tuner seeds giving the paper's verdict. A pair is "
        "reproduced only when the two laws' nominal ITSE over the seeds separate (Mann-Whitney "
        "U, Holm over the 10 pairs, p < 0.05) in the paper's order.",
        "",
    ]
    for r in results:
        lines += [f"## {r.reading.name}", ""]
        lines += [to_markdown(t) for t in paper_tables(r.check)]
    path = Path(out_dir) / "readings_seeds.md"
    return [atomic_write_bytes(path, ("\n".join(lines) + "\n").encode())]

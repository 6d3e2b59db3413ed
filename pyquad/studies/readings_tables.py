"""The tables of ``quadbench readings``: the summary (one row per reading, sorted by
agreement with the paper), the detail (one row per reading and law) and the readings
themselves; written as Markdown, CSV and LaTeX, with a JSON of every number and its
provenance."""

from __future__ import annotations

import math
from pathlib import Path

from .._core import __version__
from ..engine import PAPER_CONTROLLERS
from ..fileio import atomic_write_bytes, dumps_json
from ..render.tables import Table, _num, controller_cell, write_table
from ..results import paper_verdict
from .readings import READINGS, Reading
from .readings_agreement import ReadingResult, paper_verdicts
from .readings_run import ReadingsResult

SUMMARY_STEM = "readings"
DETAIL_STEM = "readings_detail"


def _what(reading: Reading) -> str:
    d = reading.differences()
    if not d:
        return "default reading"
    words = {
        "duration": lambda v: f"{v:g} s runs",
        "disturbance": lambda v: f"disturbance as {v}",
        "draw": lambda v: f"r {v}",
        "position_derivative": lambda v: f"{v} position derivative",
        "corner_unit": lambda v: f"N in {v}",
        "tilt_limit": lambda v: f"tilt {v:g} deg",
        "rotor_cap": lambda v: f"rotors <= {v:g}x hover",
    }
    return ", ".join(words[k](v) for k, v in d.items())


def _unstable_cell(res: ReadingResult) -> str:
    parts = [
        f"{x.controller.upper()} {x.unstable_seeds}/{len(x.seeds)}"
        for x in res.laws
        if x.unstable_seeds
    ]
    return ", ".join(parts) if parts else "none"


def _tau(t: float) -> str:
    return "-" if math.isnan(t) else f"{t:+.2f}"


def ranked(results: tuple[ReadingResult, ...]) -> list[ReadingResult]:
    """Best agreement first (Table 4 verdicts and Table 3 pairs, each as a share); ties in
    the table's order."""
    return sorted(results, key=lambda r: -r.agreement.score)


def summary_table(result: ReadingsResult) -> Table:
    """One row per reading: its agreement with Tables 3 and 4, sorted by it."""
    rows, raw = [], []
    for r in ranked(result.results):
        a = r.agreement
        rows.append(
            (
                r.reading.name,
                _what(r.reading),
                f"{a.verdicts}/{a.verdicts_total}",
                f"{a.pairs}/{a.pairs_total}",
                _tau(a.tau),
                _num(r.itse_ratio, 2),
                r.ranking(),
                _unstable_cell(r),
                f"{r.tune_wall_time:.0f}",
            )
        )
        raw.append(
            (
                r.reading.name,
                _what(r.reading),
                a.verdicts,
                a.verdicts_total,
                a.pairs,
                a.pairs_total,
                None if math.isnan(a.tau) else a.tau,
                None if math.isnan(r.itse_ratio) else r.itse_ratio,
                a.score,
                r.ranking(),
                r.tuned_in,
                r.tune_wall_time,
            )
        )
    b = result.budget
    return Table(
        f"Tables 3 and 4 under each reading of the paper (tuning budget "
        f"{b.name.split(' (')[0]}, {b.population} x {b.iterations}; robust verdicts over seeds "
        f"{result.seeds[0]}..{result.seeds[-1]}), most agreement with the paper first",
        (
            "Reading",
            "What it changes",
            "Table 4 verdicts",
            "Table 3 pairs",
            "Kendall tau",
            "ITSE / paper",
            "Nominal ranking (ours)",
            "Unstable robust seeds",
            "Tuning (s)",
        ),
        tuple(rows),
        (
            "reading",
            "changes",
            "table4_verdicts",
            "table4_total",
            "table3_pairs",
            "table3_pairs_total",
            "kendall_tau",
            "itse_over_paper",
            "score",
            "ranking",
            "tuned_in",
            "tune_wall_time",
        ),
        tuple(raw),
        (
            "Paper: Table 3 ranking BSC < IBSC < PID < ISMC < SMC; Table 4: BSC and SMC "
            "stable, PID, IBSC and ISMC unstable. A verdict of ours is unstable when at "
            "least half of the seeds diverge. ITSE / paper: our tuned nominal ITSE over Table 3's, "
            "the median over the paper's laws (1: the paper's magnitudes). Laws beyond "
            "the paper are not counted.",
        ),
        label="tab:readings",
    )


def _verdict_cell(x) -> str:
    k = x.unstable_seeds
    if k == 0:
        return "stable"
    return f"{x.verdict} ({k}/{len(x.seeds)} diverge)"


def detail_table(result: ReadingsResult) -> Table:
    """One row per reading and law: tuned nominal ITSE, robust verdict and mean ITSE."""
    rows, raw = [], []
    for r in result.results:
        for x in r.laws:
            tuned = _num(x.tuned_itse) if x.tuned_status == "ok" else "unstable"
            paper3 = paper_verdict("nominal", x.controller)
            paper4 = "-"
            if x.controller in PAPER_CONTROLLERS:
                paper4 = paper_verdicts()[x.controller]
            rows.append(
                (
                    r.reading.name,
                    controller_cell(x.controller),
                    tuned,
                    paper3,
                    _verdict_cell(x),
                    _num(x.robust_mean),
                    paper4,
                )
            )
            raw.append(
                (
                    r.reading.name,
                    x.controller,
                    x.tuned_itse,
                    x.tuned_status,
                    x.unstable_seeds,
                    len(x.seeds),
                    x.verdict,
                    None if math.isnan(x.robust_mean) else x.robust_mean,
                    x.gains_file,
                )
            )
    return Table(
        "Each law under each reading: tuned nominal ITSE (Table 3) and the robust verdict "
        f"over seeds {result.seeds[0]}..{result.seeds[-1]} (Table 4)",
        (
            "Reading",
            "Controller",
            "Tuned nominal ITSE",
            "Paper (Table 3)",
            "Robust verdict",
            "Robust mean ITSE (stable seeds)",
            "Paper (Table 4)",
        ),
        tuple(rows),
        (
            "reading",
            "controller",
            "tuned_itse",
            "tuned_status",
            "unstable_seeds",
            "seeds",
            "verdict",
            "robust_mean_itse",
            "gains_file",
        ),
        tuple(raw),
        ("\u2020 Beyond the paper (GEO: geometric tracking on SE(3)); shown, not counted.",),
        label="tab:readings-detail",
    )


def readings_list() -> Table:
    """The readings themselves (``quadbench readings --list``)."""
    rows = tuple((r.name, _what(r), r.text) for r in READINGS)
    return Table(
        "The readings of what the paper leaves open (docs/readings.md)",
        ("Reading", "What it changes", "What it says"),
        rows,
        ("reading", "changes", "text"),
        rows,
    )


def write_readings(result: ReadingsResult, out: Path | None = None) -> list[Path]:
    """``readings.{md,csv,tex}``, ``readings_detail.{md,csv,tex}`` and ``readings.json``."""
    out = Path(result.out_dir if out is None else out)
    paths = write_table(summary_table(result), out / SUMMARY_STEM)
    paths += write_table(detail_table(result), out / DETAIL_STEM)
    doc = {
        "format": "quadbench-readings",
        "version": __version__,
        "command": result.command,
        "budget": {
            "name": result.budget.name,
            "population": result.budget.population,
            "iterations": result.budget.iterations,
        },
        "seeds": list(result.seeds),
        "controllers": list(result.controllers),
        "wall_time": result.wall_time,
        "readings": [r.as_dict() for r in ranked(result.results)],
    }
    path = out / f"{SUMMARY_STEM}.json"
    atomic_write_bytes(path, (dumps_json(doc, indent=2) + "\n").encode())
    return [*paths, path]

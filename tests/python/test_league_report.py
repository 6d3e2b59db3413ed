"""The league's report (pyquad/league/report.py, render/league_*.py) and gains export
(pyquad/league/export.py), on a tiny league tuned here: every file is written, the tables
and CSV say what the analysis says, the exported gains are the median seed's, and the page
works in a real browser (Debian's chromium driven by Playwright: no console error, one row
per law, a click on a header sorts, the gains download is the law's gains file).

Without chromium or Playwright the browser tests skip, except with
QUADBENCH_BROWSER_TESTS=required (as in test_report_page.py), where they fail.
"""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from pyquad.gains import load_gains
from pyquad.league.analysis import analyse
from pyquad.league.export import export_gains
from pyquad.league.report import league_report
from pyquad.league.runner import run_league
from pyquad.league.store import LeagueDB, LeagueError
from pyquad.render.league_tables import LEADERBOARD_COLUMNS, law_cell, law_label

LAWS = ["pid", "bsc", "geo"]
PROTOCOL = """
name = "tiny"
description = "a tiny league for the report's tests"
[tuning]
flights = [{ scenario = "nominal", seeds = [0] }]
budget = 60
population = 20
tuner_seeds = 2
[[test]]
name = "robust"
scenario = "robust"
seeds = 1
[[test]]
name = "step"
scenario = "step"
seeds = [5]
"""
FILES = [
    *(f"leaderboard.{e}" for e in ("md", "csv", "tex", "json")),
    "pairs.md", "pairs.csv", "conditions.md", "conditions.csv",
    "league_scores.png", "league_heatmap.png", "league_tradeoff.png", "league_hardest.png",
    "index.html",
]  # fmt: skip


@pytest.fixture(scope="module")
def league(tmp_path_factory):
    """(database, report directory, the files written, the analysis, the gains directory)."""
    base = tmp_path_factory.mktemp("league")
    (base / "tiny.toml").write_text(PROTOCOL)
    db = base / "tiny.sqlite"
    run_league(db, LAWS, base / "tiny.toml", workers=1, progress=False)
    out = base / "report"
    written = league_report(db, out)
    with LeagueDB.read(db) as d:
        result = analyse(d.definition(), d.tunings(), d.flights(), d.tests())
    exported = export_gains(db, base / "gains")
    return db, out, written, result, exported


def _close(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or math.isclose(a, b, rel_tol=1e-12, abs_tol=0)


def test_every_file_is_written(league):
    _, out, written, _, _ = league
    names = {p.name for p in written}
    assert set(FILES) <= names
    for name in FILES:
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    assert all(p.is_file() and p.parent == out for p in written)
    assert (out / "league_scores.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_leaderboard_lists_the_laws_in_the_analysis_order(league):
    _, out, _, result, _ = league
    assert sorted(s.law for s in result.laws) == sorted(LAWS)
    assert all(s.seeds == 2 for s in result.laws)
    md = (out / "leaderboard.md").read_text().splitlines()
    rows = [line for line in md if line.startswith("| ") and not line.startswith("| Rank")]
    assert [r.split(" | ")[1] for r in rows] == [law_cell(s.law) for s in result.laws]
    assert [int(r.split(" | ")[0][2:]) for r in rows] == [s.rank for s in result.laws]
    assert "GEO \u2020" in (out / "leaderboard.md").read_text()  # beyond the paper
    assert "PID \u2020" not in (out / "leaderboard.md").read_text()
    tex = (out / "leaderboard.tex").read_text()
    assert r"\begin{tabular}" in tex and r"GEO \dag{}" in tex


def test_the_csv_holds_the_analysis_numbers(league):
    _, out, _, result, _ = league
    with open(out / "leaderboard.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["law"] for r in rows] == [s.law for s in result.laws]
    fields = ["score", "score_low", "score_high", "failure_rate", "rmse", "max_error", "cvar",
              "peak_tw", "saturation_time", "tilt_time", "rotor_energy", "step_us",
              "train_cost", "train_test_gap"]  # fmt: skip
    for r, s in zip(rows, result.laws):
        assert int(r["rank"]) == s.rank and int(r["tuner_seeds"]) == s.seeds
        assert int(r["median_seed"]) == s.median_seed
        assert (r["tied_with"].split(";") if r["tied_with"] else []) == list(s.tied_with)
        for f in fields:
            assert _close(float(r[f]), getattr(s, f)), (s.law, f, r[f], getattr(s, f))
    with open(out / "pairs.csv", newline="") as fh:
        pairs = list(csv.DictReader(fh))
    assert len(pairs) == len(result.pairs) == 3
    for r, p in zip(pairs, result.pairs):
        assert (r["a"], r["b"]) == (p.a, p.b) and _close(float(r["p_holm"]), p.p_holm)
        assert r["separated"] == str(p.separated)
    with open(out / "conditions.csv", newline="") as fh:
        cells = {(r["law"], r["test"]): r for r in csv.DictReader(fh)}
    assert len(cells) == len(result.cells) == len(LAWS) * len(result.tests)
    for c in result.cells:
        r = cells[(c.law, c.test)]
        assert _close(float(r["score"]), c.score)
        assert r["winner"] == str(result.winners.get(c.test) == c.law)


def test_the_json_holds_the_leaderboard_and_the_provenance(league):
    db, out, _, result, _ = league
    doc = json.loads((out / "leaderboard.json").read_text())
    assert [r["law"] for r in doc["leaderboard"]] == [s.law for s in result.laws]
    prov = doc["provenance"]
    assert prov["protocol"] == "tiny" and prov["database"] == db.name
    assert prov["tuner_seeds"] == [0, 1] and prov["engine"] == result.definition["engine"]
    assert prov["quadbench_version"]
    assert doc["definition"] == result.definition
    assert len(doc["seeds"]) == 2 * len(LAWS) and len(doc["pairs"]) == 3
    assert doc["hardest_test"] == result.hardest_test


def test_exported_gains_load_and_are_the_median_seeds(league):
    db, _, _, result, exported = league
    assert sorted(p.name for p in exported) == sorted(f"{law_label(law)}.json" for law in LAWS)
    for s in result.laws:
        path = next(p for p in exported if p.name == f"{law_label(s.law)}.json")
        label, gains = load_gains(path)
        assert label == s.law
        assert np.array_equal(gains, np.array(result.gains[(s.law, s.median_seed)]))
        doc = json.loads(path.read_text())
        assert doc["protocol"] == "tiny" and doc["tuner_seed"] == s.median_seed
        assert doc["league"] == db.name and _close(doc["score"], s.score)


def test_a_bad_database_is_refused(tmp_path):
    bad = tmp_path / "bad.sqlite"
    bad.write_bytes(b"not a database, not at all" * 100)
    with pytest.raises(LeagueError):
        league_report(bad, tmp_path / "out")
    with pytest.raises(LeagueError):
        export_gains(tmp_path / "none.sqlite", tmp_path / "out")


# --------------------------------------------------------------------------- the browser


def _chromium() -> str | None:
    found = os.environ.get("QUADBENCH_CHROMIUM") or shutil.which("chromium")
    return found if found and Path(found).exists() else None


def _missing(what: str) -> None:
    if os.environ.get("QUADBENCH_BROWSER_TESTS") == "required":
        pytest.fail(f"{what} is missing; scripts/setup.sh installs it (browser tests required)")
    pytest.skip(f"{what} is missing (install: bash scripts/setup.sh)")


@pytest.fixture(scope="module")
def browser():
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _missing("Playwright (pip package playwright)")
    exe = _chromium()
    if exe is None:
        _missing("chromium (Debian package chromium)")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, args=["--no-sandbox"])
        yield b
        b.close()


@pytest.fixture
def page(browser, league):
    _, out, _, _, _ = league
    tab = browser.new_page(accept_downloads=True)
    problems: list[str] = []
    tab.on("console", lambda m: problems.append(f"console {m.type}: {m.text}") if m.type in
           ("error", "warning") else None)  # fmt: skip
    tab.on("pageerror", lambda e: problems.append(f"page error: {e}"))
    tab.on("request", lambda r: None if r.url.startswith(("data:", "file:")) else
           problems.append(f"outside request: {r.url[:80]}"))  # fmt: skip
    tab.goto((out / "index.html").as_uri())
    yield tab, problems
    tab.close()


def _column(tab, col: int) -> list[str]:
    return tab.evaluate(
        "[...document.querySelectorAll('table.sortable')[0].tBodies[0].rows]"
        f".map(r => r.cells[{col}].textContent)"
    )


def _value(text: str) -> float:
    return float(text.split()[0])


def test_the_page_opens_with_one_row_per_law_and_every_figure(page, league):
    tab, problems = page
    _, _, _, result, _ = league
    assert tab.title() == "quadbench league: tiny"
    assert problems == []
    assert _column(tab, 1) == [law_cell(s.law) for s in result.laws]
    sizes = tab.evaluate("[...document.images].map(i => [i.complete, i.naturalWidth])")
    assert len(sizes) == 4 and all(ok and w > 0 for ok, w in sizes), sizes
    assert "Provenance" in tab.inner_text("footer") and "tuner_seeds: [0, 1]" in tab.inner_text(
        "footer"
    )


def test_a_click_on_a_numeric_header_sorts_the_leaderboard(page):
    tab, _ = page
    numeric = [i for i, c in enumerate(LEADERBOARD_COLUMNS) if i >= 4]
    # a column whose values are distinct and not already ascending, so a click must move rows
    col = next(
        (i for i in numeric
         if len(set(v := [_value(t) for t in _column(tab, i) if t != "-"])) == len(v)
         == len(LAWS) and v != sorted(v)),
        None,
    )  # fmt: skip
    if col is None:  # rank order happens to be every column's order: sort by rank downwards
        col = 0
    before = [_value(t) for t in _column(tab, col)]
    header = tab.locator("table.sortable").nth(0).locator("th").nth(col)
    header.click()
    up = [_value(t) for t in _column(tab, col)]
    assert up == sorted(before)
    header.click()
    down = [_value(t) for t in _column(tab, col)]
    assert down == sorted(before, reverse=True)
    assert up != down  # distinct values: the rows moved


def test_each_gains_download_is_the_laws_median_seed_gains_file(page, league, tmp_path):
    tab, _ = page
    _, _, _, result, _ = league
    links = tab.locator("table.sortable").nth(0).locator("a.gains")
    assert links.count() == len(LAWS)
    for i, s in enumerate(result.laws):
        with tab.expect_download() as info:
            links.nth(i).click()
        download = info.value
        assert download.suggested_filename == f"{law_label(s.law)}.json"
        target = tmp_path / download.suggested_filename
        download.save_as(target)
        json.loads(target.read_text())  # plain JSON
        label, gains = load_gains(target)
        assert label == s.law
        assert np.array_equal(gains, np.array(result.gains[(s.law, s.median_seed)]))

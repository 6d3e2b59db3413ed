"""The report as a web page (pyquad/render/html.py, report_page.py), opened in a real
browser: Debian's chromium driven by Playwright. The page must open with no console error
and no failed or outside request, every image and video must load (natural size non-zero,
each video as long as its flight at the speed it is shown), and a click on a column header
must sort the table.

Without chromium or Playwright these tests skip, except under ``scripts/test.sh``, which
sets QUADBENCH_BROWSER_TESTS=required: there a missing browser fails them (CI must run
them; ``scripts/setup.sh`` installs chromium and the ``test`` extra installs Playwright).
"""

from __future__ import annotations

import math
import os
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner
from quadbench_cli.main import cli

import pyquad
from pyquad.gains_sets import load_gains_set
from pyquad.render import html
from pyquad.render.animation import auto_speed
from pyquad.render.files import write_montecarlo, write_scenario
from pyquad.render.report_page import CLIP_FPS, clip_settings, write_report_page
from pyquad.results import TuneRecord, get_budget
from pyquad.studies.montecarlo import monte_carlo
from pyquad.studies.paper_tables import nominal_table, robustness_table

CTRLS = ("bsc", "geo")


def _chromium() -> str | None:
    found = os.environ.get("QUADBENCH_CHROMIUM") or shutil.which("chromium")
    return found if found and Path(found).exists() else None


def _missing(what: str) -> None:
    if os.environ.get("QUADBENCH_BROWSER_TESTS") == "required":
        pytest.fail(f"{what} is missing; scripts/setup.sh installs it (browser tests required)")
    pytest.skip(f"{what} is missing (install: bash scripts/setup.sh)")


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> tuple[Path, dict]:
    """A small reproduction's page: two laws, 1 s flights, two Monte Carlo seeds, the
    nominal and realistic flights animated."""
    out = tmp_path_factory.mktemp("reproduce")
    gains = load_gains_set(None, CTRLS)
    sim = dict(duration=1.0, dt=0.001, max_rotor_speed=None)
    nom, rob = nominal_table(gains, **sim), robustness_table(gains, **sim)
    mc = monte_carlo(gains, [0, 1], **sim)
    write_scenario(nom, out, per_controller=False)  # the figures the page embeds, no more
    write_scenario(rob, out, per_controller=False)
    write_montecarlo(mc, out)
    realistic = {c: pyquad.simulate(c, gains[c].gains, "realistic") for c in CTRLS}
    budget = get_budget("quick")
    tuning = [
        TuneRecord(c, budget, 0, "fpa-ga", 1e-4, 1.0, f"tuning/{c}/gains.json") for c in CTRLS
    ]
    flights = {"nominal": nom.runs, "realistic": realistic}
    tables = dict(nominal=nom, robust=rob, montecarlo=mc)
    page = write_report_page(out, budget=budget, tuning=tuning, **tables, flights=flights)
    return page, flights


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


@pytest.fixture(scope="module")
def opened(browser, report):
    """The page open in a tab, with what went wrong while loading it (one tab for the
    module: only the last test, the sorting one, changes the page)."""
    path, _ = report
    tab = browser.new_page()
    problems: list[str] = []
    tab.on("console", lambda m: problems.append(f"console {m.type}: {m.text}") if m.type in
           ("error", "warning") else None)  # fmt: skip
    tab.on("pageerror", lambda e: problems.append(f"page error: {e}"))
    tab.on("requestfailed", lambda r: problems.append(f"failed request: {r.url[:80]}"))
    tab.on("request", lambda r: None if r.url.startswith(("data:", "file:")) else
           problems.append(f"outside request: {r.url[:80]}"))  # fmt: skip
    tab.goto(path.as_uri())
    tab.wait_for_function(
        "[...document.querySelectorAll('video')].every(v => v.readyState >= 1)", timeout=30_000
    )
    yield tab, problems
    tab.close()


def test_the_page_opens_with_no_error_and_no_request_outside_it(opened):
    tab, problems = opened
    assert tab.title() == "quadbench reproduction report"
    assert problems == []
    assert "Provenance" in tab.inner_text("footer")


def test_every_image_has_loaded(opened):
    tab, _ = opened
    sizes = tab.evaluate(
        "[...document.images].map(i => [i.complete, i.naturalWidth, i.naturalHeight])"
    )
    # Figure 4, Figure 5 and the Monte Carlo box plot
    assert len(sizes) == 3 and all(ok and w > 0 and h > 0 for ok, w, h in sizes), sizes


def test_every_video_has_loaded_and_lasts_as_long_as_its_flight(opened, report):
    tab, _ = opened
    _, flights = report
    videos = tab.evaluate(
        "[...document.querySelectorAll('video')]"
        ".map(v => [v.duration, v.videoWidth, v.videoHeight])"
    )
    expected = []
    for scenario, runs in flights.items():
        for res in runs.values():
            s = clip_settings(scenario)
            speed = s.speed if s.speed != "auto" else auto_speed(res.t_end)
            expected.append(res.t_end / speed)
    assert len(videos) == len(expected) == 4
    for (duration, w, h), want in zip(videos, expected):
        assert w == 320 and h == 240
        assert math.isfinite(duration) and abs(duration - want) <= 1.0 / CLIP_FPS + 1e-3, (
            duration,
            want,
        )


def _column(tab, table: int, col: int) -> list[str]:
    return tab.evaluate(
        f"[...document.querySelectorAll('table.sortable')[{table}].tBodies[0].rows]"
        f".map(r => r.cells[{col}].textContent)"
    )


def test_a_click_on_a_column_header_sorts_the_table(opened):
    tab, _ = opened
    # Table 3 (the third table): column 1 is our ITSE
    header = tab.locator("table.sortable").nth(2).locator("th").nth(1)
    before = [float(v) for v in _column(tab, 2, 1)]
    header.click()
    up = [float(v) for v in _column(tab, 2, 1)]
    assert up == sorted(before)
    header.click()
    assert [float(v) for v in _column(tab, 2, 1)] == sorted(before, reverse=True)
    names = tab.locator("table.sortable").nth(2).locator("th").nth(0)
    names.click()
    assert _column(tab, 2, 0) == sorted(_column(tab, 2, 0), key=str.lower)


def test_the_page_escapes_text_and_marks_numbers_for_sorting():
    table = html.SortableTable("<b>", ("a", "b"), (("1e-3 x", "<script>"), ("-", "2")))
    out = html.render_page(html.Page("t & u", (html.Section("s", (table,)),)))
    assert "<script>alert" not in out and "&lt;script&gt;" in out and "t &amp; u" in out
    assert '<td data-num="1e-3">1e-3 x</td>' in out and "<td>-</td>" in out


def test_simulate_writes_an_interactive_html_plot_that_draws_in_the_browser(browser, tmp_path):
    out = tmp_path / "run.html"
    args = ["simulate", "--ctrl", "bsc", "--tuned", "--duration", "2", "--plot", str(out)]
    r = CliRunner().invoke(cli, args)
    assert r.exit_code == 0, r.output
    assert f"plot: {out}" in r.output
    tab = browser.new_page()
    problems: list[str] = []
    tab.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
    tab.on("pageerror", lambda e: problems.append(str(e)))
    tab.on("request", lambda r: None if r.url.startswith(("data:", "file:")) else
           problems.append(f"outside request: {r.url[:80]}"))  # fmt: skip
    tab.goto(out.as_uri())
    tab.wait_for_selector(".js-plotly-plot .gl-container canvas", timeout=30_000)
    names = tab.evaluate("document.querySelector('.js-plotly-plot').data.map(t => t.name)")
    tab.close()
    assert problems == []
    assert names[:2] == ["reference", "bsc path"] and "e_theta" in names and "U4" in names
    assert len(names) == 2 + 6 + 6 + 4  # path and reference, x y z and theirs, errors, U


@pytest.mark.parametrize(
    "plot, words",
    [("run.htmx", ["--plot", ".htmx", ".html"]), ("dir", ["--plot", "is a directory"])],
)
def test_simulate_refuses_a_plot_it_cannot_write(tmp_path, plot, words):
    (tmp_path / "dir.html").mkdir()
    target = tmp_path / (plot if plot != "dir" else "dir.html")
    r = CliRunner().invoke(cli, ["simulate", "--ctrl", "bsc", "--plot", str(target)])
    assert r.exit_code == 2, r.output
    assert all(w in r.output for w in words), r.output

"""Studies (Sec. 5) and their rendering: tables, figures, Monte Carlo, reproduce, and their CLI
commands."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from numpy.testing import assert_allclose
from quadbench_cli.main import cli

import pyquad
from pyquad.gains_sets import GainsEntry, load_gains_set
from pyquad.metrics import HOVER_THRUST, TrackingCost, rotor_speeds_squared, tracking_cost, verdict
from pyquad.render import tables
from pyquad.render.files import STEMS, committed_result, load_result, save_json, write_montecarlo
from pyquad.results import BUDGETS, PAPER_ITSE, get_budget, paper_verdict
from pyquad.studies import monte_carlo, nominal_table, reproduce, robustness_table

SHORT = 2.0  # s; plumbing tests need no full 20 s run


def _unstable_pid() -> np.ndarray:
    g = pyquad.example_gains("pid").copy()
    g[pyquad.param_spec("pid").names.index("phi.Kp")] = -10.0  # rolls over within 0.1 s
    return g


def _with(gains_set: dict, controller: str, gains: np.ndarray) -> dict:
    out = dict(gains_set)
    out[controller] = GainsEntry(controller, gains, "test gains")
    return out


@pytest.fixture(scope="module")
def example_set() -> dict:
    return load_gains_set(example=True)


@pytest.fixture(scope="module")
def short_results(example_set):
    nom = nominal_table(example_set, duration=SHORT)
    rob = robustness_table(_with(example_set, "pid", _unstable_pid()), duration=SHORT)
    mc = monte_carlo(example_set, 3, duration=SHORT)
    return nom, rob, mc


def _run(args: list[str]):
    return CliRunner().invoke(cli, args, catch_exceptions=False)


# --------------------------------------------------------------------------- metrics


def test_tracking_cost_of_a_run():
    res = pyquad.simulate("bsc", pyquad.example_gains("bsc"), duration=SHORT)
    c = tracking_cost(res)
    assert_allclose(c.U_peak, np.max(np.abs(res.U), axis=0), rtol=1e-12)
    assert_allclose(c.U_rms, np.sqrt(np.mean(res.U**2, axis=0)), rtol=1e-12)
    assert c.rotor_speed_peak == pytest.approx(float(np.max(res.rotor_speeds)))
    assert c.thrust_to_weight == pytest.approx(c.U_peak[0] / HOVER_THRUST)
    assert c.tilt_peak_deg == pytest.approx(np.degrees(np.max(np.abs(res.state[:, 3:5]))))
    assert TrackingCost.from_dict(c.as_dict()) == c
    from plant_reference import speeds_squared

    w2 = speeds_squared(res.U)  # the + mixing, inverted independently of the engine
    assert_allclose(rotor_speeds_squared(res.U), w2, rtol=1e-9, atol=1e-6)
    assert_allclose(np.sqrt(np.clip(w2, 0, None)), res.rotor_speeds, rtol=1e-9, atol=1e-6)
    assert c.negative_thrust_time == pytest.approx(
        np.sum(np.any(w2 < 0, axis=1)) * 0.001, abs=0.0015
    )


def test_verdict_text():
    assert verdict("ok", 0.12534, 20.0, "") == "0.1253"
    assert (
        verdict("diverged", 1.0, 3.2, "|phi| reached pi/2")
        == "unstable (t = 3.2 s, |phi| reached pi/2)"
    )
    assert verdict("abandoned", 5.0, 7.0, "").startswith("> 5")


# --------------------------------------------------------------------------- tables


@pytest.mark.parametrize("which", ["nominal", "robust"])
def test_scenario_tables_have_all_controllers_and_both_columns(short_results, which):
    res = short_results[0] if which == "nominal" else short_results[1]
    t = tables.scenario_table(res)
    beyond = [c for c in pyquad.CONTROLLERS if c not in pyquad.PAPER_CONTROLLERS]
    assert [r[0] for r in t.rows] == [
        c.upper() + (" \u2020" if c in beyond else "") for c in pyquad.CONTROLLERS
    ]
    md, tex, text_csv = tables.to_markdown(t), tables.to_latex(t), tables.to_csv(t)
    for needle in (
        "ITSE (ours)",
        "ITSE (paper)",
        "Peak rotor speed",
        "Peak tilt",
        "U1 peak / RMS",
        "Peak T/W",
        "Negative rotor thrust",
    ):
        assert needle in md
        assert tables.latex_escape(needle) in tex
    rows = list(csv.DictReader(io.StringIO(text_csv)))
    assert [r["controller"] for r in rows] == list(pyquad.CONTROLLERS)
    for r in rows:
        assert r["paper_itse"] == paper_verdict(res.scenario, r["controller"])
        assert float(r["itse"]) == pytest.approx(res.row(r["controller"]).itse, rel=1e-15)
        for k in ("U1_peak", "U4_rms", "rotor_speed_peak", "tilt_peak_deg"):
            assert math.isfinite(float(r[k]))
    paper = PAPER_ITSE[res.scenario]
    cells = {r[0].split()[0]: r[2] for r in t.rows}
    for c in pyquad.PAPER_CONTROLLERS:
        assert ("unstable" if paper[c] is None else f"{paper[c]:.4f}") in cells[c.upper()]
    for c in beyond:  # the paper has no entry for a law beyond it
        assert cells[c.upper()] == "-"
    assert "Beyond the paper" in md and r"\dag{}" in tex
    assert tex.startswith(r"\begin{table}") and tex.rstrip().endswith(r"\end{table}")


def test_a_diverged_run_reads_unstable_with_time_and_reason(short_results):
    row = short_results[1].row("pid")
    assert row.status == "diverged"
    assert row.verdict == f"unstable (t = {row.t_end:.3g} s, {row.reason})"
    assert "reached pi/2" in row.reason
    md = tables.to_markdown(tables.scenario_table(short_results[1]))
    assert "unstable (t = " in md
    assert short_results[1].ranking()[-1] == "pid"  # unstable rank last
    tex = tables.to_latex(tables.scenario_table(short_results[1]))
    assert r"\textbar{}phi\textbar{}" in tex


def test_results_round_trip_through_json(short_results, tmp_path):
    for res in short_results:
        p = save_json(res, tmp_path / "r.json")
        back = load_result(p)
        assert back.rows == res.rows
        assert back.provenance["version"] == pyquad.__version__


# --------------------------------------------------------------------------- Monte Carlo


def test_monte_carlo_statistics_match_single_runs(example_set):
    gs = _with({c: example_set[c] for c in ("bsc", "pid")}, "pid", _unstable_pid())
    mc = monte_carlo(gs, [0, 3, 5], duration=SHORT)
    bsc = mc.row("bsc")
    g = gs["bsc"].gains
    itse = [pyquad.simulate("bsc", g, "robust", SHORT, seed=s).itse for s in (0, 3, 5)]
    assert_allclose(bsc.itse, itse, rtol=1e-12)
    assert bsc.mean == pytest.approx(np.mean(itse))
    assert bsc.std == pytest.approx(np.std(itse, ddof=1))
    assert bsc.worst == pytest.approx(max(itse))
    assert bsc.worst_seed == (0, 3, 5)[int(np.argmax(itse))]
    assert bsc.unstable_share == 0.0
    pid = mc.row("pid")
    assert pid.unstable_share == 1.0 and math.isnan(pid.mean)
    t = tables.montecarlo_table(mc)
    assert "3/3 (100 %)" in tables.to_markdown(t)
    assert len(set(bsc.itse)) == 3  # the seeds really change the disturbance


def test_monte_carlo_with_a_rotor_limit(example_set, tmp_path):
    gs = {"bsc": example_set["bsc"]}
    mc = monte_carlo(gs, 2, duration=SHORT, max_rotor_speed=900.0)
    g = gs["bsc"].gains[None, :]
    ref = [
        pyquad.evaluate("bsc", g, "robust", SHORT, seed=s, max_rotor_speed=900.0) for s in (0, 1)
    ]
    assert mc.row("bsc").itse == tuple(float(r.itse[0]) for r in ref)
    free = monte_carlo(gs, 2, duration=SHORT)
    assert free.row("bsc").itse != mc.row("bsc").itse
    assert mc.max_rotor_speed == 900.0 and mc.provenance["max_rotor_speed"] == 900.0
    back = load_result(save_json(mc, tmp_path / "mc.json"))
    assert back == mc and back.max_rotor_speed == 900.0
    # Without a limit the file is the one it always was: no key for it at all.
    assert "max_rotor_speed" not in free.as_dict()
    assert "max_rotor_speed" not in free.provenance
    paths = write_montecarlo(mc, tmp_path / "out", figures=False)
    assert tmp_path / "out" / "montecarlo_limited.json" in paths


def test_monte_carlo_table_has_all_controllers(short_results):
    t = tables.montecarlo_table(short_results[2])
    assert [r[0] for r in t.rows] == [tables.controller_cell(c) for c in pyquad.CONTROLLERS]
    for col in ("Mean ITSE", "Std ITSE", "Worst ITSE (seed)", "Unstable", "Paper, Table 4"):
        assert col in t.columns


# --------------------------------------------------------------------------- figures


def _assert_image(path: Path) -> None:
    import matplotlib.image as mpimg

    assert path.is_file() and path.stat().st_size > 1000, path
    if path.suffix == ".png":
        img = mpimg.imread(path)
        assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 200
        assert float(np.std(img)) > 0.01  # not blank
    else:
        data = path.read_bytes()
        assert data.startswith(b"%PDF") and b"%%EOF" in data[-64:]


def test_figures_are_valid_images(short_results, tmp_path):
    from pyquad.render import figures

    nom, rob, mc = short_results
    paths = figures.overlay_figure(nom.runs, tmp_path / "fig4", "Figure 4")
    paths += figures.overlay_figure(rob.runs, tmp_path / "fig5", "Figure 5")  # one diverged run
    paths += figures.controller_figure(rob.runs["bsc"], tmp_path / "bsc")
    paths += figures.boxplot_figure(mc, tmp_path / "box")
    assert {p.suffix for p in paths} == {".png", ".pdf"}
    assert len(paths) == 8
    for p in paths:
        _assert_image(p)


# --------------------------------------------------------------------------- CLI


def test_cli_tables_write_all_formats(tmp_path):
    out = tmp_path / "out"
    r = _run(["nominal", "--example-gains", "--duration", str(SHORT), "--out", str(out)])
    assert r.exit_code == 0, r.output
    for c in pyquad.CONTROLLERS:
        assert f"| {tables.controller_cell(c)} |" in r.output
    for ext in ("md", "csv", "tex", "json"):
        assert (out / f"table3_nominal.{ext}").is_file()
    for ext in ("png", "pdf"):
        _assert_image(out / f"figure4_nominal.{ext}")
        for c in pyquad.CONTROLLERS:
            _assert_image(out / "runs" / f"nominal_{c}.{ext}")
    prov = json.loads((out / "table3_nominal.json").read_text())["provenance"]
    assert prov["command"].startswith("quadbench nominal --example-gains")
    r = _run(
        [
            "robustness",
            "--example-gains",
            "--duration",
            str(SHORT),
            "--out",
            str(out),
            "--seed",
            "4",
            "--no-figures",
        ]
    )
    assert r.exit_code == 0, r.output
    assert json.loads((out / "table4_robust.json").read_text())["seed"] == 4
    assert not (out / "figure5_robust.png").exists()
    r = _run(
        [
            "montecarlo",
            "--example-gains",
            "--duration",
            str(SHORT),
            "--out",
            str(out),
            "--seeds",
            "2",
        ]
    )
    assert r.exit_code == 0, r.output
    assert "Mean ITSE" in r.output
    _assert_image(out / "montecarlo_boxplot.png")


def test_cli_rotor_speed_limit(tmp_path):
    r = _run(
        [
            "robustness",
            "--example-gains",
            "--duration",
            str(SHORT),
            "--out",
            str(tmp_path),
            "--max-rotor-speed",
            "900",
            "--no-figures",
        ]
    )
    assert r.exit_code == 0, r.output
    got = load_result(tmp_path / "table4_robust_limited.json")
    assert got.max_rotor_speed == 900.0 and "limited to 900 rad/s" in r.output
    for row in got.rows:
        assert row.cost.rotor_speed_peak <= 900.0 * (1 + 1e-12)


def test_cli_montecarlo_rotor_speed_limit(tmp_path):
    args = ["montecarlo", "--example-gains", "--ctrl", "bsc", "--seeds", "2"]
    args += ["--duration", str(SHORT), "--out", str(tmp_path), "--no-figures"]
    r = _run([*args, "--max-rotor-speed", "900"])
    assert r.exit_code == 0, r.output
    got = load_result(tmp_path / "montecarlo_limited.json")
    assert got.max_rotor_speed == 900.0
    assert "--max-rotor-speed 900.0" in got.provenance["command"]
    ref = monte_carlo(load_gains_set(None, ["bsc"], example=True), 2, duration=SHORT)
    assert got.row("bsc").itse != ref.row("bsc").itse
    assert not (tmp_path / "montecarlo.json").exists()


def test_cli_gains_dir_in_tune_layout(tmp_path):
    for c in pyquad.CONTROLLERS:
        pyquad.save_gains(tmp_path / "g" / c / "gains.json", c, pyquad.example_gains(c), seed=7)
    r = _run(
        [
            "nominal",
            "--gains-dir",
            str(tmp_path / "g"),
            "--duration",
            str(SHORT),
            "--out",
            str(tmp_path / "o"),
            "--no-figures",
        ]
    )
    assert r.exit_code == 0, r.output
    got = json.loads((tmp_path / "o" / "table3_nominal.json").read_text())
    ref = nominal_table(load_gains_set(example=True), duration=SHORT)
    assert [row["itse"] for row in got["rows"]] == [row.itse for row in ref.rows]
    assert got["provenance"]["gains"]["bsc"]["seed"] == 7


def _bad(tmp_path: Path, args: list[str]):
    r = CliRunner().invoke(cli, args)
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output
    assert isinstance(r.exception, SystemExit)
    return r.output


def test_cli_bad_options_give_clear_errors(tmp_path):
    base = ["--duration", str(SHORT), "--out", str(tmp_path / "o"), "--no-figures"]
    out = _bad(tmp_path, ["nominal", "--ctrl", "nolaw", *base])
    assert "nolaw" in out and "bsc" in out
    missing = tmp_path / "nowhere"
    out = _bad(tmp_path, ["robustness", "--gains-dir", str(missing), *base])
    assert "nowhere" in out and "does not exist" in out
    gdir = tmp_path / "g"
    (gdir / "bsc").mkdir(parents=True)
    out = _bad(tmp_path, ["nominal", "--gains-dir", str(gdir), "--ctrl", "pid", *base])
    assert "no gains for pid" in out
    (gdir / "bsc" / "gains.json").write_text("{not json")
    out = _bad(tmp_path, ["nominal", "--gains-dir", str(gdir), "--ctrl", "bsc", *base])
    assert "gains.json" in out and "not valid JSON" in out
    pyquad.save_gains(gdir / "bsc" / "gains.json", "smc", pyquad.example_gains("smc"))
    out = _bad(tmp_path, ["montecarlo", "--gains-dir", str(gdir), "--ctrl", "bsc", *base])
    assert "gains.json" in out and "'smc'" in out and "expected 'bsc'" in out
    short = {"controller": "bsc", "gains": {"x.a1": 1}}
    (gdir / "bsc" / "gains.json").write_text(json.dumps(short))
    out = _bad(tmp_path, ["nominal", "--gains-dir", str(gdir), "--ctrl", "bsc", *base])
    assert "gains.json" in out and "missing" in out
    out = _bad(tmp_path, ["nominal", "--gains-dir", str(gdir), "--example-gains", *base])
    assert "only one of --gains-dir, --gains-set and --example-gains" in out
    out = _bad(tmp_path, ["nominal", "--gains-set", "nope", *base])
    assert "gains set: unknown name 'nope'" in out and "paper-league" in out
    out = _bad(tmp_path, ["reproduce", "--budget", "huge", "--out", str(tmp_path / "r")])
    assert "huge" in out


# --------------------------------------------------------------------------- shipped results


@pytest.mark.parametrize("command,name", [("robustness", "robust"), ("nominal", "nominal")])
def test_shipped_gains_reproduce_the_committed_numbers(tmp_path, command, name):
    r = _run([command, "--out", str(tmp_path), "--no-figures"])
    assert r.exit_code == 0, r.output
    got = load_result(tmp_path / f"{STEMS[name]}.json")
    ref = committed_result(name)
    assert [row.controller for row in got.rows] == list(pyquad.CONTROLLERS)
    for g, c in zip(got.rows, ref.rows):
        assert (g.controller, g.status, g.reason) == (c.controller, c.status, c.reason)
        assert_allclose(g.itse, c.itse, rtol=1e-9, err_msg=g.controller)
        assert_allclose(g.t_end, c.t_end, rtol=1e-12)
        assert_allclose(g.cost.U_peak, c.cost.U_peak, rtol=1e-9)
        assert_allclose(g.cost.rotor_speed_peak, c.cost.rotor_speed_peak, rtol=1e-9)
        assert_allclose(g.cost.tilt_peak_deg, c.cost.tilt_peak_deg, rtol=1e-9)
        assert_allclose(g.cost.negative_thrust_time, c.cost.negative_thrust_time, atol=1e-12)
    for ctrl in pyquad.CONTROLLERS:
        assert got.provenance["gains"][ctrl]["source"] == ref.provenance["gains"][ctrl]["source"]


def test_shipped_gains_reproduce_the_committed_monte_carlo():
    ref = committed_result("montecarlo")
    got = monte_carlo(load_gains_set(), ref.seeds, duration=ref.duration, dt=ref.dt)
    for g, c in zip(got.rows, ref.rows):
        assert g.status == c.status
        assert_allclose(g.itse, c.itse, rtol=1e-9, err_msg=g.controller)


# --------------------------------------------------------------------------- reproduce


def test_budgets():
    assert BUDGETS["paper"].population == 80 and BUDGETS["paper"].iterations == 1000
    b = get_budget("quick", population=4, iterations=2)
    assert (b.population, b.iterations) == (4, 2)
    with pytest.raises(ValueError, match="budget"):
        get_budget("enormous")


def test_reproduce_smoke_tiny_budget(tmp_path):
    out = tmp_path / "rep"
    r = _run(
        [
            "reproduce",
            "--population",
            "6",
            "--iterations",
            "1",
            "--duration",
            "1",
            "--seeds",
            "2",
            "--workers",
            "1",
            "--quiet",
            "--out",
            str(out),
        ]
    )
    assert r.exit_code == 0, r.output
    report = (out / "report.md").read_text()
    for c in pyquad.CONTROLLERS:
        assert f"| {c.upper()} |" in report
        _, gains = pyquad.load_gains(out / "tuning" / c / "gains.json")
        assert len(gains) == len(pyquad.param_spec(c))
    for needle in (
        "Table 3",
        "Table 4",
        "Monte Carlo",
        "Provenance",
        "6 x 1",
        "quadbench reproduce --population 6 --iterations 1",
    ):
        assert needle in report
    # every file the report links to exists
    import re

    for link in re.findall(r"\]\(([^)]+)\)", report):
        assert (out / link).is_file(), link
    assert "rotor-speed limit" in report
    for stem in (
        "table3_nominal",
        "table4_robust",
        "montecarlo",
        "table3_nominal_limited",
        "table4_robust_limited",
    ):
        assert (out / f"{stem}.md").is_file()
    _assert_image(out / "figure4_nominal.png")
    _assert_image(out / "figure5_robust.pdf")
    _assert_image(out / "montecarlo_boxplot.png")
    # index.html beside it: the figures and two clips per law (nominal, realistic) embedded
    page = (out / "index.html").read_text()
    n = len(pyquad.CONTROLLERS)
    assert page.count("<video ") == 2 * n and page.count('src="data:video/mp4;base64,') == 2 * n
    assert page.count('<img src="data:image/png;base64,') >= 3 and "Provenance" in page


def test_reproduce_smoke_with_a_rotor_limit(tmp_path):
    out = tmp_path / "rep"
    args = ["reproduce", "--population", "6", "--iterations", "1", "--duration", "1"]
    args += ["--seeds", "2", "--workers", "1", "--quiet", "--no-figures", "--out", str(out)]
    r = _run([*args, "--max-rotor-speed", "1277"])
    assert r.exit_code == 0, r.output
    # Every controller was tuned with the limit: its gains file says so and reproduces.
    for c in pyquad.CONTROLLERS:
        doc = json.loads((out / "tuning" / c / "gains.json").read_text())
        assert doc["max_rotor_speed"] == 1277.0
        assert "--max-rotor-speed 1277 " in doc["command"]
        sim = pyquad.simulate(c, doc["gains"], duration=1.0, max_rotor_speed=1277.0)
        assert sim.cost == pytest.approx(doc["itse"], rel=1e-12)
    # ... and every table and the Monte Carlo study ran with it (and nothing without it).
    for stem in ("table3_nominal_limited", "table4_robust_limited", "montecarlo_limited"):
        got = load_result(out / f"{stem}.json")
        assert got.max_rotor_speed == 1277.0, stem
        assert got.provenance["max_rotor_speed"] == 1277.0
    for stem in ("table3_nominal", "table4_robust", "montecarlo"):
        assert not (out / f"{stem}.json").exists(), stem
    nom = load_result(out / "table3_nominal_limited.json")
    for row in nom.rows:
        assert row.cost.rotor_speed_peak <= 1277.0 * (1 + 1e-12)
        tuned = json.loads((out / "tuning" / row.controller / "gains.json").read_text())
        if row.status == "ok":
            assert row.itse == pytest.approx(tuned["itse"], rel=1e-12)
    report = (out / "report.md").read_text()
    assert "quadbench reproduce" in report and "--max-rotor-speed 1277.0" in report
    assert "Rotor-speed limit (not in the paper): rotor speeds limited to 1277 rad/s" in report
    assert "Monte Carlo robustness, rotors limited to 1277 rad/s" in report
    assert "the same gains with a rotor-speed limit" not in report  # no separate check
    import re

    for link in re.findall(r"\]\(([^)]+)\)", report):
        assert (out / link).is_file(), link
    # A resume with another limit is refused, naming the field.
    # (a refused checkpoint is a run failure, exit status 1, as for quadbench tune)
    r2 = CliRunner().invoke(cli, [*args, "--max-rotor-speed", "900", "--resume"])
    assert r2.exit_code == 1 and "max_rotor_speed=1277.0" in r2.output
    r3 = CliRunner().invoke(cli, [*args, "--max-rotor-speed", "0"])
    assert r3.exit_code == 2 and "--max-rotor-speed" in r3.output
    with pytest.raises(ValueError, match="max_rotor_speed: nan is not allowed"):
        reproduce("quick", tmp_path / "nan", max_rotor_speed=math.nan, progress=False)
    assert not (tmp_path / "nan").exists()

"""Rows of their own scenario and seed in one batched engine call (``pyquad.rows``,
``_core.evaluate_rows``, ``Evaluator.each``): every row equals one scalar
``pyquad.evaluate`` call, bit for bit, for all six laws over built-in and modified
scenarios and seeds (diverged and abandoned rows included), and a map (CLI, small grid)
writes the same files whether ``each`` flies its rows batched or one scalar call per row
(QUADBENCH_EACH=calls, the path before rows were batched)."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner
from quadbench_cli.main import cli

import pyquad
from pyquad import _core
from pyquad.engine import EFFORTS
from pyquad.gains import example_gains
from pyquad.parallel import Evaluator, each_path
from pyquad.rows import evaluate_rows
from pyquad.scenarios import builtin_scenarios, load_scenario
from pyquad.studies import margin_axes as ax

SHORT = 1.0  # s
NAMES = ("nominal", "robust", "realistic", "gusty", "payload", "realistic-step", "figure8")


def _scenarios() -> list:
    """Built-in names and modified scenarios: masses, disturbances, delays, lags, caps,
    noise (the margins' axes), over the paper's plant and the rigid body."""
    names = [n for n in NAMES if n in builtin_scenarios()]
    robust, realistic = load_scenario("robust"), load_scenario("realistic")
    changed = [
        ax.with_value(robust, "mass", 1.4),
        ax.with_value(robust, "disturbance", 3.0),
        ax.with_value(ax.with_value(robust, "mass", 0.6), "disturbance", 0.0),
        ax.with_value(robust, "noise", 2.0),
        ax.with_value(robust, "delay", 6.0),
        ax.with_value(robust, "tau", 20.0),
        ax.with_value(realistic, "mass", 1.2),
        ax.with_value(realistic, "noise", 3.0),
        ax.with_value(realistic, "cap", 1.1 * ax.hover_speed(dict(realistic.data))),
    ]
    return [*names, *changed]


def _rows(law: str, n: int, rng: np.random.Generator):
    """n gains rows around the example gains (some far off: they diverge), a scenario, a
    seed and a threshold (a few small: abandoned) each."""
    spec = pyquad.param_spec(law)
    g = example_gains(law)
    scale = np.where(rng.random((n, 1)) < 0.75, rng.uniform(0.7, 1.3, (n, len(g))),
                     rng.uniform(0.05, 6.0, (n, len(g))))  # fmt: skip
    gains = np.clip(g * scale, spec.lower, spec.upper)
    pool = _scenarios()
    scenarios = [pool[i] for i in rng.integers(0, len(pool), n)]
    seeds = [int(s) for s in rng.integers(0, 4, n)]
    th = [float(rng.uniform(1e-4, 1e-2)) if rng.random() < 0.2 else None for _ in range(n)]
    return gains, scenarios, seeds, th


def _one_by_one(law, gains, scenarios, seeds, th):
    return [
        pyquad.evaluate(law, g[None, :], sc, SHORT, 0.001, s,
                        None if t is None else [t], engine="scalar")
        for g, sc, s, t in zip(gains, scenarios, seeds, th)
    ]  # fmt: skip


def _bits(a) -> bytes:
    return np.ascontiguousarray(np.asarray(a, dtype=float)).tobytes()


def _assert_same(got, want) -> None:
    assert list(got.status) == [w.status[0] for w in want]
    for field in ("itse", "cost", "t_end"):
        assert _bits(getattr(got, field)) == _bits([getattr(w, field)[0] for w in want]), field
    assert list(got.steps) == [int(w.steps[0]) for w in want]
    for k in EFFORTS:
        assert _bits(got.effort[k]) == _bits([w.effort[k][0] for w in want]), k


@pytest.mark.parametrize("law", pyquad.CONTROLLERS)
def test_rows_of_their_own_scenario_and_seed_equal_one_scalar_call_each(law):
    assert _core.simd_target() != "scalar"
    rng = np.random.default_rng(pyquad.CONTROLLERS.index(law))
    gains, scenarios, seeds, th = _rows(law, 24, rng)
    want = _one_by_one(law, gains, scenarios, seeds, th)
    statuses = {w.status[0] for w in want}
    assert "ok" in statuses and len(statuses) >= 2  # rows that end in more than one way
    # A law without lane code (mpc) flies batched too: its scalar code stepped lane by lane.
    for engine, threads in (("batched", 1), ("batched", 3), ("scalar", 1), ("auto", 2)):
        # threads: kernels flying the rows at once, sharing the setups' tables
        got = evaluate_rows(law, gains, scenarios, seeds, th, duration=SHORT, dt=0.001,
                            engine=engine, threads=threads)  # fmt: skip
        _assert_same(got, want)
    with Evaluator(law, "robust", SHORT, 0.001, workers=2) as ev:
        _assert_same(ev.each(gains, scenarios, seeds, th), want)


def test_each_on_threads_serial_and_processes_in_both_paths(monkeypatch):
    rng = np.random.default_rng(3)
    gains, scenarios, seeds, th = _rows("ismc", 9, rng)
    want = _one_by_one("ismc", gains, scenarios, seeds, th)
    for path in ("rows", "calls"):
        monkeypatch.setenv("QUADBENCH_EACH", path)
        assert each_path() == path
        for workers, pool in ((1, "auto"), (3, "threads"), (2, "processes")):
            with Evaluator("ismc", "robust", SHORT, 0.001, workers=workers, pool=pool) as ev:
                _assert_same(ev.each(gains, scenarios, seeds, th), want)
    monkeypatch.setenv("QUADBENCH_EACH", "other")
    with pytest.raises(ValueError, match="QUADBENCH_EACH"):
        each_path()


def test_a_rotor_limit_and_the_scenarios_own_run_settings():
    sc = load_scenario("robust")
    g = np.repeat(example_gains("bsc")[None, :], 3, axis=0)
    got = evaluate_rows("bsc", g, [sc, "nominal", sc], [0, 1, 2], max_rotor_speed=1350.0,
                        duration=SHORT, dt=0.001)  # fmt: skip
    flights = ((sc, 0), ("nominal", 1), (sc, 2))
    want = [pyquad.evaluate("bsc", g[:1], s, SHORT, 0.001, seed, max_rotor_speed=1350.0,
                            engine="scalar") for s, seed in flights]  # fmt: skip
    _assert_same(got, want)
    with pytest.raises(ValueError, match="as many scenarios"):
        evaluate_rows("bsc", g, [sc], [0, 1, 2])
    with pytest.raises(ValueError, match="thresholds\\[1\\]"):
        evaluate_rows("bsc", g, [sc] * 3, [0] * 3, [None, -1.0, None], duration=SHORT)
    assert len(evaluate_rows("bsc", np.zeros((0, g.shape[1])), [], [])) == 0


def test_a_map_writes_the_same_files_batched_and_one_call_per_row(tmp_path, monkeypatch):
    files = {}
    for path in ("calls", "rows"):
        monkeypatch.setenv("QUADBENCH_EACH", path)
        (tmp_path / path).mkdir()
        monkeypatch.chdir(tmp_path / path)  # the same --out in both commands (provenance)
        out = tmp_path / path / "o"
        args = ["map", "--ctrl", "pid", "--ctrl", "geo", "--points", "4", "--seeds", "3",
                "--duration", "1.5", "--workers", "2", "--no-figures", "--no-progress",
                "--out", "o"]  # fmt: skip
        r = CliRunner().invoke(cli, args)
        assert r.exit_code == 0, r.output
        files[path] = {p.name: p.read_bytes() for p in sorted(out.iterdir()) if p.is_file()}
    assert set(files["calls"]) == set(files["rows"]) and "map_pid.csv" in files["rows"]
    for name in files["rows"]:
        assert files["rows"][name] == files["calls"][name], name


def test_a_maps_row_cells_are_cell_scenarios():
    """The map makes each column (the base at one x value) once: its cells are those of
    ``map_grid.cell_scenario``, as before."""
    from pyquad.studies import map_grid as mg
    from pyquad.studies.maps import _columns, _row_cells

    sc = load_scenario("robust")
    xa = mg.plan_axis(sc, "mass", None, 5, "x_range")
    ya = mg.plan_axis(sc, "cap", None, 4, "y_range")
    cols = _columns(sc, xa)
    for j in range(4):
        got = _row_cells(sc, xa, ya, j, cols)
        want = [mg.cell_scenario(sc, "mass", v, "cap", ya.values[j]) for v in xa.values]
        for g, w in zip(got, want):
            assert g is None if mg.derived_unstable(w) else dict(g.data) == dict(w.data)

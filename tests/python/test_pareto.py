"""quadbench pareto: the front of a synthetic problem with a known front (ZDT1) through the
same loop and checkpoint, non-domination of the returned set against every evaluated point,
stable points only, the knee, exact resume, 1 and 2 workers alike, clear errors."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import pyquad
from pyquad.optim.nsga import Nsga2, knee_index, nondominated
from pyquad.results.pareto import EFFORT_LABELS, ParetoFront, parse_budgets
from pyquad.studies import pareto_store as store
from pyquad.studies.pareto import front_indices, pareto, search
from pyquad.studies.pareto_fronts import fronts
from pyquad.tuning import TuningError
from pyquad.tuning.effort import EFFORT_BOUNDS
from pyquad.tuning.errors import CheckpointError

N_VAR = 6


def zdt1(x: np.ndarray):
    """ZDT1 (Zitzler, Deb, Thiele 2000): the front is f2 = 1 - sqrt(f1), f1 in [0, 1],
    reached where x[1:] = 0 (g = 1)."""
    g = 1.0 + 9.0 * x[:, 1:].mean(axis=1)
    f = np.column_stack([x[:, 0], g * (1.0 - np.sqrt(x[:, 0] / g))])
    return f, np.zeros(len(x)), f


def run_zdt1(run_dir, generations, stop_after=None, resume=False):
    opt = Nsga2(np.zeros(N_VAR), np.ones(N_VAR), 40, 7)
    settings = {"problem": "zdt1", "population": 40, "seed": 7, "generations": generations}
    run_dir.mkdir(parents=True, exist_ok=True)
    if resume:
        state = store.resume(run_dir, settings, opt, generations)
    else:
        state = store.ParetoState(store.Archive.empty(N_VAR, 2))
    search(opt, zdt1, generations, run_dir, settings, state, stop_after=stop_after)
    return opt, state


def test_the_zdt1_front_is_recovered(tmp_path):
    _, state = run_zdt1(tmp_path / "z", 80)
    idx = front_indices(state.archive)
    f = state.archive.f[idx]
    # Distances between the front found and the true one, densely sampled.
    t = np.linspace(0, 1, 2001)
    true = np.column_stack([t, 1 - np.sqrt(t)])
    d = np.linalg.norm(f[:, None, :] - true[None, :, :], axis=2)
    to_true = d.min(axis=1)  # each point found: how far from the true front
    assert np.mean(to_true) < 0.01 and np.quantile(to_true, 0.95) < 0.02
    assert d.min(axis=0).max() < 0.05  # the true front is covered end to end


def test_a_resumed_run_equals_the_uninterrupted_one_bit_for_bit(tmp_path):
    whole, ws = run_zdt1(tmp_path / "whole", 12)
    run_zdt1(tmp_path / "cut", 12, stop_after=5)
    with pytest.raises(CheckpointError, match="generations"):  # asks for fewer than done
        run_zdt1(tmp_path / "cut", 2, resume=True)
    cut, cs = run_zdt1(tmp_path / "cut", 12, resume=True)
    for k, v in whole.population_arrays().items():
        assert np.array_equal(v, cut.population_arrays()[k]), k
    for k in ("x", "f", "cv", "gen"):
        assert np.array_equal(getattr(ws.archive, k), getattr(cs.archive, k)), k
    assert ws.history == cs.history


def test_nondominated_matches_a_brute_force_check():
    rng = np.random.default_rng(1)
    F = np.round(rng.random((200, 2)), 2)  # ties and duplicates on purpose
    keep = set(nondominated(F).tolist())
    for i, f in enumerate(F):
        dominated = any((g <= f).all() and (g < f).any() for g in F)
        first = not any((F[j] == f).all() for j in range(i))
        assert (i in keep) == (not dominated and first)


def test_the_knee_is_the_farthest_point_from_the_extremes_line():
    # On f2 = 1 - sqrt(f1) (already in [0, 1]) the distance to f1 + f2 = 1 is
    # (sqrt(f1) - f1) / sqrt(2), largest at f1 = 1/4.
    f1 = np.linspace(0, 1, 101)
    F = np.column_stack([f1, 1 - np.sqrt(f1)])
    assert f1[knee_index(F)] == pytest.approx(0.25)
    # A straight front has no knee on the ideal side: the lowest first objective.
    assert knee_index(np.column_stack([f1, 1 - f1])) == 0


def small(tmp_path, name, **kw):
    args = dict(population=10, generations=2, duration=1.0, workers=1, progress=False)
    args["figures"] = kw.pop("figures", False)
    args.update(kw)
    return pareto("bsc", out_dir=tmp_path / name, **args)


def test_the_front_is_stable_and_undominated_by_every_evaluated_point(tmp_path):
    front = small(tmp_path, "a")
    doc, arrays = store.read_checkpoint(tmp_path / "a" / "nominal" / "bsc", store.FORMAT)
    F, cv = arrays["archive_f"], arrays["archive_cv"]
    assert len(front) >= 1 and len(F) == 30
    for i in range(len(front)):  # by no evaluated point, stable or not
        p = np.array([front.itse[i], front.effort[i]])
        assert not np.any(np.all(F <= p, axis=1) & np.any(F < p, axis=1))
        row = np.flatnonzero(np.all(arrays["archive_x"] == front.gains[i], axis=1))
        assert len(row) >= 1 and np.all(cv[row] == 0)  # archived as stable
        for j in range(len(front)):  # nor by another point of the front
            q = np.array([front.itse[j], front.effort[j]])
            assert not (np.all(q <= p) and np.any(q < p))
    # Every point of the front flies stable, with the ITSE and effort reported.
    res = pyquad.evaluate("bsc", front.gains, "nominal", 1.0, 0.001, 0)
    assert list(res.status) == ["ok"] * len(front)
    np.testing.assert_allclose(res.itse, front.itse, rtol=1e-12)
    mass = pyquad.engine.resolve_scenario("nominal").data["plant"]["mass"]
    np.testing.assert_allclose(res.effort["peak_thrust"] / (mass * 9.81), front.effort)
    assert np.all(np.diff(front.effort) > 0) and np.all(np.diff(front.itse) < 0)


def test_outputs_are_gains_files_and_load_back(tmp_path):
    front = small(tmp_path, "o", figures=True)
    d = tmp_path / "o" / "nominal" / "bsc"
    name, knee = pyquad.load_gains(d / "knee.json")
    assert name == "bsc" and np.array_equal(knee, front.gains[front.knee])
    rows = (d / "front.csv").read_text().splitlines()
    assert len(rows) == len(front) + 1
    for i, row in enumerate(rows[1:]):
        gains_file = row.split(",")[4]
        assert np.array_equal(pyquad.load_gains(d / gains_file)[1], front.gains[i])
    doc = json.loads((d / "front.json").read_text())
    assert ParetoFront.from_dict(doc).itse.tolist() == front.itse.tolist()
    for i, point in enumerate(doc["points"]):
        assert np.array_equal(pyquad.gains.parse_gains(point)[1], front.gains[i])
    assert (d / "front.png").stat().st_size > 0


def test_fronts_are_identical_for_one_and_two_workers_and_after_resume(tmp_path):
    one = small(tmp_path, "w1", generations=3)
    two = small(tmp_path, "w2", generations=3, workers=2)
    small(tmp_path, "r", generations=1)
    with pytest.raises(CheckpointError, match="already holds a Pareto run"):
        small(tmp_path, "r", generations=3)
    with pytest.raises(CheckpointError, match="effort="):
        small(tmp_path, "r", generations=3, resume=True, effort="rotor_energy")
    resumed = small(tmp_path, "r", generations=3, resume=True)
    for f in (two, resumed):
        assert np.array_equal(f.gains, one.gains) and np.array_equal(f.itse, one.itse)
        assert f.knee == one.knee and f.evaluations == one.evaluations == 40


def test_a_corrupted_checkpoint_is_refused(tmp_path):
    small(tmp_path, "c", generations=1)
    ckpt = tmp_path / "c" / "nominal" / "bsc" / "checkpoint.json"
    ckpt.write_text(ckpt.read_text().replace('"generation": 2', '"generation": 3'))
    with pytest.raises(CheckpointError, match="digest"):
        small(tmp_path, "c", generations=3, resume=True)


@pytest.mark.parametrize(
    "kw,words",
    [
        ({"effort": "thrust"}, "effort: unknown name 'thrust'; allowed: peak_tw"),
        ({"population": 2}, "population: 2 is not allowed"),
        ({"scenario": "windy"}, "windy"),
        ({"generations": -1}, "generations: -1"),
    ],
)
def test_bad_options_are_refused_by_name(tmp_path, kw, words):
    with pytest.raises(TuningError, match=words):
        small(tmp_path, "bad", **kw)
    assert not (tmp_path / "bad").exists()


@pytest.mark.parametrize("bad", ["1.5,abc", "0", "-2", "nan", "", "2,,3"])
def test_malformed_budgets_are_refused(bad):
    with pytest.raises(ValueError, match="budgets: .* allowed: comma-separated numbers > 0"):
        parse_budgets(bad)
    assert parse_budgets("4, 1.5,inf,2") == (1.5, 2.0, 4.0, math.inf)


def test_the_budget_table_takes_the_best_itse_within_each_budget(tmp_path):
    res = fronts(["bsc", "pid"], budgets="1.5,3,inf", **_small_kw(tmp_path))
    for front, (name, values) in zip(res.fronts, res.table()):
        assert name == front.controller
        for b, v in zip(res.budgets, values):
            fits = front.itse[front.effort <= b]
            assert v == (fits.min() if len(fits) else None)
    out = tmp_path / "f" / "nominal"
    assert {"fronts_budgets.md", "fronts_budgets.csv", "fronts_budgets.json"} <= {
        p.name for p in out.iterdir()
    }
    with pytest.raises(CheckpointError, match="already holds"):
        fronts(["pid"], **_small_kw(tmp_path))


def _small_kw(tmp_path):
    return dict(
        out_dir=tmp_path / "f", population=6, generations=1, duration=1.0, workers=1,
        progress=False, figures=False,
    )  # fmt: skip


def test_effort_names_are_those_of_tune():
    assert tuple(EFFORT_LABELS) == tuple(EFFORT_BOUNDS)


def test_a_python_law_gets_a_front(tmp_path):
    from pathlib import Path

    law = f"{Path(__file__).with_name('python_laws.py')}:Hover"
    front = pareto(law, out_dir=tmp_path, population=6, generations=1, duration=0.2,
                   workers=1, progress=False, figures=False)  # fmt: skip
    assert front.controller == "hover" and len(front) >= 1
    label, gains = pyquad.load_gains(tmp_path / "nominal" / "hover" / "knee.json", law)
    assert label == "hover" and np.array_equal(gains, front.gains[front.knee])


def test_ctrl_c_leaves_a_checkpoint_that_resumes_to_the_uninterrupted_front(tmp_path, monkeypatch):
    from pyquad.studies import pareto as study
    from pyquad.tuning import TuningInterrupted

    whole = small(tmp_path, "whole", generations=3)
    calls = {"n": 0}
    real = study.ControllerObjectives.__call__

    def interrupted(self, x):
        calls["n"] += 1
        if calls["n"] == 3:  # during generation 2
            raise KeyboardInterrupt
        return real(self, x)

    monkeypatch.setattr(study.ControllerObjectives, "__call__", interrupted)
    with pytest.raises(TuningInterrupted, match="--resume") as exc:
        small(tmp_path, "cut", generations=3)
    assert exc.value.generation == 2 and "quadbench pareto --ctrl bsc" in exc.value.resume_command
    monkeypatch.setattr(study.ControllerObjectives, "__call__", real)
    resumed = small(tmp_path, "cut", generations=3, resume=True)
    assert np.array_equal(resumed.gains, whole.gains) and np.array_equal(resumed.itse, whole.itse)
    assert resumed.evaluations == whole.evaluations


def test_another_effort_measure_is_the_engines_own(tmp_path):
    front = small(tmp_path, "e", effort="thrust_rms", generations=1)
    assert front.effort_name == "thrust_rms" and len(front) >= 1
    res = pyquad.evaluate("bsc", front.gains, "nominal", 1.0, 0.001, 0)
    np.testing.assert_array_equal(res.effort["thrust_rms_deviation"], front.effort)
    res = fronts(["bsc"], **{**_small_kw(tmp_path), "out_dir": tmp_path / "g"}, effort="thrust_rms")
    assert res.budgets == (math.inf,) and res.table()[0][1] == [float(res.fronts[0].itse.min())]

"""The pieces of ``pyquad.tuning`` on their own: options, checkpoint store, generation loop."""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

from pyquad.parallel import Evaluator
from pyquad.tuning import (
    CheckpointStore,
    GenerationLoop,
    RunState,
    TuneOptions,
    TuningError,
    TuningInterrupted,
    read_checkpoint,
    tune,
    write_checkpoint,
)
from pyquad.tuning.cost import evaluate_generation, remaining_thresholds
from pyquad.tuning.store import MATCHED_FIELDS, check_match

TINY = {"population": 6, "iterations": 3, "duration": 0.5, "workers": 1, "progress": False}


def options(tmp_path: Path, **kw) -> TuneOptions:
    return TuneOptions.build("bsc", **dict(TINY, out_dir=tmp_path / "runs", **kw))


# --------------------------------------------------------------------------- options


def test_options_are_frozen_and_normalised(tmp_path):
    o = options(tmp_path, scenario=("nominal", "robust"), max_rotor_speed=1277)
    assert o.scenarios == ("nominal", "robust") and o.scenario == "nominal+robust"
    assert o.max_rotor_speed == 1277.0 and isinstance(o.max_rotor_speed, float)
    assert o.run_dir == tmp_path / "runs" / "bsc"
    assert o.executor == "serial"
    assert o.command == (
        "quadbench tune --ctrl bsc --scenario nominal --scenario robust --optimizer fpa-ga "
        "--population 6 --iterations 3 --seed 0 --duration 0.5 --max-rotor-speed 1277 "
        "--workers 1"
    )
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.seed = 3  # type: ignore[misc]
    assert options(tmp_path, command="mine").command == "mine"
    # two workers: threads for a built-in law (as the Evaluator picks), processes for a Python one
    assert options(tmp_path, workers=2).executor == "thread pool"
    pd = str(Path(__file__).resolve().parents[2] / "examples" / "pd.py") + ":PD"
    python_law = TuneOptions.build(pd, **dict(TINY, out_dir=tmp_path / "runs", workers=2))
    assert python_law.executor == "process pool"


def test_settings_hold_the_optimizers_defaults(tmp_path):
    o = options(tmp_path)
    s = o.settings(o.make_optimizer())
    assert list(s) == [
        "controller",
        "scenario",
        "optimizer",
        "optimizer_settings",
        "duration",
        "dt",
        "seed",
        "population",
        "iterations",
        "max_rotor_speed",
    ]
    assert s["scenario"] == "nominal" and s["optimizer_settings"]["switch_probability"] == 0.2
    # Every matched field is stored, but for the effort bounds, stored only when set.
    assert set(MATCHED_FIELDS) - {"max_effort", "scenario_seeds"} <= set(s)


@pytest.mark.parametrize(
    ("kw", "words"),
    [
        ({"controller": "nolaw"}, "controller: unknown name 'nolaw'"),
        ({"scenario": ("nominal", "nominal")}, "scenario: 'nominal' is given twice"),
        ({"optimizer": "pso"}, "optimizer: unknown name 'pso'"),
        ({"population": 4}, "population: 4 is not allowed; allowed: an integer >= 5"),
        ({"iterations": -1}, "iterations: -1 is not allowed"),
        ({"iterations": 2.5}, "iterations: 2.5 is not allowed"),
        ({"seed": True}, "seed: True is not allowed"),
        ({"workers": 0}, "workers: 0 is not allowed"),
        ({"duration": 0}, "duration: 0 is not allowed; allowed: a number > 0"),
        ({"dt": math.nan}, "dt: nan is not allowed"),
        ({"dt": 1.0}, r"dt: 1.0 is not allowed; allowed: 0 < dt <= duration \(0.5\)"),
        ({"max_rotor_speed": -5}, "max_rotor_speed: -5 is not allowed; allowed: None"),
    ],
)
def test_each_bad_option_is_named(tmp_path, kw, words):
    args = dict(TINY, out_dir=tmp_path / "runs")
    controller = kw.pop("controller", "bsc")
    with pytest.raises(TuningError, match=words):
        TuneOptions.build(controller, **{**args, **kw})
    assert not (tmp_path / "runs").exists()


def test_the_first_bad_option_in_signature_order_is_reported(tmp_path):
    with pytest.raises(TuningError, match="^population"):
        options(tmp_path, population=1, workers=0, duration=-1.0)


def test_unknown_optimizer_settings_are_refused_before_any_write(tmp_path):
    o = options(tmp_path, optimizer_settings={"no_such_setting": 1})
    with pytest.raises(TuningError, match="optimizer_settings"):
        o.make_optimizer()
    with pytest.raises(TuningError, match="optimizer_settings"):
        tune("bsc", **dict(TINY, out_dir=tmp_path / "t", optimizer_settings={"nope": 1}))
    assert not (tmp_path / "t").exists()


# --------------------------------------------------------------------------- store


def test_checkpoint_files_round_trip(tmp_path):
    arrays = {"x": np.arange(6.0).reshape(2, 3), "cost": np.array([0.5, np.inf])}
    doc = {
        "format": "quadbench-tune-checkpoint",
        "version": 1,
        "settings": {"seed": 1},
        "generation": 2,
        "history": [{"generation": 0}],
        "optimizer_state": {"rng": [1, 2]},
        "evaluations": 12,
        "wall_time": 0.25,
        "resumable": True,
    }
    write_checkpoint(tmp_path, doc, arrays)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["checkpoint.json", "checkpoint.npz"]
    back, got = read_checkpoint(tmp_path)
    assert back == dict(doc, arrays_sha256=back["arrays_sha256"])
    data = (tmp_path / "checkpoint.npz").read_bytes()
    assert back["arrays_sha256"] == hashlib.sha256(data).hexdigest()
    assert set(got) == set(arrays)
    for k in arrays:
        np.testing.assert_array_equal(got[k], arrays[k])
    (tmp_path / "checkpoint.json").write_text(json.dumps(dict(back, version=2)))
    with pytest.raises(TuningError, match="version 2 is not supported"):
        read_checkpoint(tmp_path)


@pytest.mark.parametrize("field", MATCHED_FIELDS)
def test_check_match_names_every_matched_field(tmp_path, field):
    wanted = {name: 1 for name in MATCHED_FIELDS}
    wanted["iterations"] = 5
    saved = dict(wanted, generations_done=3)
    check_match(tmp_path, saved, wanted)  # equal: no error
    with pytest.raises(TuningError, match=f"made with {field}=2, this run asks for {field}=1"):
        check_match(tmp_path, dict(saved, **{field: 2}), wanted)


def test_check_match_allows_more_iterations_not_fewer(tmp_path):
    wanted = dict.fromkeys(MATCHED_FIELDS, 0)
    check_match(tmp_path, dict(wanted, generations_done=4), dict(wanted, iterations=9))
    with pytest.raises(TuningError, match="already has 3 iterations"):
        check_match(tmp_path, dict(wanted, generations_done=4), dict(wanted, iterations=2))


def test_store_saves_and_resumes_the_optimizer_exactly(tmp_path):
    o = options(tmp_path)
    opt = o.make_optimizer()
    store = CheckpointStore(o.run_dir)
    state = store.start(o.settings(opt), opt, resume=False)
    assert state == RunState()
    o.run_dir.mkdir(parents=True)
    rng = np.random.default_rng(0)
    cost = rng.uniform(size=len(opt.ask()))
    opt.tell(cost)  # generation 0
    # The row the loop records (a resume checks it against the arrays).
    row = {"generation": 0, "evaluations": 6, "best": cost.min(), "median": np.median(cost)}
    state.history.append(row)
    state.counters["evaluations"] = 6
    store.save(o.settings(opt), opt, state, 1.5)
    with pytest.raises(TuningError, match="already holds a tuning run"):
        store.start(o.settings(opt), opt, resume=False)
    again = o.make_optimizer()
    resumed = store.start(o.settings(again), again, resume=True)
    assert resumed.history == state.history and resumed.counters == state.counters
    assert resumed.wall_before == 1.5 and again.generation == opt.generation
    np.testing.assert_array_equal(again.ask().x, opt.ask().x)


def test_store_refuses_a_mismatch_and_changes_nothing(tmp_path):
    o = options(tmp_path)
    tune("bsc", **dict(TINY, out_dir=o.out_dir))
    before = {p.name: p.read_bytes() for p in o.run_dir.iterdir()}
    other = options(tmp_path, seed=4)
    opt = other.make_optimizer()
    with pytest.raises(TuningError, match="seed=0, this run asks for seed=4"):
        CheckpointStore(other.run_dir).start(other.settings(opt), opt, resume=True)
    assert {p.name: p.read_bytes() for p in o.run_dir.iterdir()} == before


# --------------------------------------------------------------------------- the loop


def new_loop(o: TuneOptions, callback=None, every: float = 1.0) -> GenerationLoop:
    """A fresh run's loop for ``o``, checkpointing at most every ``every`` seconds."""
    opt = o.make_optimizer()
    store = CheckpointStore(o.run_dir)
    state = store.start(o.settings(opt), opt, resume=False)
    o.run_dir.mkdir(parents=True)
    loop = GenerationLoop(o, opt, store, state, callback)
    loop.checkpoint_every = every
    return loop


def test_the_loop_alone_runs_a_tiny_budget_like_tune(tmp_path):
    o = options(tmp_path)
    seen = []

    def callback(row):
        seen.append((row["generation"], read_checkpoint(o.run_dir)[0]["generation"]))

    loop = new_loop(o, callback, every=0.0)  # a write after every generation
    opt, state = loop.opt, loop.state
    wall = loop.run()
    assert wall > 0
    assert [h["generation"] for h in state.history] == [0, 1, 2, 3]
    assert [h["evaluations"] for h in state.history] == [6, 12, 18, 24]
    assert seen == [(0, 1), (1, 2), (2, 3), (3, 4)]  # each row follows its checkpoint
    assert state.counters["evaluations"] == 24
    # The loop writes only the checkpoint; tune adds the outputs, same numbers.
    assert sorted(p.name for p in o.run_dir.iterdir()) == ["checkpoint.json", "checkpoint.npz"]
    ref = tune("bsc", **dict(TINY, out_dir=tmp_path / "ref"))
    assert ref.history == state.history
    np.testing.assert_array_equal(ref.best_gains, opt.best_x)


def test_checkpoints_are_written_at_most_every_interval_and_at_every_stop(tmp_path):
    def run(name, stop_at=None):
        o = options(tmp_path / name)
        seen = []

        def callback(row):
            seen.append(read_checkpoint(o.run_dir)[0]["generation"])
            if row["generation"] == stop_at:
                raise KeyboardInterrupt

        try:
            new_loop(o, callback, every=3600.0).run()
        except TuningInterrupted:
            pass
        return seen, read_checkpoint(o.run_dir)[0]

    seen, doc = run("whole")
    assert seen == [0, 0, 0, 0]  # only the start's checkpoint within the interval
    assert doc["generation"] == 4 and len(doc["history"]) == 4  # and the end's
    seen, doc = run("cut", stop_at=1)
    assert seen == [0, 0]
    assert doc["generation"] == 2 and [h["generation"] for h in doc["history"]] == [0, 1]


def test_an_interrupt_inside_a_generation_keeps_the_last_completed_one(tmp_path):
    o = options(tmp_path)
    loop = new_loop(o, every=3600.0)
    real = loop._evaluator

    @contextlib.contextmanager
    def cutting():
        calls = []
        with real() as ev:

            def evaluate(*args, **kwargs):
                calls.append(1)
                if len(calls) == 3:  # generation 2: asked (its RNG draws made), not told
                    raise KeyboardInterrupt
                return ev(*args, **kwargs)

            yield evaluate

    loop._evaluator = cutting
    with pytest.raises(TuningInterrupted):
        loop.run()
    doc, _ = read_checkpoint(o.run_dir)
    assert doc["generation"] == 2 and len(doc["history"]) == 2
    # Resumed from it, the run equals an uninterrupted one.
    res = tune("bsc", **dict(TINY, out_dir=tmp_path / "runs", resume=True))
    ref = tune("bsc", **dict(TINY, out_dir=tmp_path / "ref"))
    assert res.history == ref.history
    np.testing.assert_array_equal(res.best_gains, ref.best_gains)


def test_one_generation_step(tmp_path):
    o = options(tmp_path, iterations=0)
    opt = o.make_optimizer()
    store = CheckpointStore(o.run_dir)
    o.run_dir.mkdir(parents=True)
    loop = GenerationLoop(o, opt, store, RunState())
    with Evaluator("bsc", duration=0.5, workers=1) as ev:
        assert loop.step(ev)
    assert opt.generation == 1 and len(loop.state.history) == 1
    assert read_checkpoint(o.run_dir)[0]["generation"] == 1


def test_thresholds_of_later_scenarios_keep_selection_exact():
    parent = np.array([1.0, 1.0, 1.0, 2.0])
    acc = np.array([0.0, 0.4, 1.0, 0.5])
    safe = np.array([True, True, True, False])
    r = remaining_thresholds(parent, acc, safe)
    assert r[0] == 1.0  # first scenario: the parent's cost
    assert acc[1] + np.nextafter(r[1], np.inf) > parent[1] and r[1] <= parent[1] - acc[1] + 1e-15
    assert np.isinf(r[2]) and np.isinf(r[3])  # a possible tie, an unstable parent


def test_generation_cost_of_one_scenario_is_one_evaluate_call():
    calls = []

    def fake(x, thresholds, scenario):
        calls.append(scenario)
        n = len(x)
        return type(
            "R",
            (),
            {
                "cost": np.arange(n, dtype=float),
                "status": np.array(["ok"] * n, dtype=object),
                "steps": np.full(n, 10),
            },
        )()

    counters = dict.fromkeys(("rk4_steps", "rk4_steps_full", "abandoned", "diverged"), 0)
    cost = evaluate_generation(fake, np.zeros((3, 2)), ("nominal",), None, 1.0, 10, counters)
    np.testing.assert_array_equal(cost, [0.0, 1.0, 2.0])
    assert calls == ["nominal"] and counters["rk4_steps"] == 30

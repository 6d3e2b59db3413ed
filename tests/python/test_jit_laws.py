"""Python laws compiled with Numba (pyquad.jit): equal to their interpreted selves, failing
clearly, and flown everywhere a law is (simulate, evaluate, the tuner's process pool)."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import jit_laws
import numpy as np
import pytest
from numpy.testing import assert_array_equal

import pyquad
from pyquad import jit
from pyquad.parallel import Evaluator
from pyquad.scenarios import scenario_text
from pyquad.tuning import tune

numba = pytest.importorskip("numba")

ROOT = Path(__file__).resolve().parents[2]
PD_KEY = f"{ROOT / 'examples' / 'pd.py'}:PD"
PD_JIT_KEY = f"{ROOT / 'examples' / 'pd_jit.py'}:PD"
BSC_JIT_KEY = f"{ROOT / 'examples' / 'bsc_jit.py'}:BSC"


def assert_same_run(a, b) -> None:
    """Bit for bit, or to 1e-12 relative (the same IEEE operations, compiled by LLVM)."""
    assert a.status == b.status and a.t_end == b.t_end and a.state.shape == b.state.shape
    np.testing.assert_allclose(a.state, b.state, rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(a.U, b.U, rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(a.command, b.command, rtol=1e-12, atol=1e-300)
    assert a.itse == pytest.approx(b.itse, rel=1e-12)


def test_example_pd_jit_is_compiled_and_has_pds_spec():
    pd, pd_jit = pyquad.load_controller(PD_KEY), pyquad.load_controller(PD_JIT_KEY)
    assert jit.is_compiled_law(pd_jit) and not jit.is_compiled_law(pd)
    assert pyquad.param_spec(pd_jit).names == pyquad.param_spec(pd).names
    assert_array_equal(pyquad.param_spec(pd_jit).upper, pyquad.param_spec(pd).upper)
    assert_array_equal(pyquad.example_gains(pd_jit), pyquad.example_gains(pd))
    assert pyquad.controllers.engine_controller(pd_jit).compiled
    assert not pyquad.controllers.engine_controller(pd).compiled


@pytest.mark.parametrize("scenario", ["nominal", "realistic"])
def test_compiled_pd_equals_interpreted_pd(scenario):
    g = pyquad.example_gains(PD_KEY)
    interpreted = pyquad.simulate(PD_KEY, g, scenario)
    compiled = pyquad.simulate(PD_JIT_KEY, g, scenario)
    # The PD's defaults fly the spiral; the rigid airframe with sensors loses them after
    # 1.2 s (|phi| reaches pi/2): both forms of the law, at the same step.
    assert compiled.status == ("ok" if scenario == "nominal" else "diverged"), compiled.reason
    assert compiled.t_end > 1.0
    assert compiled.controller == "pd_jit"
    assert_same_run(compiled, interpreted)


def without_rotor_inertia(where: Path) -> Path:
    """The nominal scenario with Jr = 0 in [plant] and [model]."""
    text = scenario_text("nominal").replace('"nominal"', '"nominal-jr0"', 1)
    for table in ("[plant]", "[model]"):
        assert table in text
        text = text.replace(table, f"{table}\nJr = 0.0", 1)
    (where / "jr0.toml").write_text(text)
    return where / "jr0.toml"


def test_compiled_bsc_is_the_builtin_bsc_without_rotor_inertia(tmp_path):
    # examples/bsc_jit.py writes bsc's loop (axis_loop.hpp) as a compiled step; only the
    # gyroscopic term Jr Wr is missing (a step is not given the rotors' speed).
    jr0, g = without_rotor_inertia(tmp_path), pyquad.tuned_gains("bsc")
    ours, builtin = pyquad.simulate(BSC_JIT_KEY, g, jr0), pyquad.simulate("bsc", g, jr0)
    assert ours.status == builtin.status == "ok" and ours.controller == "bsc_jit"
    assert ours.itse == pytest.approx(builtin.itse, rel=1e-12)
    np.testing.assert_allclose(ours.state, builtin.state, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(ours.U, builtin.U, rtol=1e-9, atol=1e-9)
    # With the rotors' inertia (the paper's plant) the gyroscopic term is what differs.
    paper = pyquad.simulate(BSC_JIT_KEY, g).itse / pyquad.simulate("bsc", g).itse
    assert abs(paper - 1.0) > 1e-3
    # The compiled step is its interpreted self (Numba inlines its inner functions).
    twin = jit.interpreted(pyquad.load_controller(BSC_JIT_KEY))
    short = pyquad.simulate(BSC_JIT_KEY, g, jr0, duration=2.0)
    assert_same_run(short, pyquad.simulate(twin, g, jr0, duration=2.0))


@pytest.mark.parametrize("scenario", ["nominal", "realistic"])
def test_compiled_law_with_memory_equals_its_interpreted_self(scenario):
    g = jit_laws.DEFAULTS
    compiled = pyquad.simulate(jit_laws.HoverPID, g, scenario, duration=3.0)
    by_update = pyquad.simulate(jit_laws.HoverPIDInterpreted, g, scenario, duration=3.0)
    twin = pyquad.simulate(jit.interpreted(jit_laws.HoverPID), g, scenario, duration=3.0)
    assert compiled.status == "ok", compiled.reason
    assert_same_run(compiled, by_update)
    assert_same_run(compiled, twin)
    # The memory starts from zero at each run: a second run flies the same.
    assert_array_equal(pyquad.simulate(jit_laws.HoverPID, g, scenario, duration=3.0).U, compiled.U)


@pytest.mark.parametrize(
    "law,when,what",
    [
        (jit_laws.NanAfter, "t = 0.5 s", "U1 = nan"),
        (jit_laws.InfTorque, "t = 0.25 s", "U3 = inf"),
        (jit_laws.Unwritten, "t = 0 s", "phi_d = nan"),
    ],
)
def test_a_non_finite_output_stops_the_run_naming_law_time_and_value(law, when, what):
    with pytest.raises(pyquad.ControllerError) as info:
        pyquad.simulate(law, jit_laws.DEFAULTS, duration=1.0)
    msg = str(info.value)
    assert f"controller '{law.name}' at {when}" in msg and what in msg, msg
    # evaluate (the GIL released over the batch) stops the same way, in both engines (the
    # batched one steps the compiled law lane by lane)
    with pytest.raises(pyquad.ControllerError, match=law.name):
        pyquad.evaluate(law, np.array([jit_laws.DEFAULTS]), duration=1.0)
    for engine in ("scalar", "batched"):
        with pytest.raises(pyquad.ControllerError) as info:
            pyquad.evaluate(law, np.array([jit_laws.DEFAULTS] * 6), duration=1.0, engine=engine)
        msg = str(info.value)
        assert f"controller '{law.name}' at {when}" in msg and what in msg, (engine, msg)
    # and on two threads, kernels sharing the rows: the first failure stops both
    with (
        Evaluator(law, duration=1.0, workers=2) as ev,
        pytest.raises(pyquad.ControllerError) as info,
    ):
        ev(np.array([jit_laws.DEFAULTS] * 9))
    assert ev.kind == "thread pool" and f"controller '{law.name}' at {when}" in str(info.value)


@pytest.mark.parametrize("scenario", ["nominal", "robust", "realistic"])
def test_the_batched_engine_flies_a_compiled_law_as_the_scalar_one(scenario):
    # Lane by lane (the law's native step per lane, the plant vectorised): the same bits.
    g = pyquad.example_gains(PD_JIT_KEY)
    batch = g * np.random.default_rng(7).uniform(0.5, 1.5, size=(9, g.size))
    fast = pyquad.evaluate(PD_JIT_KEY, batch, scenario, duration=3.0, seed=1, engine="batched")
    slow = pyquad.evaluate(PD_JIT_KEY, batch, scenario, duration=3.0, seed=1, engine="scalar")
    for field in ("itse", "cost", "t_end", "steps"):
        assert_array_equal(getattr(fast, field), getattr(slow, field), err_msg=field)
    for key in slow.effort:
        assert_array_equal(fast.effort[key], slow.effort[key], err_msg=key)
    assert list(fast.status) == list(slow.status)
    mem = pyquad.evaluate(jit_laws.HoverPID, np.array([jit_laws.DEFAULTS] * 5), scenario,
                          duration=2.0, engine="batched")  # fmt: skip
    ref = pyquad.evaluate(jit_laws.HoverPID, np.array([jit_laws.DEFAULTS] * 5), scenario,
                          duration=2.0, engine="scalar")  # fmt: skip
    assert_array_equal(mem.itse, ref.itse)  # each lane's memory its own, zeroed per run


def test_an_exception_in_compiled_code_stops_the_run():
    with pytest.raises(pyquad.ControllerError, match=r"'raises_jit' at t = 0.1 s: step raised"):
        pyquad.simulate(jit_laws.Raises, jit_laws.DEFAULTS, duration=1.0)


def test_a_law_numba_cannot_compile_names_the_law_and_the_reason():
    with pytest.raises(pyquad.ControllerError) as info:
        pyquad.simulate(jit_laws.Uncompilable, jit_laws.DEFAULTS, duration=0.1)
    msg = str(info.value)
    assert "controller 'uncompilable_jit'" in msg, msg
    assert "Numba cannot compile Uncompilable.step" in msg and "TypingError" in msg, msg
    assert "the offending line" in msg, msg  # Numba quotes the line it could not type
    assert "interpreted_fallback" in msg


def test_interpreted_fallback_runs_the_step_interpreted_with_a_warning():
    g = jit_laws.DEFAULTS
    with pytest.warns(jit.JitFallbackWarning, match="fallback_flies_jit.*Numba cannot compile"):
        res = pyquad.simulate(jit_laws.FallbackFlies, g, duration=1.0)
    assert not pyquad.controllers.engine_controller(jit_laws.FallbackFlies).compiled
    assert_same_run(res, pyquad.simulate(jit_laws.HoverPID, g, duration=1.0))
    # interpreted, the uncompilable law fails as an interpreted law does
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", jit.JitFallbackWarning)
        with pytest.raises(pyquad.ControllerError, match="fallback_jit.*update raised TypeError"):
            pyquad.simulate(jit_laws.Fallback, g, duration=0.1)


@pytest.mark.parametrize(
    "attrs,why",
    [
        ({"step": None}, "needs a function step"),
        ({"step": staticmethod(lambda t, state: None)}, "must take 6 arguments"),
        ({"memory_size": -1}, "memory_size"),
        ({"outputs": 5}, "outputs must be 4"),
        ({"interpreted_fallback": "yes"}, "interpreted_fallback"),
    ],
)
def test_bad_declarations_are_refused(attrs, why):
    bad = type("Bad", (jit_laws.HoverPID,), attrs)
    with pytest.raises(pyquad.ControllerError, match=why):
        pyquad.simulate(bad, jit_laws.DEFAULTS, duration=0.1)


def test_evaluate_of_a_batch_equals_per_row_simulate():
    spec = pyquad.param_spec(PD_JIT_KEY)
    base = pyquad.example_gains(PD_JIT_KEY)
    rng = np.random.default_rng(3)
    batch = np.array(
        [base] + [np.clip(base * rng.uniform(0.5, 2, base.size), spec.lower, spec.upper)] * 3
    )
    ev = pyquad.evaluate(PD_JIT_KEY, batch, "robust", duration=3.0, seed=2)
    ev_interp = pyquad.evaluate(PD_KEY, batch, "robust", duration=3.0, seed=2)
    for i, g in enumerate(batch):
        one = pyquad.simulate(PD_JIT_KEY, g, "robust", duration=3.0, seed=2)
        assert ev.itse[i] == one.itse
        assert ev.status[i] == one.status
    np.testing.assert_allclose(ev.itse, ev_interp.itse, rtol=1e-12)


def test_a_compiled_law_flies_on_threads_and_on_a_process_pool_alike():
    # Compiled, the law runs without the GIL: two threads by default; interpreted (a
    # fallback, or a plain Python law), processes.
    assert Evaluator(PD_JIT_KEY).pool == "threads"
    assert Evaluator(PD_KEY).pool == "processes"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the fallback's warning is left to its workers
        assert Evaluator(jit_laws.FallbackFlies).pool == "processes"
    batch = pyquad.example_gains(PD_JIT_KEY) * np.linspace(0.6, 1.4, 6)[:, None]
    serial = pyquad.evaluate(PD_JIT_KEY, batch, duration=2.0)
    for pool in ("threads", "processes"):  # each process compiles once (Numba's cache)
        with Evaluator(PD_JIT_KEY, duration=2.0, workers=2, pool=pool) as ev:
            res = ev(batch)
        assert ev.kind == ("thread pool" if pool == "threads" else "process pool")
        assert_array_equal(res.itse, serial.itse)
        assert list(res.status) == list(serial.status)


def test_tuning_on_two_workers_gives_the_serial_result(tmp_path):
    opts = {"population": 8, "iterations": 3, "duration": 1.0, "progress": False, "seed": 4}
    serial = tune(PD_JIT_KEY, workers=1, out_dir=tmp_path / "w1", **opts)
    pooled = tune(PD_JIT_KEY, workers=2, out_dir=tmp_path / "w2", **opts)
    assert serial.history == pooled.history
    assert_array_equal(serial.best_gains, pooled.best_gains)
    assert serial.best_itse == pooled.best_itse


def test_tuning_on_a_dask_cluster_compiles_in_each_worker(tmp_path):
    pytest.importorskip("distributed")
    from test_dask_cluster import assert_tunes_alike_on_dask

    opts = {"population": 8, "iterations": 2, "duration": 1.0, "progress": False, "seed": 5}
    assert_tunes_alike_on_dask(PD_JIT_KEY, tmp_path, **opts)


def test_cli_bench_times_a_compiled_law_compiled_and_interpreted():
    from click.testing import CliRunner
    from quadbench_cli.main import cli

    r = CliRunner().invoke(
        cli, ["bench", "--repeat", "1", "--ctrl", PD_JIT_KEY, "--json"], catch_exceptions=False
    )
    assert r.exit_code == 0, r.output
    compiled, interp = json.loads(r.output)
    assert (compiled["controller"], interp["controller"]) == ("pd_jit", "pd_jit/interpreted")
    # The batched engine flies a compiled law by stepping it lane by lane; never interpreted.
    assert compiled["batched_sims_per_s"] > 0 and compiled["batched_path"] == "by lane"
    assert interp["batched_sims_per_s"] is None and interp["batched_path"] is None
    assert compiled["sims_per_s"] > 2 * interp["sims_per_s"]  # at least: about 30 x measured

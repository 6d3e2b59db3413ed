"""Laws written in Python: flown by the C++ simulator, validated, and failing clearly."""

from __future__ import annotations

import math
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
import python_laws
from numpy.testing import assert_allclose, assert_array_equal

import pyquad
from pyquad.controllers import check_controller_class

ROOT = Path(__file__).resolve().parents[2]
PD_FILE = ROOT / "examples" / "pd.py"
PD_KEY = f"{PD_FILE}:PD"


@pytest.fixture(scope="module")
def pd():
    return pyquad.load_controller(PD_KEY)


def test_example_pd_flies_the_nominal_spiral_with_its_defaults(pd):
    res = pyquad.simulate(pd, pyquad.example_gains(pd))
    assert res.status == "ok", res.reason
    assert res.controller == "pd"
    assert res.state.shape == (20000, 12)
    assert res.itse < 1.0
    assert np.abs(res.errors[-2000:, :3]).max() < 0.1  # tracking, not just surviving
    # Its commanded attitude is the one it returned: the ITSE's attitude errors use it.
    assert_allclose(res.errors[:, 3:5], res.command - res.state[:, 3:5], atol=1e-15)


def test_class_file_key_and_module_key_fly_the_same_run(pd):
    g = pyquad.example_gains(pd)
    by_class = pyquad.simulate(pd, g, duration=2.0)
    by_key = pyquad.simulate(PD_KEY, g, duration=2.0)
    assert_array_equal(by_class.state, by_key.state)
    hover = pyquad.simulate("python_laws:Hover", [4, 4, 400, 40], duration=2.0)
    assert hover.status == "ok" and hover.controller == "hover"


def test_evaluate_equals_simulate(pd):
    spec = pyquad.param_spec(pd)
    base = pyquad.example_gains(pd)
    rng = np.random.default_rng(1)
    batch = np.array([base, np.clip(base * rng.uniform(0.5, 2, base.size), spec.lower, spec.upper)])
    thresholds = np.array([np.inf, 1e-4])
    ev = pyquad.evaluate(pd, batch, "robust", duration=3.0, seed=2, thresholds=thresholds)
    for i, g in enumerate(batch):
        th = None if np.isinf(thresholds[i]) else thresholds[i]
        one = pyquad.simulate(pd, g, "robust", duration=3.0, seed=2, itse_threshold=th)
        assert ev.itse[i] == one.itse
        assert ev.status[i] == one.status
        assert ev.t_end[i] == one.t_end
        assert ev.steps[i] == len(one.t)
    assert ev.status[1] == "abandoned"


def test_one_instance_per_run_one_update_per_step():
    python_laws.Counter.instances.clear()
    ev = pyquad.evaluate(python_laws.Counter, [[4, 4, 400, 40]] * 3, duration=0.5)
    assert list(ev.status) == ["ok"] * 3
    assert len(python_laws.Counter.instances) == 3
    for inst in python_laws.Counter.instances:
        assert inst.calls == 500
        assert_allclose(inst.times, np.arange(500) * 1e-3, atol=1e-15)


def test_four_outputs_measure_attitude_against_the_reference_own():
    # Eq. 10 applied to the reference acceleration (ux, uy, uz = acc_d), psi_d = 0.
    res = pyquad.simulate(python_laws.Hover, [4, 4, 400, 40], duration=1.0)
    w = 0.25 * np.pi
    ax, ay = -5 * w**2 * np.cos(w * res.t), -5 * w**2 * np.sin(w * res.t)
    a, b = ax / 9.81, ay / 9.81
    theta = np.arctan(a)
    phi = np.arctan(np.cos(theta) * -b)
    assert_allclose(res.command[:, 0], phi, atol=1e-15)
    assert_allclose(res.command[:, 1], theta, atol=1e-15)


def test_state_and_reference_arrays_passed_to_update():
    seen = {}

    class Spy(python_laws.Hover):
        name = "spy"

        def update(self, t, state, reference):
            if not seen:
                seen.update(t=t, state=state.copy(), ref=reference.copy(), dtypes=(state.dtype,))
            return super().update(t, state, reference)

    pyquad.simulate(Spy, [4, 4, 400, 40], duration=0.01)
    assert seen["t"] == 0.0
    assert seen["state"].shape == (12,) and seen["dtypes"] == (np.float64,)
    assert_array_equal(seen["state"], [5, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0])
    w = 0.25 * np.pi
    assert seen["ref"].shape == (3, 4)
    assert_allclose(seen["ref"][0], [5, 0, 0, 0], atol=1e-15)
    assert_allclose(seen["ref"][1], [0, 5 * w, 1, 0], atol=1e-15)
    assert_allclose(seen["ref"][2], [-5 * w * w, 0, 0, 0], atol=1e-15)


@pytest.mark.parametrize(
    "cls, words",
    [
        (python_laws.RaisesLater, ["raises_later", "t = 0.1 s", "ZeroDivisionError", "in the law"]),
        (python_laws.WrongShape, ["wrong_shape", "t = 0 s", "4 numbers", "[1.0, 2.0, 3.0]"]),
        (python_laws.NotNumbers, ["not_numbers", "'four'"]),
        (python_laws.ReturnsNaN, ["returns_nan", "t = 0.05 s", "U3 = nan", "not finite"]),
        (python_laws.ReturnsInf, ["returns_inf", "t = 0 s", "phi_d = inf"]),
        (python_laws.InitRaises, ["init_raises", "RuntimeError", "cannot build"]),
    ],
)
@pytest.mark.parametrize("entry", ["simulate", "evaluate"])
def test_a_failing_law_stops_the_run_with_a_clear_error(cls, words, entry):
    g = [4, 4, 400, 40]
    with pytest.raises(pyquad.ControllerError) as err:
        if entry == "simulate":
            pyquad.simulate(cls, g, duration=1.0)
        else:
            pyquad.evaluate(cls, [g, g], duration=1.0)
    assert isinstance(err.value, ValueError)
    for w in words:
        assert w in str(err.value), (w, str(err.value))


def test_the_law_own_exception_is_the_cause():
    with pytest.raises(pyquad.ControllerError) as err:
        pyquad.simulate(python_laws.RaisesLater, [4, 4, 400, 40], duration=1.0)
    assert isinstance(err.value.__cause__, ZeroDivisionError)


def test_keyboard_interrupt_passes_through_unchanged():
    with pytest.raises(KeyboardInterrupt):
        pyquad.simulate(python_laws.Interrupted, [4, 4, 400, 40], duration=1.0)


def _law(**attrs):
    base = {"params": [("x.kp", 0.0, 1.0)], "update": lambda self, t, s, r: (0, 0, 0, 0)}
    base.update(attrs)
    return type("Law", (), base)


@pytest.mark.parametrize(
    "cls, words",
    [
        (_law(params=[]), ["params", "non-empty"]),
        (_law(params="x.kp"), ["params", "non-empty"]),
        (_law(params=[("x.kp", 0.0)]), ["params[0]", "(name, lower, upper)"]),
        (_law(params=[(3, 0.0, 1.0)]), ["params[0]", "name"]),
        (_law(params=[("x.kp", 0, 1), ("x.kp", 0, 2)]), ["x.kp", "twice"]),
        (_law(params=[("x.kp", 2.0, 1.0)]), ["x.kp", "lower 2.0 > upper 1.0"]),
        (_law(params=[("x.kp", 0.0, math.inf)]), ["x.kp", "upper", "finite"]),
        (_law(params=[("x.kp", "0", 1.0)]), ["x.kp", "lower", "finite"]),
        (_law(update=None), ["update"]),
        (_law(name="bsc"), ["bsc", "built-in"]),
        (_law(name="a b/c"), ["name", "'a b/c'"]),
        (42, ["expected a class"]),
    ],
)
def test_bad_class_specs_are_refused(cls, words):
    with pytest.raises(pyquad.ControllerError) as err:
        pyquad.param_spec(cls)
    for w in words:
        assert w in str(err.value), (w, str(err.value))
    with pytest.raises(ValueError):
        pyquad.simulate(cls, [0.5], duration=0.1)


@pytest.mark.parametrize(
    "ref, words",
    [
        ("nolaw", ["unknown name 'nolaw'", "pid, bsc, ibsc, smc, ismc, geo", "file.py:Class"]),
        ("/no/such/law.py:PD", ["no such file", "/no/such/law.py"]),
        (f"{PD_FILE}:Missing", ["has no class 'Missing'"]),
        ("no_such_module_xyz:PD", ["cannot import module 'no_such_module_xyz'"]),
        ("python_laws:", ["must be"]),
    ],
)
def test_bad_references_are_refused(ref, words):
    with pytest.raises(pyquad.ControllerError) as err:
        pyquad.simulate(ref, [0.5], duration=0.1)
    for w in words:
        assert w in str(err.value), (w, str(err.value))


def test_a_file_that_fails_to_import_names_it(tmp_path):
    bad = tmp_path / "broken.py"
    bad.write_text("raise ImportError('missing dependency')\n")
    with pytest.raises(pyquad.ControllerError, match="broken.py.*ImportError.*missing dependency"):
        pyquad.load_controller(f"{bad}:PD")


def test_param_spec_of_a_python_law(pd):
    spec = pyquad.param_spec(pd)
    assert spec.controller == "pd"
    assert spec.names[:2] == ("x.kp", "x.kd") and len(spec) == 12
    assert spec.symbols == ("kp", "kd")
    assert spec.uniform and spec.axis_symbols["psi"] == ("kp", "kd")
    assert ", ".join(spec.symbols) == "kp, kd"
    free = pyquad.param_spec(_law(params=[("gain", 0.0, 1.0), ("other", 0.0, 2.0)]))
    assert free.symbols == ("gain", "other") and free.axis_symbols == {}
    assert not free.uniform


def test_gains_vector_checks_a_python_law_count_and_names(pd):
    with pytest.raises(ValueError, match="pd takes 12 parameters"):
        pyquad.gains_vector(pd, [1.0])
    with pytest.raises(ValueError, match="unknown parameter"):
        pyquad.gains_vector(pd, {"x.a1": 1.0})
    with pytest.raises(ValueError, match=r"x.kp = 200 is outside its range \[0, 100\]"):
        pyquad.simulate(pd, [200.0] + [1.0] * 11, duration=0.1)


def test_keys_labels_and_resolution(pd):
    assert pyquad.controller_key("bsc") == "bsc" and pyquad.controller_label("bsc") == "bsc"
    assert pyquad.resolve_controller("geo") == "geo"
    key = pyquad.controller_key(pd)
    assert key == PD_KEY and Path(key.rsplit(":", 1)[0]).is_absolute()
    assert pyquad.resolve_controller(key) is pd  # loaded once per process
    assert pyquad.controller_label(pd) == "pd"
    assert pyquad.controller_key(python_laws.Hover) == "python_laws:Hover"
    assert pyquad.controller_key("python_laws:Hover") == "python_laws:Hover"

    class Local(python_laws.Hover):
        pass

    assert pyquad.controller_label(Local) == "hover"  # inherited name
    with pytest.raises(pyquad.ControllerError, match="inside a function"):
        pyquad.controller_key(Local)
    assert check_controller_class(pd) is pd


def test_a_key_resolves_in_a_fresh_process(pd):
    code = (
        "import sys, pyquad; key = sys.argv[1]; "
        "r = pyquad.evaluate(key, [pyquad.example_gains(key)], duration=1.0); "
        "print(pyquad.controller_label(key), r.status[0], repr(float(r.itse[0])))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, pyquad.controller_key(pd)],
        capture_output=True,
        text=True,
        check=True,
        cwd=ROOT.parent,
    ).stdout.split()
    here = pyquad.evaluate(pd, [pyquad.example_gains(pd)], duration=1.0)
    assert out == ["pd", "ok", repr(float(here.itse[0]))]


def test_gains_files_hold_the_label_and_load_with_the_class(pd, tmp_path):
    g = pyquad.example_gains(pd)
    path = pyquad.save_gains(tmp_path / "pd.json", pd, g, note="x")
    assert '"controller": "pd"' in path.read_text()
    with pytest.raises(ValueError, match="unknown controller 'pd'.*pass its class"):
        pyquad.load_gains(path)
    assert pyquad.load_gains(path, pd)[0] == "pd"
    assert_array_equal(pyquad.load_gains(path, PD_KEY)[1], g)
    with pytest.raises(ValueError, match="holds gains for 'pd', not 'hover'"):
        pyquad.load_gains(path, python_laws.Hover)
    with pytest.raises(ValueError, match="holds gains for 'pd', not 'bsc'"):
        pyquad.load_gains(path, "bsc")
    assert pyquad.gains_dict(pd, g)["psi.kd"] == 40.0


def test_example_gains_of_a_class_without_defaults():
    with pytest.raises(ValueError, match="no defaults"):
        pyquad.example_gains(_law())
    with pytest.raises(ValueError, match="outside their bounds: x.kp"):
        pyquad.example_gains(_law(defaults=[3.0]))


def test_python_laws_run_concurrently_and_match_serial_runs(pd):
    g = pyquad.example_gains(pd)
    serial = pyquad.simulate(pd, g, duration=1.0)
    results: list = [None] * 3

    def run(i: int) -> None:
        results[i] = pyquad.simulate(pd, g, duration=1.0)

    threads = [threading.Thread(target=run, args=(i,)) for i in range(3)]
    for t in threads:
        t.start()
    # A C++ law in this thread meanwhile: the GIL is released around its run.
    pyquad.simulate("bsc", pyquad.example_gains("bsc"), duration=1.0)
    for t in threads:
        t.join()
    for r in results:
        assert_array_equal(r.state, serial.state)


def test_the_example_runs_as_a_script():
    out = subprocess.run(
        [sys.executable, str(PD_FILE)], capture_output=True, text=True, check=True, cwd=ROOT.parent
    ).stdout
    assert out.startswith("SimResult(pd, nominal, status='ok'")


def test_worker_processes_fly_a_python_law_by_its_key(pd):
    from pyquad.parallel import Evaluator

    g = np.repeat(pyquad.example_gains(pd)[None, :], 4, axis=0)
    with Evaluator(pyquad.controller_key(pd), duration=1.0, workers=2) as ev:
        got = ev(g)
    assert_array_equal(got.itse, pyquad.evaluate(pd, g, duration=1.0).itse)

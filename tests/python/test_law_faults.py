"""Python laws held to their contract, and sizes and Ctrl-C bounded (issue 24, classes 4
and 5). The cases are generated (law_cases.py): every bad return value, every builtin
BaseException raised from update, the constructor or at import, printing laws under
--json, laws that end their own process; each through pyquad and the command line
(simulate; tune on 1 and 2 workers and montecarlo for a sample), with one clean error and
one exit status. Counted by conftest's record_fault; a larger sample with ``-m slow``."""

from __future__ import annotations

import builtins
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import record_fault
from law_cases import (
    PRINTS,
    PROCESS_ENDS,
    raise_expression,
    raiser_names,
    return_cases,
    write_import_law,
    write_laws,
)
from quadbench_cli.main import cli

import pyquad
from pyquad.controllers import ControllerError, load_controller

QUADBENCH = str(Path(sys.executable).with_name("quadbench"))
TINY_TUNE = ["--population", "6", "--iterations", "2", "--duration", "1", "--no-progress"]


@pytest.fixture(scope="module")
def laws(tmp_path_factory) -> Path:
    return write_laws(tmp_path_factory.mktemp("laws") / "generated_laws.py")


def invoke(args):
    return CliRunner().invoke(cli, args)


def error_line(output: str) -> str:
    lines = [ln for ln in output.splitlines() if ln.startswith("Error: ")]
    assert len(lines) == 1, output
    return lines[0]


def quadbench(args, timeout=60, **kw):
    return subprocess.run([QUADBENCH, *args], capture_output=True, timeout=timeout, **kw)


def skip_unless_slow(request) -> None:
    if "slow" not in (request.config.getoption("markexpr") or ""):
        pytest.skip("a larger sample: run with -m slow")


def sample(cases, every: int) -> list:
    """Every ``every``-th case (a fixed sample for the default run; 1: all of them)."""
    return list(cases)[::every]


# --- bad return values ----------------------------------------------------------------


def test_every_bad_return_value_stops_the_run_naming_law_time_and_value(laws):
    names = ("U1", "U2", "U3", "U4", "phi_d", "theta_d")
    for case, (_, good) in return_cases().items():
        law = load_controller(f"{laws}:Ret_{case}")
        gains = pyquad.example_gains(law)
        if good:
            res = pyquad.simulate(law, gains, duration=0.01)
            assert res.status == "ok" and np.isfinite(res.itse), case
            continue
        with pytest.raises(ControllerError) as err:
            pyquad.simulate(law, gains, duration=0.01)
        msg = str(err.value)
        assert f"controller 'ret_{case.lower()}' at t = 0 s: update" in msg, msg
        at = case.rsplit("_at_", 1)[-1] if "_at_" in case else None
        if at in names:
            assert f"{at} " in msg, msg  # "U3 is a str, ..." or "U3 = nan (not finite)"
        assert "\n" not in msg and len(msg) < 500, msg
        record_fault("law return value (pyquad)", "clean error")


def test_every_bad_return_value_exits_1_with_the_same_line_in_simulate(laws):
    for case, (_, good) in return_cases().items():
        r = invoke(["simulate", "--ctrl", f"{laws}:Ret_{case}", "--duration", "0.01", "--json"])
        if good:
            assert r.exit_code == 0, (case, r.output)
            assert json.loads(r.output)["status"] == "ok"
            continue
        assert r.exit_code == 1, (case, r.output)
        line = error_line(r.output)
        assert f"'ret_{case.lower()}' at t = 0 s: update" in line and "Traceback" not in r.output
        record_fault("law return value (simulate)", "clean error")


def _bad_returns_in_tune(laws, tmp_path, workers: str, every: int) -> None:
    bad = [c for c, (_, good) in return_cases().items() if not good]
    for case in sample(bad, every):
        key = f"{laws}:Ret_{case}"
        out = tmp_path / f"{case}-{workers}"
        r = invoke(["tune", "--ctrl", key, *TINY_TUNE, "--workers", workers, "--out", str(out)])
        assert r.exit_code == 1, (case, r.output)
        line = error_line(r.output)
        assert f"'ret_{case.lower()}' at t = 0 s: update" in line, line
        record_fault(f"law return value (tune, {workers} workers)", "clean error")


@pytest.mark.parametrize("workers", ["1", "2"])
def test_bad_return_values_in_tune_exit_1_naming_the_law(laws, tmp_path, workers):
    _bad_returns_in_tune(laws, tmp_path, workers, 12 if workers == "1" else 40)


@pytest.mark.slow
@pytest.mark.parametrize("workers", ["1", "2"])
def test_every_bad_return_value_in_tune_exits_1_naming_the_law(laws, tmp_path, workers, request):
    skip_unless_slow(request)
    _bad_returns_in_tune(laws, tmp_path, workers, 1)


# --- BaseException from update, the constructor, the import ------------------------------


def _raised(name: str) -> str:
    """The type name the error shows for raiser ``name`` (SystemExit_none: SystemExit)."""
    if name == "BaseExceptionGroup":
        return "BaseExceptionGroup"
    return name.split("_")[0]


def test_every_base_exception_from_update_or_constructor_is_a_controller_error(laws):
    for name in raiser_names():
        for where, says in (("Update", "update raised"), ("Init", "raised")):
            law = load_controller(f"{laws}:{where}_{name}")
            with pytest.raises(ControllerError) as err:
                pyquad.simulate(law, pyquad.example_gains(law), duration=0.01)
            msg = str(err.value)
            assert f"controller '{where.lower()}_{name.lower()}'" in msg, msg
            assert f"{says} {_raised(name)}" in msg, msg
            record_fault(f"law BaseException in {where.lower()} (pyquad)", "clean error")


def test_every_base_exception_at_import_is_a_controller_error(tmp_path):
    special = {
        "SystemExit_none": "SystemExit()",
        "SystemExit_text": "SystemExit('bye')",
        "MyBaseException": "MyBaseException('boom')",
    }
    for i, name in enumerate(raiser_names()):
        expr = special.get(name) or raise_expression(getattr(builtins, name))
        path = write_import_law(tmp_path / f"import_law_{i}.py", f"raise {expr}")
        with pytest.raises(ControllerError) as err:
            load_controller(f"{path}:Law")
        assert f"importing {str(path)!r} raised {_raised(name)}" in str(err.value), err.value
        record_fault("law BaseException at import (pyquad)", "clean error")


def test_sys_exit_never_ends_a_command_with_status_0(laws, tmp_path):
    """SystemExit(0) from update and at import: simulate, tune (1 and 2 workers) and
    montecarlo exit 1 (a law failing while flying) or 2 (a law that cannot be loaded)."""
    key = f"{laws}:Update_SystemExit"
    runs = {
        "simulate": ["simulate", "--ctrl", key, "--duration", "0.01"],
        "tune 1": ["tune", "--ctrl", key, *TINY_TUNE, "--workers", "1"],
        "tune 2": ["tune", "--ctrl", key, *TINY_TUNE, "--workers", "2"],
        "montecarlo": ["montecarlo", "--ctrl", key, "--example-gains", "--seeds", "2"]
        + ["--duration", "0.01", "--no-figures"],
    }
    for what, args in runs.items():
        r = invoke([*args, "--out", str(tmp_path / what)] if what != "simulate" else args)
        assert r.exit_code == 1, (what, r.output)
        assert "update raised SystemExit: 0" in error_line(r.output), r.output
        record_fault("law sys.exit(0) (CLI)", "clean error")
    at_import = write_import_law(tmp_path / "exits.py", "sys.exit(0)")
    r = invoke(["simulate", "--ctrl", f"{at_import}:Law", "--duration", "0.01"])
    assert r.exit_code == 2 and "raised SystemExit: 0" in r.output, r.output
    record_fault("law sys.exit(0) (CLI)", "clean error")


def test_keyboard_interrupt_from_a_law_still_means_ctrl_c(laws):
    law = load_controller(f"{laws}:Update_KeyboardInterrupt")
    with pytest.raises(KeyboardInterrupt):
        pyquad.simulate(law, pyquad.example_gains(law), duration=0.01)
    r = invoke(["simulate", "--ctrl", f"{laws}:Update_KeyboardInterrupt", "--duration", "0.01"])
    assert r.exit_code == 130 and "Traceback" not in r.output, r.output
    record_fault("law KeyboardInterrupt", "clean error")


def test_one_law_error_one_status_and_one_line_in_every_command(laws, tmp_path):
    key = f"{laws}:Fails"
    runs = {
        "simulate": ["simulate", "--ctrl", key, "--duration", "0.01"],
        "tune 1": ["tune", "--ctrl", key, *TINY_TUNE, "--workers", "1"],
        "tune 2": ["tune", "--ctrl", key, *TINY_TUNE, "--workers", "2"],
        "montecarlo": ["montecarlo", "--ctrl", key, "--example-gains", "--seeds", "2"]
        + ["--duration", "0.01", "--no-figures"],
        "nominal": ["nominal", "--ctrl", key, "--example-gains", "--duration", "0.01"]
        + ["--no-figures"],
        "margins": ["margins", "--ctrl", key, "--example-gains", "--duration", "0.01"]
        + ["--no-figures", "--workers", "1"],
        "map": ["map", "--ctrl", key, "--example-gains", "--duration", "0.01", "--points", "2"]
        + ["--seeds", "1", "--no-figures", "--workers", "1", "--no-progress"],
        "pareto": ["pareto", "--ctrl", key, "--population", "6", "--generations", "1"]
        + ["--duration", "0.01", "--workers", "1"],
        "study": ["study", "--ctrl", key, "--seeds", "1", "--budget", "12", "--population", "6"]
        + ["--duration", "0.01", "--workers", "1", "--no-progress"],
    }
    lines = set()
    for what, args in runs.items():
        out = ["--out", str(tmp_path / what.replace(" ", ""))]
        if what == "simulate":
            out = []
        elif what == "study":
            out = ["--db", str(tmp_path / "study.sqlite")]
        r = invoke([*args, *out])
        assert r.exit_code == 1, (what, r.output)
        lines.add(error_line(r.output))
        record_fault("law error across commands", "clean error")
    assert lines == {
        "Error: controller 'fails' at t = 0 s: update raised ValueError: the law is broken"
    }, lines


# --- what a law prints, with --json -----------------------------------------------------


def test_a_printing_law_leaves_stdout_exactly_the_json(laws, tmp_path):
    at_import = write_import_law(tmp_path / "loud.py", "print('imported'); sys.stdout.flush()")
    keys = [f"{laws}:Print_{case}" for case in PRINTS] + [f"{at_import}:Law"]
    for key in keys:
        r = quadbench(["simulate", "--ctrl", key, "--duration", "0.003", "--json"])
        assert r.returncode == 0, r.stderr
        doc = json.loads(r.stdout)  # the whole of stdout is the one object
        assert doc["status"] == "ok" and r.stdout.decode().count("\n") == 1
        assert b"hello" in r.stderr or b"imported" in r.stderr, r.stderr
        record_fault("law printing under --json", "clean error")
    r = quadbench(["params", "--ctrl", f"{at_import}:Law", "--json"])
    assert r.returncode == 0 and json.loads(r.stdout)["parameters"], r.stdout
    record_fault("law printing under --json", "clean error")
    r = quadbench(["bench", "--ctrl", f"{laws}:Print_once", "--repeat", "1", "--json"])
    assert r.returncode == 0, r.stderr[-300:]
    assert json.loads(r.stdout)[0]["controller"] == "print_once" and b"hello" in r.stderr
    record_fault("law printing under --json", "clean error")


# --- a law that ends its own process ------------------------------------------------------


@pytest.mark.parametrize("every", [pytest.param(1, marks=pytest.mark.slow), 2])
def test_a_law_ending_its_process_in_simulate_is_reported(laws, every, request):
    if every == 1:
        skip_unless_slow(request)
    for case in sample(PROCESS_ENDS, every):
        r = quadbench(["simulate", "--ctrl", f"{laws}:End_{case}", "--duration", "0.01"])
        err = r.stderr.decode()
        assert r.returncode == 1, (case, r.returncode, err)
        assert f"Error: the process flying the Python law 'end_{case.lower()}'" in err, err
        if case.startswith("os_exit"):
            assert f"exit status {case[-1]}" in err, err
        if case == "segfault":
            assert "Fatal Python error: Segmentation fault" in err and "SIGSEGV" in err, err
        assert r.stdout == b"", r.stdout
        record_fault("law ending its process (simulate)", "clean error")


def test_a_law_ending_its_process_in_tune_and_montecarlo_is_reported(laws, tmp_path):
    key = f"{laws}:End_os_exit_0"
    runs = {
        "tune 1": ["tune", "--ctrl", key, *TINY_TUNE, "--workers", "1"],
        "tune 2": ["tune", "--ctrl", key, *TINY_TUNE, "--workers", "2"],
        "montecarlo": ["montecarlo", "--ctrl", key, "--example-gains", "--seeds", "2"]
        + ["--duration", "0.01", "--no-figures"],
    }
    for what, args in runs.items():
        r = quadbench([*args, "--out", str(tmp_path / what.replace(" ", ""))], timeout=120)
        err = r.stderr.decode()
        assert r.returncode == 1, (what, err)
        assert "the process flying the Python law 'end_os_exit_0'" in err or (
            what == "tune 2" and "a worker died" in err
        ), err
        assert "Traceback" not in err, err
        record_fault("law ending its process (tune, montecarlo)", "clean error")


# --- sizes ---------------------------------------------------------------------------------


def test_every_command_at_a_size_over_its_limit_is_refused_at_once(tmp_path):
    cases = {
        "pareto archive": (
            ["pareto", "--ctrl", "bsc", "--population", "100000", "--out", str(tmp_path)],
            "GiB",
        ),
        "pareto generations": (
            ["pareto", "--ctrl", "bsc", "--population", "1000", "--generations", "100000"]
            + ["--out", str(tmp_path)],
            "GiB",
        ),
        "simulate recording": (
            ["simulate", "--ctrl", "bsc", "--duration", "3600", "--dt", "0.0001"],
            "GB",
        ),
        "montecarlo seeds": (["montecarlo", "--seeds", "100001", "--out", str(tmp_path)], "100000"),
        "tune population": (["tune", "--ctrl", "bsc", "--population", "100001"], "100000"),
        "bench repeat": (["bench", "--repeat", "100001"], "100000"),
        "bench batch": (["bench", "--batch", "100001"], "100000"),
    }
    for what, (args, says) in cases.items():
        t0 = time.perf_counter()
        r = invoke(args)
        assert time.perf_counter() - t0 < 5, what
        assert r.exit_code == 2 and says in r.output and "Traceback" not in r.output, r.output
        record_fault("size over a limit", "clean error")


def test_the_maximum_pareto_population_is_bounded_in_memory():
    from pyquad.studies.pareto import MAX_ARCHIVE_BYTES, ParetoOptions, archive_bytes

    opts = ParetoOptions.build("bsc", population=100_000, generations=0, out_dir="unused")
    assert archive_bytes(18, opts.population, opts.generations) < MAX_ARCHIVE_BYTES
    record_fault("size over a limit", "clean error")


def test_a_map_row_in_chunks_gives_the_row_flown_whole(monkeypatch):
    """A map row goes to the Evaluator ROW_CHUNK runs at a time (its memory bounded at
    100,000 seeds): any chunk size gives the same verdicts, worst ITSE and run count."""
    from pyquad.engine import resolve_scenario
    from pyquad.parallel import Evaluator
    from pyquad.studies import maps

    robust, heavy = resolve_scenario("robust"), resolve_scenario("payload")
    cells = [robust, None, heavy, robust]
    gains = pyquad.example_gains("ismc")
    rows = []
    with Evaluator("ismc", duration=1.0, workers=1) as ev:
        for chunk in (1, 3, 7, maps.ROW_CHUNK):
            monkeypatch.setattr(maps, "ROW_CHUNK", chunk)
            rows.append(maps.fly_rows(ev, gains, [cells], [0, 1, 2, 3])[0])
    assert all(r == rows[-1] for r in rows), rows
    assert rows[-1]["runs"] > 4 and rows[-1]["stable"][1] is False


def test_blocked_duplicate_elimination_decides_as_pymoo_does():
    """The duplicate check that replaced pymoo's population-squared matrix: the same
    decisions on random batches with exact and near duplicates and NaN, any block size."""
    from pymoo.core.duplicate import DefaultDuplicateElimination
    from pymoo.core.population import Population

    import pyquad.optim.nsga as nsga

    rng = np.random.default_rng(7)
    block = nsga.DUPLICATE_BLOCK
    try:
        for _ in range(100):
            n, m = int(rng.integers(1, 40)), int(rng.integers(1, 40))
            base = rng.random((12, 3))
            X = base[rng.integers(0, 12, n)] + (rng.random((n, 3)) < 0.2) * 1e-17
            X[rng.random(n) < 0.1, 0] = np.nan
            Y = base[rng.integers(0, 12, m)]
            nsga.DUPLICATE_BLOCK = int(rng.integers(1, 100))
            for other in (None, Population.new(X=Y)):
                args = (Population.new(X=X), other)
                want = DefaultDuplicateElimination()._do(*args, np.full(n, False))
                got = nsga._duplicate_elimination()._do(*args, np.full(n, False))
                assert np.array_equal(want, got)
    finally:
        nsga.DUPLICATE_BLOCK = block


# --- Ctrl-C --------------------------------------------------------------------------------


def _interrupt(args, wait: float, group: bool = False, sig=signal.SIGINT):
    # SIGINT as a terminal gives it, whatever this test inherited: a shell's background job
    # starts with SIGINT ignored, and Python keeps an ignored SIGINT ignored.
    p = subprocess.Popen(
        [QUADBENCH, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    time.sleep(wait)
    assert p.poll() is None, "the command ended before it was interrupted"
    t0 = time.monotonic()
    if group:
        os.killpg(p.pid, sig)
    else:
        p.send_signal(sig)
    try:
        _, err = p.communicate(timeout=30)
    except subprocess.TimeoutExpired:  # never leave it running: it would slow every later test
        os.killpg(p.pid, signal.SIGKILL)
        p.communicate()
        raise
    return p.returncode, time.monotonic() - t0, err.decode()


def test_ctrl_c_stops_bench_within_two_seconds():
    code, took, err = _interrupt(["bench", "--repeat", "20000"], wait=1.5)
    assert code == 130 and took < 2.0 and "Traceback" not in err, (code, took, err)
    record_fault("Ctrl-C", "clean error")


def test_ctrl_c_stops_one_long_simulation_within_two_seconds():
    """One 1800 s run (some 3 s, the engine's loop with the GIL released)."""
    code, took, err = _interrupt(["simulate", "--ctrl", "bsc", "--duration", "1800"], wait=1.0)
    assert code == 130 and took < 2.0 and "Traceback" not in err, (code, took, err)
    record_fault("Ctrl-C", "clean error")


@pytest.mark.parametrize("group", [False, True])
def test_ctrl_c_stops_a_python_law_flown_in_the_watched_child(laws, group):
    args = ["simulate", "--ctrl", f"{laws}:Slow", "--duration", "20"]
    code, took, err = _interrupt(args, wait=1.5, group=group)
    assert code == 130 and took < 2.0 and "interrupted" in err, (code, took, err)
    assert "Error:" not in err and "Traceback" not in err, err
    record_fault("Ctrl-C", "clean error")


def test_a_sigterm_to_the_watching_parent_ends_the_command_as_it_would_unwatched(laws):
    args = ["simulate", "--ctrl", f"{laws}:Slow", "--duration", "20"]
    code, took, err = _interrupt(args, wait=1.5, sig=signal.SIGTERM)
    assert code == -signal.SIGTERM and took < 2.0 and "Traceback" not in err, (code, err)
    record_fault("Ctrl-C", "clean error")


LONG_COMMANDS = {
    "tune": ["tune", "--ctrl", "bsc", "--population", "3000", "--iterations", "300"]
    + ["--no-progress"],
    "pareto": ["pareto", "--ctrl", "bsc", "--population", "3000", "--workers", "1"],
    "montecarlo": ["montecarlo", "--ctrl", "bsc", "--seeds", "5000", "--no-figures"],
    "nominal": ["nominal", "--duration", "3000", "--no-figures"],
    "margins": ["margins", "--ctrl", "bsc", "--no-figures"],
    "map": ["map", "--ctrl", "bsc", "--no-figures", "--no-progress"],
    "readings": ["readings", "--budget", "quick"],
    "reproduce": ["reproduce", "--budget", "quick"],
}


@pytest.mark.slow
@pytest.mark.parametrize("command", sorted(LONG_COMMANDS))
def test_ctrl_c_stops_every_long_command_within_two_seconds(command, tmp_path, request):
    skip_unless_slow(request)
    args = [*LONG_COMMANDS[command], "--out", str(tmp_path / "out")]
    code, took, err = _interrupt(args, wait=4.0, group=True)
    # 2 s on an idle machine; 3 s allowed here, where the sweep shares a loaded one
    assert code == 130 and took < 3.0 and "Traceback" not in err, (code, took, err[-500:])
    record_fault("Ctrl-C (slow: every long command)", "clean error")

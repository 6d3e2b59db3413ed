"""Start-up cost (issue 18), checked by what gets imported rather than by timing: the
command line lists its commands without importing them, short commands leave the heavy
libraries out, and pool workers start from the evaluator's module, not the command line."""

from __future__ import annotations

import json
import subprocess
import sys

import click
import numpy as np
import pytest
from click.testing import CliRunner
from quadbench_cli.main import COMMANDS, cli, load_command

import pyquad
from pyquad.engine import AUTO_BATCHED_MIN_ROWS, chosen_engine
from pyquad.parallel import Evaluator

ENGINES = ("auto", "scalar", "batched")
HEAVY = ("scipy", "matplotlib", "pymoo", "distributed", "dask", "cma", "imageio", "plotly")

PROBE = """
import json, sys
from quadbench_cli.main import cli
args = {args!r}
if args is not None:
    try:
        cli(args, standalone_mode=False)
    except SystemExit:
        pass
sys.stdout.flush()
print("\\nMODULES " + json.dumps(sorted(sys.modules)))
"""


def modules_after(args: list[str] | None) -> set[str]:
    """The modules a fresh interpreter holds after running ``quadbench ARGS`` (after only
    importing the command line if ``args`` is None)."""
    # -P: import the installed package, not the source tree of the working directory
    out = subprocess.run(
        [sys.executable, "-P", "-c", PROBE.format(args=args)],
        capture_output=True, text=True, timeout=120, check=True,
    ).stdout  # fmt: skip
    return set(json.loads(out.rsplit("MODULES ", 1)[1]))


def heavy(modules: set[str]) -> list[str]:
    return sorted(m for m in modules if m.split(".")[0] in HEAVY)


def test_importing_the_command_line_imports_no_command_and_no_heavy_library():
    mods = modules_after(None)
    assert not heavy(mods), heavy(mods)
    commands = sorted(m for m in mods if m.startswith("quadbench_cli.") and m.endswith("_commands"))
    assert not commands, commands
    assert "pyquad" not in mods  # the group needs nothing of the library


def test_help_lists_every_command_without_importing_one():
    mods = modules_after(["--help"])
    assert not heavy(mods), heavy(mods)
    assert not [m for m in mods if m.endswith("_commands")]


@pytest.mark.parametrize(
    "args",
    [["params", "--ctrl", "bsc"], ["simulate", "--ctrl", "bsc", "--json", "--duration", "1"]],
)
def test_short_commands_leave_the_heavy_libraries_out(args):
    mods = modules_after(args)
    assert not heavy(mods), heavy(mods)
    assert "pyquad._core" in mods  # it did run


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_each_listed_help_line_is_the_commands_own(name):
    command = load_command(name)
    assert command.name == name
    assert COMMANDS[name][2] == command.get_short_help_str(10**6), name


def test_help_shows_each_command_as_click_would():
    runner = CliRunner()
    listed = runner.invoke(cli, ["--help"]).output.split("Commands:")[1]
    eager = click.Group(commands={n: load_command(n) for n in COMMANDS})
    expected = runner.invoke(eager, ["--help"]).output.split("Commands:")[1]
    assert listed == expected


def test_an_unknown_command_is_a_usage_error():
    run = CliRunner().invoke(cli, ["tuen"])
    assert run.exit_code == 2 and "No such command 'tuen'" in run.output


WORKER_SCRIPT = """
import json
import quadbench_cli.main  # what the quadbench console script imports before it runs
from pyquad.pools import process_pool

if __name__ == "__main__":
    with process_pool(2) as pool:
        seen = [pool.submit(eval, "sorted(__import__('sys').modules)").result() for _ in range(4)]
    print(json.dumps(sorted(set().union(*map(set, seen)))))
"""


def test_pool_workers_start_from_the_engine_not_the_command_line(tmp_path):
    script = tmp_path / "main_script.py"  # a __main__ with a file, as the console script has
    script.write_text(WORKER_SCRIPT)
    out = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=120, check=True
    ).stdout
    mods = set(json.loads(out))
    assert not [m for m in mods if m.startswith("quadbench_cli")], sorted(mods)
    assert "pyquad._core" in mods  # the engine was loaded before the first task
    assert not heavy(mods), heavy(mods)


def test_built_in_laws_evaluate_on_threads_and_python_laws_on_processes():
    assert Evaluator("bsc", workers=2).kind == "thread pool"
    assert Evaluator("bsc", workers=2, pool="processes").kind == "process pool"
    assert Evaluator("examples/pd.py:PD", workers=2).kind == "process pool"
    assert Evaluator("bsc", workers=1).kind == "serial"
    with pytest.raises(ValueError, match="pool: 'fibers' is not allowed; allowed: auto"):
        Evaluator("bsc", pool="fibers")


def test_threads_processes_and_one_process_give_the_same_result():
    rng = np.random.default_rng(7)
    spec = pyquad.param_spec("bsc")
    g = spec.lower + (spec.upper - spec.lower) * rng.random((600, len(spec.lower)))
    th = np.full(len(g), 50.0)
    results = []
    for workers, pool in ((1, "auto"), (2, "threads"), (2, "processes")):
        with Evaluator("bsc", duration=1.0, workers=workers, pool=pool) as ev:
            results.append(ev(g, th))
    assert len(np.unique(results[0].status)) > 1  # a mix of ok, diverged and abandoned
    for r in results[1:]:
        np.testing.assert_array_equal(r.itse, results[0].itse)
        np.testing.assert_array_equal(r.status, results[0].status)
        np.testing.assert_array_equal(r.steps, results[0].steps)


def test_auto_flies_one_row_in_the_scalar_engine_and_more_in_the_batched_one():
    assert chosen_engine("auto", 1) == "scalar"
    assert chosen_engine("auto", AUTO_BATCHED_MIN_ROWS) == "auto"
    assert chosen_engine("batched", 1) == "batched"  # asked for explicitly: kept
    for ctrl in ("bsc", "geo"):
        one = pyquad.tuned_gains(ctrl)[None, :]
        runs = {e: pyquad.evaluate(ctrl, one, "robust", 2.0, engine=e) for e in ENGINES}
        for e in ENGINES[1:]:  # the choice never changes a result
            np.testing.assert_array_equal(runs[e].itse, runs["auto"].itse)
            np.testing.assert_array_equal(runs[e].steps, runs["auto"].steps)
            for k, v in runs[e].effort.items():
                np.testing.assert_array_equal(v, runs["auto"].effort[k])


def test_the_startup_benchmark_measures_every_figure():
    from pyquad.studies.startup import startup_bench

    f = startup_bench(repeat=1)
    assert f["help_over_numpy"] == f["help"] / f["import_numpy"]
    assert f["tune_2_over_1"] == f["tune_2_workers"] / f["tune_1_worker"]
    assert f["one_row_auto_over_scalar"] == f["one_row_auto"] / f["one_row_scalar"]
    assert all(v > 0 for v in f.values()), f
    with pytest.raises(ValueError, match="repeat: 0 is not allowed"):
        startup_bench(repeat=0)


def test_a_source_tree_without_the_engine_says_so():
    # `python -m pyquad.build_law` run in a clone's root imports the clone's pyquad/, which
    # has no compiled engine: the error names what is missing and how to run instead.
    code = """
import importlib.abc, sys
class NoEngine(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "pyquad._core":
            raise ModuleNotFoundError("No module named 'pyquad._core'", name=name)
sys.meta_path.insert(0, NoEngine())
try:
    import pyquad
except ImportError as e:
    print(type(e).__name__, e)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.startswith("ImportError pyquad's compiled engine (pyquad._core)"), out
    assert "source tree" in out.stdout and "python -P" in out.stdout, out.stdout

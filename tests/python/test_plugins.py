"""Laws in C++ plugins (cpp/control/plugin.hpp, pyquad.plugins, python -m pyquad.build_law).

Two identity checks, each against an independent implementation:
- examples/plugin/pd.cpp is the arithmetic of examples/pd.py's Python PD, in the same
  order: simulate, evaluate and the tuner give the Python law's results bit for bit
  (the Python path - numpy state, reference array, six outputs - against the plugin path);
- the engine's own PID sources (cpp/control/pid.cpp and what it uses) compiled into a
  plugin fly the built-in "pid" bit for bit on the scalar engine: the plugin boundary
  (dlopen, the host's wrapper, ControlContext and ControlInput across it) changes nothing.
Then every bad plugin gives a clear ControllerError naming the file and what was expected.
"""

from __future__ import annotations

import json
import os
import pickle
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from numpy.testing import assert_array_equal
from quadbench_cli.main import cli

import pyquad
from pyquad.build_law import BuildError, build_command, build_law, find_compiler, find_eigen
from pyquad.controllers import ControllerError
from pyquad.tuning import tune

ROOT = Path(__file__).parents[2]
PD_PY = f"{ROOT / 'examples' / 'pd.py'}:PD"
PD_CPP = ROOT / "examples" / "plugin" / "pd.cpp"


@pytest.fixture(scope="module")
def toolchain():
    try:
        return find_compiler(), find_eigen()
    except BuildError as exc:
        pytest.skip(f"C++ plugins cannot be built here: {exc}")


@pytest.fixture(scope="module")
def built(toolchain, tmp_path_factory):
    """build(name, source text or path, *more sources) -> the plugin's path, built once."""
    where = tmp_path_factory.mktemp("plugins")
    done: dict[str, Path] = {}

    def build(name: str, source: str | Path, *more: Path) -> Path:
        if name not in done:
            src = source if isinstance(source, Path) else where / f"{name}.cpp"
            if not isinstance(source, Path):
                src.write_text(source)
            done[name] = build_law([src, *more], where / f"{name}.so", echo=False)
        return done[name]

    return build


@pytest.fixture(scope="module")
def pd_key(toolchain, tmp_path_factory):
    """The example plugin built by the documented command."""
    out = tmp_path_factory.mktemp("pd") / "pd_plugin.so"
    cmd = [sys.executable, "-P", "-m", "pyquad.build_law", str(PD_CPP), "-o", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
    printed = r.stdout.splitlines()[0]
    for flag in ("-O2", "-std=c++17", "-shared", "-fPIC", f"-I{pyquad.get_include()}"):
        assert flag in printed.split(), (flag, printed)
    assert out.is_file() and f"built {out}" in r.stdout
    return f"{out}:pd_cpp"


def _included(header: Path, root: Path, seen: set[Path]) -> None:
    seen.add(header)
    for name in re.findall(r'^#include "([^"]+)"', header.read_text(), re.M):
        found = root / name
        assert found.is_file(), f"{header.name} includes {name}, missing under {root}"
        if found not in seen:
            _included(found, root, seen)


def test_get_include_holds_plugin_hpp_and_everything_it_includes():
    root = Path(pyquad.get_include())
    seen: set[Path] = set()
    _included(root / "control" / "plugin.hpp", root, seen)
    assert {p.name for p in seen} >= {"controller.hpp", "param_spec.hpp", "plant.hpp"}


def test_the_wheel_installs_every_header_plugin_hpp_includes():
    cmake = (ROOT / "CMakeLists.txt").read_text()
    installed = {
        f"{dest}/{Path(f).name}"
        for files, dest in re.findall(
            r"install\(FILES\s+([^)]*?)\s+DESTINATION pyquad/include/(\w+)\)", cmake
        )
        for f in files.split()
    }
    seen: set[Path] = set()
    _included(ROOT / "cpp" / "control" / "plugin.hpp", ROOT / "cpp", seen)
    needed = {str(p.relative_to(ROOT / "cpp")) for p in seen}
    assert needed <= installed, f"not installed: {sorted(needed - installed)}"


def test_the_example_plugin_flies_the_python_pd_bit_for_bit(pd_key):
    law = pyquad.load_controller(pd_key)
    python = pyquad.load_controller(PD_PY)
    assert law.params == [tuple(p) for p in python.params]
    assert law.defaults == python.defaults
    g = pyquad.example_gains(pd_key)
    a, b = pyquad.simulate(pd_key, g), pyquad.simulate(PD_PY, g)
    assert a.status == b.status == "ok" and a.itse == b.itse
    for field in ("t", "state", "U", "command", "errors", "rotor_speeds"):
        assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)


def test_evaluate_is_the_python_laws_in_both_engines(pd_key):
    g = pyquad.example_gains(pd_key)
    batch = g * np.random.default_rng(3).uniform(0.5, 1.5, size=(6, g.size))
    ev = pyquad.evaluate(pd_key, batch, "robust", duration=3.0, seed=2)
    assert_array_equal(ev.itse, pyquad.evaluate(PD_PY, batch, "robust", duration=3.0, seed=2).itse)
    assert ev.itse[0] == pyquad.simulate(pd_key, batch[0], "robust", duration=3.0, seed=2).itse
    # The batched engine steps the plugin lane by lane: the scalar engine's bits.
    for sc in ("robust", "realistic"):
        fast = pyquad.evaluate(pd_key, batch, sc, duration=3.0, seed=2, engine="batched")
        slow = pyquad.evaluate(pd_key, batch, sc, duration=3.0, seed=2, engine="scalar")
        assert_array_equal(fast.itse, slow.itse)
        assert_array_equal(fast.t_end, slow.t_end)
        assert list(fast.status) == list(slow.status)


def test_tuning_a_plugin_law_on_a_process_pool_is_the_python_laws_run(pd_key, tmp_path):
    opts = {"population": 8, "iterations": 3, "duration": 1.0, "progress": False, "seed": 4}
    pooled = tune(pd_key, workers=2, out_dir=tmp_path / "w2", **opts)  # workers dlopen the key
    python = tune(PD_PY, workers=1, out_dir=tmp_path / "py", **opts)
    assert pooled.history == python.history
    assert_array_equal(pooled.best_gains, python.best_gains)
    assert (tmp_path / "w2" / "pd_cpp" / "gains.json").is_file()


def test_a_plugin_law_flies_on_threads_and_on_a_process_pool_alike(pd_key):
    from pyquad.parallel import Evaluator

    # Processes by default (a plugin that crashes kills a worker, not the caller); threads
    # on request (its runs take no GIL).
    assert Evaluator(pd_key).pool == "processes"
    batch = pyquad.example_gains(pd_key) * np.linspace(0.6, 1.4, 6)[:, None]
    serial = pyquad.evaluate(pd_key, batch, duration=2.0)
    for pool in ("threads", "processes"):  # workers dlopen the key
        with Evaluator(pd_key, duration=2.0, workers=2, pool=pool) as ev:
            res = ev(batch)
        assert ev.kind == ("thread pool" if pool == "threads" else "process pool")
        assert_array_equal(res.itse, serial.itse)
        assert list(res.status) == list(serial.status)


def test_tuning_a_plugin_law_on_a_dask_cluster_loads_it_in_each_worker(pd_key, tmp_path):
    # Worker processes of a real scheduler on 127.0.0.1 dlopen the key's absolute path.
    pytest.importorskip("distributed")
    from test_dask_cluster import assert_tunes_alike_on_dask

    opts = {"population": 8, "iterations": 2, "duration": 1.0, "progress": False, "seed": 6}
    assert_tunes_alike_on_dask(pd_key, tmp_path, **opts)


PID_WRAPPER = r"""
#include "control/pid.hpp"
#include "control/plugin.hpp"

namespace {
quadbench::Controller* create(std::size_t, const double* g, std::size_t n, char*, std::size_t) {
  return new quadbench::PidController(std::vector<double>(g, g + n));
}
}  // namespace

extern "C" __attribute__((visibility("default"))) const quadbench_plugin* quadbench_plugin_v1() {
  static const quadbench::ParamSpec& spec = quadbench::PidController::Spec();
  static const std::vector<quadbench_param> params = [] {
    std::vector<quadbench_param> v;
    for (std::size_t i = 0; i < spec.size(); ++i)
      v.push_back({spec.names[i].c_str(), spec.lower[i], spec.upper[i]});
    return v;
  }();
  static const quadbench_law_info law{"pid_plugin", "the engine's PID as a plugin",
                                      params.data(), params.size(), nullptr};
  static const quadbench_plugin p{QUADBENCH_PLUGIN_API_VERSION, QUADBENCH_PLUGIN_ABI, &law, 1,
                                  &create};
  return &p;
}
"""


def test_the_engines_pid_compiled_as_a_plugin_flies_the_builtin_pid(built, monkeypatch):
    cpp = ROOT / "cpp"
    if not (cpp / "control" / "pid.cpp").is_file():
        pytest.skip("needs the source tree's cpp/")
    monkeypatch.setenv("CXXFLAGS", f"-I{cpp}")  # pid.hpp, axis_controller.hpp: not installed
    sources = [
        cpp / f
        for f in (
            "control/pid.cpp",
            "control/axis_controller.cpp",
            "control/outer_loop.cpp",
            "control/param_spec.cpp",
            "model/kmath.cpp",
        )
    ]
    key = f"{built('pid_wrapper', PID_WRAPPER, *sources)}:pid_plugin"
    assert pyquad.param_spec(key).names == pyquad.param_spec("pid").names
    g = pyquad.example_gains("pid")
    for scenario in ("nominal", "robust"):
        a = pyquad.simulate(key, g, scenario, duration=5.0, seed=1)
        b = pyquad.simulate("pid", g, scenario, duration=5.0, seed=1)
        assert a.itse == b.itse, scenario
        assert_array_equal(a.state, b.state)
        assert_array_equal(a.U, b.U)
    spec = pyquad.param_spec("pid")
    batch = g * np.random.default_rng(5).uniform(0.7, 1.3, size=(4, g.size))
    batch = np.clip(batch, spec.lower, spec.upper)
    mine = pyquad.evaluate(key, batch, "robust", duration=3.0, seed=3)
    theirs = pyquad.evaluate("pid", batch, "robust", duration=3.0, seed=3, engine="scalar")
    assert_array_equal(mine.itse, theirs.itse)


def test_keys_labels_and_pickling(pd_key):
    law = pyquad.load_controller(pd_key)
    assert pyquad.controller_key(law) == pd_key and pyquad.controller_label(pd_key) == "pd_cpp"
    assert pickle.loads(pickle.dumps(law)) is law
    assert pyquad.resolve_controller(pd_key) is law
    from pyquad.names import beyond_paper, check_controller

    assert check_controller(law) == pd_key and beyond_paper(pd_key)


def test_the_command_line_flies_a_plugin_law(pd_key):
    r = CliRunner().invoke(cli, ["simulate", "--ctrl", pd_key, "--duration", "2", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.output)
    assert doc["controller"] == "pd_cpp" and doc["status"] == "ok"
    g = pyquad.example_gains(pd_key)
    assert doc["itse"] == pyquad.simulate(pd_key, g, duration=2.0).itse
    r = CliRunner().invoke(cli, ["params", "--ctrl", pd_key])
    assert r.exit_code == 0 and "pd_cpp: 12 parameters" in r.output
    r = CliRunner().invoke(cli, ["simulate", "--ctrl", f"{pd_key[:-7]}:nope"])
    assert r.exit_code == 2 and "has no law 'nope'; it has: pd_cpp" in r.output


def test_a_wrong_gain_count_or_an_unknown_name_is_refused(pd_key):
    with pytest.raises(ValueError, match="12"):
        pyquad.simulate(pd_key, [1.0, 2.0])
    path = pd_key.rpartition(":")[0]
    with pytest.raises(ControllerError, match=f"plugin '{re.escape(path)}' has no law 'pid'"):
        pyquad.load_controller(f"{path}:pid")


def _expect(key: str, *pieces: str) -> str:
    with pytest.raises(ControllerError) as info:
        pyquad.load_controller(key)
    text = str(info.value)
    for piece in pieces:
        assert piece in text, (piece, text)
    return text


def test_files_that_are_not_plugins(tmp_path):
    garbage = tmp_path / "garbage.so"
    garbage.write_bytes(b"this is not an ELF file\n" * 10)
    _expect(f"{garbage}:x", str(garbage), "cannot load it", "expected a shared object")
    (tmp_path / "dir.so").mkdir()
    _expect(f"{tmp_path / 'dir.so'}:x", "dir.so", "directory")
    _expect(f"{tmp_path / 'missing.so'}:x", "no such plugin file", "missing.so")
    libm = next(
        (
            line.split()[-1]
            for line in Path("/proc/self/maps").read_text().splitlines()
            if re.search(r"/libm[.-][^/]*so", line)
        ),
        None,
    )
    if libm is None:
        pytest.skip("no libm mapped to borrow")
    (tmp_path / "libm.so").symlink_to(libm)
    _expect(
        f"{tmp_path / 'libm.so'}:sin",
        "libm.so",
        "no function quadbench_plugin_v1()",
        "QUADBENCH_PLUGIN",
    )


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads any file")
def test_an_unreadable_file(tmp_path, pd_key):
    locked = tmp_path / "locked.so"
    locked.write_bytes(Path(pd_key.rpartition(":")[0]).read_bytes())
    locked.chmod(0)
    _expect(f"{locked}:pd_cpp", "locked.so", "cannot read it")


HEADER = '#include "control/plugin.hpp"\n'
LAW = (
    HEADER
    + r"""
struct Law final : quadbench::PluginController {
  explicit Law(const std::vector<double>& g) {
    if (g[0] > 1.5) throw std::runtime_error("gain a too large for this law");
  }
  struct Run final : quadbench::ControlRun {
    quadbench::ControlOutput step(const quadbench::ControlInput& in) override {
      if (in.t > 0.01) throw std::runtime_error("lost the plot");
      return {};
    }
  };
  std::unique_ptr<quadbench::ControlRun> start(const quadbench::ControlContext&) const override {
    return std::make_unique<Run>();
  }
};
const quadbench_param kParams[] = {{"a", 0.0, 2.0}};
"""
)


def _one_law(name: str) -> str:
    return f'QUADBENCH_PLUGIN(QUADBENCH_LAW(Law, "{name}", "", kParams, nullptr))\n'


def _raw_plugin(version: str = "QUADBENCH_PLUGIN_API_VERSION", size_fix: str = "") -> str:
    return (
        LAW
        + rf"""
quadbench::Controller* create(std::size_t, const double* g, std::size_t n, char*, std::size_t) {{
  return new Law(std::vector<double>(g, g + n));
}}
extern "C" __attribute__((visibility("default"))) const quadbench_plugin* quadbench_plugin_v1() {{
  static const quadbench_law_info law{{"raw", "", kParams, 1, nullptr}};
  static quadbench_plugin p{{{version}, QUADBENCH_PLUGIN_ABI, &law, 1, &create}};
  {size_fix}
  return &p;
}}
"""
    )


def test_plugins_that_are_wrong_inside(built):
    nosym = built("nosym", HEADER + 'extern "C" int something_else() { return 1; }\n')
    _expect(f"{nosym}:x", str(nosym), "no function quadbench_plugin_v1()", "undefined symbol")
    old = built("version", _raw_plugin(version="7"))
    _expect(f"{old}:raw", str(old), "plugin interface version 7", "loads version 1")
    abi = built("abi", _raw_plugin(size_fix="p.abi.sizes[0] += 8;"))
    _expect(f"{abi}:raw", "sizeof(ControlContext)", "other headers", "rebuild it")
    taken = built("taken", LAW + _one_law("pid"))
    _expect(f"{taken}:pid", str(taken), "law 'pid' has a built-in controller's name")
    bounds = LAW.replace('{"a", 0.0, 2.0}', '{"a", 3.0, 2.0}')
    bad = built("bounds", bounds + _one_law("b"))
    _expect(f"{bad}:b", str(bad), "law 'b'", "lower")


@pytest.mark.parametrize("how", ["macro", "raw"])  # raw: its create() lets exceptions out
def test_a_law_that_throws_stops_its_run_with_controller_error(built, how):
    macro = LAW + _one_law("raw")
    key = f"{built('throws_' + how, macro if how == 'macro' else _raw_plugin())}:raw"
    with pytest.raises(ControllerError, match="creating it failed: gain a too large"):
        pyquad.simulate(key, [1.9], duration=0.1)
    with pytest.raises(ControllerError, match=r"plugin law 'raw' .*step at t = 0.01.* lost the"):
        pyquad.simulate(key, [1.0], duration=0.1)
    with pytest.raises(ValueError, match=r"a = 2.5 is outside its range \[0, 2\]"):
        pyquad.simulate(key, [2.5], duration=0.1)  # quadbench's own check, before create()


UNDEFINED = LAW.replace(
    "return {};",
    "quadbench::ControlOutput o; o.phi_d = quadbench::total_thrust(1, 0, 0, 1); return o;",
) + _one_law("u")


def test_an_engine_function_the_plugin_cannot_reach(toolchain, tmp_path):
    src = tmp_path / "undefined.cpp"
    src.write_text(UNDEFINED)
    with pytest.raises(BuildError, match="total_thrust"):
        build_law([src], tmp_path / "u.so", echo=False)
    cmd = [c for c in build_command([src], tmp_path / "u.so") if c != "-Wl,--no-undefined"]
    subprocess.run(cmd, check=True, capture_output=True)
    _expect(f"{tmp_path / 'u.so'}:u", "u.so", "cannot load it", "undefined symbol")


def test_build_law_says_when_there_is_no_compiler(tmp_path, monkeypatch):
    monkeypatch.setenv("CXX", "no-such-compiler-here")
    with pytest.raises(BuildError, match="no C\\+\\+ compiler found"):
        build_law([PD_CPP], tmp_path / "x.so")
    r = subprocess.run(
        [sys.executable, "-P", "-m", "pyquad.build_law", str(PD_CPP)],
        capture_output=True,
        text=True,
        env={**os.environ, "CXX": "no-such-compiler-here"},
        check=False,
    )
    assert r.returncode == 1 and "no C++ compiler found" in r.stderr
    with pytest.raises(BuildError, match="no such source file"):
        build_law([tmp_path / "none.cpp"])


CRASH = LAW.replace('throw std::runtime_error("lost the plot")', "std::raise(SIGSEGV)").replace(
    HEADER, HEADER + "#include <csignal>\n"
) + _one_law("crash")


def test_a_plugin_law_that_crashes_the_command_is_reported(built):
    quadbench = Path(sys.executable).with_name("quadbench")
    if not quadbench.is_file():
        pytest.skip("needs the installed quadbench command")
    key = f"{built('crash', CRASH)}:crash"
    gains = Path(key.rpartition(":")[0]).with_suffix(".json")
    gains.write_text('{"controller": "crash", "gains": {"a": 1.0}}')
    r = subprocess.run(
        [str(quadbench), "simulate", "--ctrl", key, "--gains", str(gains), "--duration", "0.1"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert r.returncode == 1, r.stderr
    assert "the process flying the C++ plugin law 'crash' was killed by SIGSEGV" in r.stderr

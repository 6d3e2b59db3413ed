"""Fault injection, input files (issue 24, classes 1 and 2), generated rather than listed:

- every key of the scenario schema (sections, disturbance kinds, trajectory kinds) x a
  family of wrong values made from its own rule: wrong types (strings, booleans, lists and
  tables where a number is expected and the reverse), NaN and infinities, integers too
  large for a double, values on and just beyond each bound, values that overflow once
  divided by dt, deep nesting;
- every kind of input file (scenario TOML, waypoint CSV, gains JSON, a Python law's file,
  the tuning, Pareto and map checkpoints, the study database) x {FIFO, directory, link to
  /dev/zero, oversize, non-UTF-8 byte at a random offset, deep nesting, NaN, repeated key,
  a huge CSV field}.

Each goes through the command line and must end in a clean error: status 1 or 2, one or
two lines, no traceback, naming the file (and the key, the offset); a FIFO must not block
(a deadline turns a hang into a failure). The tally is printed with the session's."""

from __future__ import annotations

import json
import math
import os
import random
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import tomli_w
from click.testing import CliRunner
from conftest import deadline, record_fault
from quadbench_cli.main import cli

from pyquad import safe_read
from pyquad.scenario_schema import DISTURBANCES, SECTIONS, SENSOR_GROUPS, TRAJECTORIES

HUGE_INT = int("9" * 400)


def problem(run: Any, *words: str) -> str | None:
    """Why ``run`` is not a clean error naming every one of ``words`` (None if it is)."""
    if run.exit_code not in (1, 2):
        return f"exit {run.exit_code}: {run.output[-300:]!r} {run.exception!r}"
    if "Traceback" in run.output:
        return "traceback"
    if isinstance(run.exception, Exception) and not isinstance(run.exception, SystemExit):
        return f"exception {run.exception!r}"
    lines = [ln for ln in run.output.splitlines() if ln.strip()]
    error = [ln for ln in lines if not ln.startswith(("Usage:", "Try "))]
    if not 1 <= len(error) <= 2:
        return f"{len(error)} lines: {run.output[-300:]!r}"
    missing = [w for w in words if w not in run.output]
    return f"does not name {missing}: {run.output!r}" if missing else None


def invoke(args: list[str]) -> Any:
    with deadline():
        return CliRunner().invoke(cli, args)


def tally(kind: str, cases: list[tuple[str, Callable[[], str | None]]]) -> None:
    """Run every case, record each outcome, fail listing the cases that were not clean."""
    bad = []
    for name, case in cases:
        why = case()
        record_fault(kind, "clean error" if why is None else "not clean")
        if why is not None:
            bad.append(f"{name}: {why}")
    assert not bad, f"{len(bad)} of {len(cases)} not clean:\n" + "\n".join(bad[:10])


# ------------------------------------------------------------ class 1: scenario values


def wrong_values(check: Any) -> list[Any]:
    """Values ``check`` must refuse, made from the rule it carries (scenario_schema)."""
    kind = getattr(check, "kind", None)
    if kind == "optional":
        word = check.word
        return [*wrong_values(check.inner), word.capitalize(), word.upper(), ""]
    if kind == "real":
        out: list[Any] = ["1.0", True, False, [1.0], {"v": 1.0}, math.nan, math.inf, -math.inf]
        out += [HUGE_INT, -HUGE_INT]
        if math.isfinite(check.lo):
            out += [math.nextafter(check.lo, -math.inf)] + ([check.lo] if check.lo_open else [])
        if math.isfinite(check.hi):
            out += [math.nextafter(check.hi, math.inf)] + ([check.hi] if check.hi_open else [])
        return out
    if kind == "integer":
        return [1.5, "3", True, [1], {"v": 1}, check.lo - 1, check.hi + 1, HUGE_INT, -HUGE_INT]
    if kind == "choice":
        first = check.names[0]
        return [1, True, [first], {"v": first}, first + "x", first.upper(), ""]
    if kind == "vector":
        n, element = check.n, check.element
        good = [0.5] * n
        out = ["1.0", True, {"v": 1.0}, [], [0.5] * (n + 1), [[0.5]] * n]
        out += [good[:-1]] if n > 2 else []
        out += [good[:-1] + [bad] for bad in wrong_values(element) if not isinstance(bad, list)]
        return out
    raise AssertionError(f"no rule on {check!r}")


# What a section, kind or trajectory needs besides the key under test.
DIST_BASE: dict[str, dict[str, Any]] = {
    "paper": {},
    "force": {"force": [1.0, 0.0, 0.0]},
    "gust": {"intensity": 1.0, "length_scale": 50.0},
    "impulse": {"force": [1.0, 0.0, 0.0], "start": 1.0, "duration": 0.5},
}
TRAJ_BASE: dict[str, dict[str, Any]] = {
    "spiral": {},
    "hover": {},
    "step": {"steps": [{"t": 1.0, "position": [0.0, 0.0, 1.0]}]},
    "circle": {},
    "lemniscate": {},
    "waypoints": {"points": [[0.0, 0.0, 0.0, 1.0, 0.0], [1.0, 1.0, 0.0, 1.0, 0.0]]},
}
# Keys whose structure pyquad.scenarios checks itself: their own families.
STRUCTURED = {
    "steps": [
        "x", 1, [], [1], [{"t": "a", "position": [0.0, 0.0, 1.0]}],
        [{"t": 1.0, "position": [0.0, 0.0]}], [{"t": 1.0}], [{"position": [0.0, 0.0, 1.0]}],
        [{"t": 1.0, "position": [0.0, 0.0, 1.0], "extra": 1}],
        [{"t": HUGE_INT, "position": [0.0, 0.0, 1.0]}],
        [{"t": 2.0, "position": [0.0, 0.0, 1.0]}, {"t": 1.0, "position": [0.0, 0.0, 1.0]}],
    ],
    "points": [
        "x", 1, {"v": 1}, [[0.0, 0.0, 0.0, 1.0, 0.0]], [[0.0, 0.0, 0.0, 1.0]] * 2,
        [["a", 0, 0, 1, 0], [1, 0, 0, 1, 0]], [{"t": 0}, {"t": 1}],
        [[0, 0, 0, 1, 0], [1, 0, 0, math.nan, 0]], [[0, 0, 0, 1, 0], [HUGE_INT, 0, 0, 1, 0]],
        [[1, 0, 0, 1, 0], [1, 0, 0, 1, 0]],
    ],
    "file": [1, [], {"v": "w.csv"}, True, "missing.csv"],
}  # fmt: skip
# Values each rule allows on its own, refused with the run's other settings (_check_run).
LONG_RUN = {"run": {"duration": 2000.0}}
IN_CONTEXT: dict[tuple[str, str], list[tuple[Any, dict[str, Any]]]] = {
    ("run", "dt"): [(5e-324, {}), (1e-300, {}), (3e-4, {}), (0.01 * (1 - 1e-6), {})],
    ("run", "duration"): [(1e-12, {}), (0.0005, {}), (19.9999, {})],
    ("sensors", "delay"): [(1e308, {}), (20.0, {}), (0.0015, {}), (1001.0, LONG_RUN)],
    ("sensors", "sample_rate"): [(5e-324, {}), (1e308, {}), (300.0, {}), (1e-300, {})],
    ("plant", "motor_time_constant"): [(1e-4, {}), (5e-324, {})],
}


def scenario_cases() -> list[tuple[str, dict[str, Any], str]]:
    """(case name, scenario document, the key its error must name)."""
    cases: list[tuple[str, dict[str, Any], str]] = []
    for section, keys in SECTIONS.items():
        for key, spec in keys.items():
            values = [(v, {}) for v in wrong_values(spec.check)]
            for v, context in values + IN_CONTEXT.get((section, key), []):
                doc = {**context, section: {**context.get(section, {}), key: v}}
                cases.append((f"{section}.{key}={v!r:.40}", doc, f"{section}.{key}"))
    for group, keys in SENSOR_GROUPS.items():  # [sensors.position], [sensors.imu]
        for key, spec in keys.items():
            for v in wrong_values(spec.check):
                doc = {"sensors": {group: {key: v}}}
                cases.append((f"sensors.{group}.{key}={v!r:.40}", doc, f"sensors.{group}.{key}"))
        for v in [1, "x", [1, 2]]:
            cases.append((f"sensors.{group}={v!r}", {"sensors": {group: v}}, f"sensors.{group}"))
    for kind, keys in DISTURBANCES.items():
        for key, spec in keys.items():
            for v in wrong_values(spec.check):
                d = {"kind": kind, **DIST_BASE[kind], key: v}
                doc = {"plant": {"linear_drag": 0.1}, "disturbance": [d]}
                cases.append((f"{kind}.{key}={v!r:.40}", doc, f"disturbance[0].{key}"))
    for kind, keys in TRAJECTORIES.items():
        for key, spec in keys.items():
            wrong = STRUCTURED.get(key) or wrong_values(spec.check)
            for v in wrong:
                t = {"kind": kind, **TRAJ_BASE[kind], key: v}
                if key == "file":
                    t.pop("points")
                cases.append((f"{kind}.{key}={v!r:.40}", {"trajectory": t}, key))
    for v in [1, True, ["paper"], {"v": "paper"}, "", "Paper"]:
        cases.append((f"disturbance kind={v!r}", {"disturbance": [{"kind": v}]}, "kind"))
        cases.append((f"trajectory kind={v!r}", {"trajectory": {"kind": v}}, "kind"))
    for top in ("name", "description"):
        for v in [1, True, [1], {"v": 1}, 1.5]:
            cases.append((f"{top}={v!r}", {top: v}, top))
    for section in [*SECTIONS, "disturbance", "trajectory"]:
        for v in [1, "x", [1, 2]] if section != "disturbance" else [1, "x", {"kind": "paper"}]:
            cases.append((f"{section}={v!r}", {section: v}, section))
    return cases


def test_every_scenario_key_refuses_every_wrong_value(tmp_path):
    (tmp_path / "w.csv").write_text("t,x,y,z,psi\n0,0,0,1,0\n1,1,0,1,0\n")
    runs = []
    for i, (name, doc, key) in enumerate(scenario_cases()):
        path = tmp_path / f"s{i}.toml"
        path.write_text(tomli_w.dumps(doc))

        def case(path=path, key=key) -> str | None:
            r = invoke(["simulate", "--ctrl", "bsc", "--scenario", str(path)])
            allowed = "no such file" if "missing" in r.output else "allowed"
            return problem(r, str(path), key, allowed) or (
                None if r.exit_code == 2 else f"exit {r.exit_code}"
            )

        runs.append((name, case))
    assert len(runs) > 400
    tally("scenario value (every key x wrong values)", runs)


def test_deep_nesting_and_long_values_in_a_scenario(tmp_path):
    runs = []
    for depth in (65, 3000):
        for where in ("plant.linear_drag", "initial.state", "trajectory.points"):
            section, key = where.split(".")
            path = tmp_path / f"deep-{depth}-{key}.toml"
            path.write_text(f"[{section}]\n{key} = " + "[" * depth + "1" + "]" * depth + "\n")
            runs.append((path.name, lambda p=path: problem(invoke(_sim(p)), str(p), "nested")))
    long = "[" + "1," * 50_000 + "1]"
    for key, text in [
        ("name", f"name = {long}"),
        ("plant.mass", f"[plant]\nmass = {long}"),
        ("plant.kkk", "[plant]\n" + "k" * 100_000 + " = 1"),
        ("run.seed", "[run]\nseed = " + "9" * 100_000),
    ]:
        path = tmp_path / f"long-{key}.toml"
        path.write_text(text + "\n")

        def case(p=path, key=key) -> str | None:
            r = invoke(_sim(p))
            return problem(r, str(p), key[:9]) or (None if len(r.output) < 2000 else "too long")

        runs.append((path.name, case))
    tally("scenario value (nesting, length)", runs)


def test_every_gains_value_refuses_every_wrong_value(tmp_path):
    """A gains file's values go through the same kind of family: every parameter of a law
    x wrong types, non-finite, huge, out of its bounds; and the document's shape."""
    import pyquad

    runs = []
    for ctrl in ("bsc", "pid"):
        spec = pyquad.param_spec(ctrl)
        good = {n: float(v) for n, v in zip(spec.names, pyquad.example_gains(ctrl))}
        for name, lo, hi in zip(spec.names, spec.lower, spec.upper):
            bad = ["1.0", True, None, [1.0], {"v": 1}, HUGE_INT, -HUGE_INT, 1e400, -1e400]
            bad += [math.nextafter(float(lo), -math.inf), math.nextafter(float(hi), math.inf)]
            for v in bad:
                text = json.dumps({"controller": ctrl, "gains": {**good, name: "@"}})
                runs.append(
                    (f"{ctrl} {name}={v!r:.30}", _gains_case(tmp_path, ctrl, text, v, name))
                )
        for doc in [[], "x", {"controller": ctrl}, {"controller": [ctrl], "gains": good},
                    {"controller": ctrl, "gains": [1.0]}, {"controller": ctrl, "gains": "x"},
                    {"controller": ctrl, "gains": {**good, "zz": 1.0}},
                    {"controller": ctrl, "gains": dict(list(good.items())[1:])}]:  # fmt: skip
            text = json.dumps(doc)
            runs.append((f"{ctrl} document {text:.40}", _gains_case(tmp_path, ctrl, text)))
    tally("gains file value (every parameter x wrong values)", runs)


def _gains_case(tmp: Path, ctrl: str, text: str, v: Any = None, name: str = "") -> Callable:
    def case() -> str | None:
        path = tmp / "g.json"
        infinite = isinstance(v, float) and math.isinf(v)  # written as JSON reads it back
        raw = ("1e400" if v > 0 else "-1e400") if infinite else json.dumps(v)
        path.write_text(text.replace('"@"', raw))
        r = invoke(["simulate", "--ctrl", ctrl, "--gains", str(path)])
        return problem(r, str(path), name) or (None if r.exit_code == 2 else f"exit {r.exit_code}")

    return case


def _sim(path: Path) -> list[str]:
    return ["simulate", "--ctrl", "bsc", "--scenario", str(path)]


# ----------------------------------------------------------- class 2: files and their kind


def make_fifo(p: Path) -> None:
    os.mkfifo(p)


def make_dir(p: Path) -> None:
    p.mkdir()


def make_zero_link(p: Path) -> None:
    p.symlink_to("/dev/zero")


def make_oversize(limit: int) -> Callable[[Path], None]:
    def make(p: Path) -> None:
        with open(p, "wb") as fh:
            fh.truncate(limit + 1)  # sparse: costs no disk

    return make


NOT_REGULAR = {"FIFO": make_fifo, "directory": make_dir, "link to /dev/zero": make_zero_link}


def non_utf8(good: bytes, rng: random.Random) -> tuple[Callable[[Path], None], str]:
    """A writer of ``good`` with one byte replaced by 0xff at a random offset, and the
    words its error must hold."""
    offset = rng.randrange(len(good))
    data = bytearray(good)
    data[offset] = 0xFF
    return (lambda p: p.write_bytes(bytes(data))), f"offset {offset})"


@pytest.fixture(scope="module")
def stores(tmp_path_factory) -> dict[str, Path]:
    """A finished tiny tuning run and Pareto run (their checkpoints are corrupted below)."""
    root = tmp_path_factory.mktemp("stores")
    tune = ["tune", "--ctrl", "bsc", "--population", "6", "--iterations", "1"]
    tune += ["--duration", "1", "--workers", "1", "--no-progress", "--out", str(root / "tune")]
    pareto = ["pareto", "--ctrl", "bsc", "--population", "6", "--generations", "1"]
    pareto += ["--duration", "1", "--workers", "1", "--no-progress", "--no-figures"]
    pareto += ["--out", str(root / "pareto")]
    for args in (tune, pareto):
        r = CliRunner().invoke(cli, args)
        assert r.exit_code == 0, r.output
    ckpt = next((root / "pareto").rglob("checkpoint.json"))
    return {"tune": root / "tune", "tune_args": tune, "pareto": ckpt.parent, "pareto_args": pareto}


def file_kinds(tmp: Path, stores: dict[str, Any]) -> list[dict[str, Any]]:
    """Every kind of input file: where it goes, the command that reads it, its good bytes
    (None: binary), whether it is JSON or TOML, and its size limit."""
    scen = tmp / "good.toml"
    scen.write_text("[plant]\nmass = 5.2\n")
    csv_scen = tmp / "wp.toml"
    csv_scen.write_text('[trajectory]\nkind = "waypoints"\nfile = "wp.csv"\n')
    gains = json.dumps({"controller": "bsc", "gains": {"x.a1": 2.0}}).encode()
    tune_dir, pareto_dir = stores["tune"] / "bsc", stores["pareto"]
    return [
        {"kind": "scenario TOML", "path": tmp / "s.toml", "syntax": "toml",
         "args": lambda p: _sim(p), "good": b'name = "x"\n[plant]\nmass = 5.2\n',
         "limit": safe_read.MAX_SCENARIO_BYTES},
        {"kind": "waypoint CSV", "path": tmp / "wp.csv", "syntax": "csv",
         "args": lambda p: _sim(csv_scen), "good": b"t,x,y,z,psi\n0,0,0,1,0\n1,1,0,1,0\n",
         "limit": safe_read.MAX_CSV_BYTES},
        {"kind": "gains JSON", "path": tmp / "g.json", "syntax": "json",
         "args": lambda p: ["simulate", "--ctrl", "bsc", "--gains", str(p)], "good": gains,
         "limit": safe_read.MAX_GAINS_BYTES},
        {"kind": "Python law file", "path": tmp / "law.py", "syntax": None,
         "args": lambda p: ["simulate", "--ctrl", f"{p}:PD"], "good": None, "limit": None},
        {"kind": "tuning checkpoint.json", "path": tune_dir / "checkpoint.json",
         "syntax": "json", "args": lambda p: [*stores["tune_args"], "--resume"],
         "good": (tune_dir / "checkpoint.json").read_bytes(),
         "limit": safe_read.MAX_CHECKPOINT_JSON_BYTES},
        {"kind": "tuning checkpoint.npz", "path": tune_dir / "checkpoint.npz", "syntax": None,
         "args": lambda p: [*stores["tune_args"], "--resume"], "good": None,
         "limit": safe_read.MAX_CHECKPOINT_ARRAYS_BYTES},
        {"kind": "Pareto checkpoint.json", "path": pareto_dir / "checkpoint.json",
         "syntax": "json", "args": lambda p: [*stores["pareto_args"], "--resume"],
         "good": (pareto_dir / "checkpoint.json").read_bytes(),
         "limit": safe_read.MAX_CHECKPOINT_JSON_BYTES},
        {"kind": "map checkpoint", "path": tmp / "map" / "map_checkpoint.json",
         "syntax": "json", "args": lambda p: _map_args(p.parent), "good": None,
         "limit": safe_read.MAX_CHECKPOINT_JSON_BYTES},
        {"kind": "gains file in --gains-dir", "path": tmp / "gd" / "bsc" / "gains.json",
         "syntax": "json", "args": lambda p: ["nominal", "--ctrl", "bsc", "--gains-dir",
         str(p.parents[1]), "--duration", "1", "--no-figures", "--out", str(tmp / "nom")],
         "good": gains, "limit": safe_read.MAX_GAINS_BYTES},
        {"kind": "study database (study)", "path": tmp / "s2.sqlite", "syntax": None,
         "args": lambda p: ["study", "--ctrl", "bsc", "--seeds", "1", "--population", "6",
         "--budget", "12", "--duration", "1", "--no-progress", "--db", str(p)],
         "good": None, "limit": None},
        {"kind": "study database", "path": tmp / "s.sqlite", "syntax": None,
         "args": lambda p: ["study", "report", "--db", str(p), "--out", str(tmp / "rep")],
         "good": None, "limit": None},
    ]  # fmt: skip


def _map_args(out: Path) -> list[str]:
    return ["map", "--ctrl", "bsc", "--example-gains", "--points", "2", "--seeds", "1",
            "--duration", "1", "--workers", "1", "--no-progress", "--no-figures",
            "--out", str(out), "--resume"]  # fmt: skip


def file_faults(spec: dict[str, Any], rng: random.Random, samples: int) -> list[tuple]:
    """(fault name, writer, words the error must hold) for one kind of file."""
    faults: list[tuple] = [(name, make, ()) for name, make in NOT_REGULAR.items()]
    if spec["limit"] is not None:
        faults.append(("oversize", make_oversize(spec["limit"]), ("allowed: at most",)))
    if spec["good"] is not None:
        for _ in range(samples):
            make, words = non_utf8(spec["good"], rng)
            faults.append(("non-UTF-8 byte", make, (words,)))
    deep = "[" * 3000 + "]" * 3000
    if spec["syntax"] == "json":
        faults.append(("deep nesting", lambda p: p.write_text('{"a": ' + deep + "}"), ()))
        if spec["kind"] in ("gains JSON", "map checkpoint"):  # written strict
            faults.append(("NaN", lambda p: p.write_text('{"a": NaN}'), ("NaN",)))
            faults.append(("repeated key", lambda p: p.write_text('{"a":1,"a":2}'), ("dup",)))
    if spec["syntax"] == "toml":
        faults.append(("deep nesting", lambda p: p.write_text("a = " + deep), ("nested",)))
    if spec["syntax"] == "csv":
        for n in (safe_read.MAX_CSV_FIELD + 1, 200_000):
            text = "t,x,y,z,psi\n0,0,0,1,0\n1,1,0,1," + "0" * n + "\n"
            faults.append((f"field of {n}", lambda p, t=text: p.write_text(t), ("column",)))
    return faults


def _file_cases(tmp_path: Path, stores: dict[str, Any], samples: int) -> list[tuple]:
    rng = random.Random(2024)
    runs = []
    for spec in file_kinds(tmp_path, stores):
        for name, make, words in file_faults(spec, rng, samples):

            def case(spec=spec, make=make, words=words) -> str | None:
                path: Path = spec["path"]
                backup = path.read_bytes() if path.is_file() else None
                path.parent.mkdir(parents=True, exist_ok=True)
                _remove(path)
                make(path)
                try:
                    return problem(invoke(spec["args"](path)), str(path), *words)
                finally:
                    _remove(path)
                    if backup is not None:
                        path.write_bytes(backup)

            runs.append((f"{spec['kind']}: {name}", case))
    return runs


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif os.path.lexists(path):
        path.unlink()


def test_every_input_file_kind_refuses_what_is_not_a_sound_file(tmp_path, stores):
    runs = _file_cases(tmp_path, stores, samples=2)
    assert len(runs) >= 40
    tally("input file (every kind x not regular, oversize, non-UTF-8, nesting)", runs)


@pytest.mark.slow
def test_non_utf8_at_many_offsets(tmp_path, stores, request):
    if "slow" not in (request.config.getoption("markexpr") or ""):
        pytest.skip("a larger sample: run with -m slow")
    tally("input file (slow: non-UTF-8 at 30 offsets)", _file_cases(tmp_path, stores, 30))


def test_a_fifo_scenario_does_not_block_a_real_process(tmp_path):
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    exe = Path(sys.executable).with_name("quadbench")
    r = subprocess.run(
        [str(exe), *_sim(fifo)],
        capture_output=True,
        text=True,
        timeout=120,
        stdin=subprocess.DEVNULL,
    )
    ok = r.returncode == 2 and "FIFO" in r.stderr and "Traceback" not in r.stderr
    record_fault("input file (subprocess, FIFO scenario)", "clean error" if ok else "not clean")
    assert ok, r.stderr


def test_simulate_flies_the_files_run_length_unless_told(tmp_path):
    """docs/scenarios.md: simulate's duration and dt default to the file's [run] values."""
    import pyquad

    path = tmp_path / "short.toml"
    path.write_text("[run]\nduration = 2.0\ndt = 0.002\n")
    want = pyquad.simulate("bsc", pyquad.example_gains("bsc"), str(path))
    at_1ms = pyquad.simulate("bsc", pyquad.example_gains("bsc"), str(path), dt=0.001)
    assert want.itse != at_1ms.itse
    r = CliRunner().invoke(cli, ["simulate", "--ctrl", "bsc", "--scenario", str(path), "--json"])
    out = json.loads(r.output)
    assert out["t_end"] == 2.0 and out["itse"] == want.itse, out
    args = ["simulate", "--ctrl", "bsc", "--scenario", str(path), "--json", "--duration", "1"]
    assert json.loads(CliRunner().invoke(cli, [*args, "--dt", "0.001"]).output)["t_end"] == 1.0

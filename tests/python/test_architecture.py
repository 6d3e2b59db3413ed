"""The package's shape: no import cycle, imports only downwards, modest module and function
sizes, and CLI help that states every option's default (docs/architecture.md)."""

from __future__ import annotations

import ast
from pathlib import Path

import click
import pytest

import pyquad

PACKAGE = Path(pyquad.__file__).parent
CLI = Path(__file__).resolve().parents[2] / "cli" / "quadbench_cli"

#: Layers, lowest first; a module may import its own layer and the ones before it. The
#: package's ``__init__`` is the public face: it may import anything, nothing imports it.
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    (
        "engine face",
        (
            "pyquad._core",
            "pyquad.digests",
            "pyquad.defined_db",
            "pyquad.engine",
            "pyquad.fileio",
            "pyquad.gains",
            "pyquad.lazy",
            "pyquad.locks",
            "pyquad.metrics",
            "pyquad.names",
            "pyquad.progress",
            "pyquad.rows",
            "pyquad.shipped",
            "pyquad.jit",
            "pyquad.jit_native",
            "pyquad.controllers",
            "pyquad.plugins",
            "pyquad.build_law",
            "pyquad.scenarios",
            "pyquad.scenario_schema",
            "pyquad.safe_read",
            "pyquad.values",
        ),
    ),
    ("search", ("pyquad.optim", "pyquad.parallel", "pyquad.pools", "pyquad.tuning")),
    ("results", ("pyquad.results", "pyquad.gains_sets")),
    ("rendering", ("pyquad.render",)),
    ("studies", ("pyquad.studies",)),
    ("league", ("pyquad.league",)),
)
MAX_MODULE_LINES = 450
MAX_FUNCTION_LINES = 90


def _module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _sources() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _known(modules: dict[str, Path]) -> set[str]:
    """The package's modules, the compiled engine ``pyquad._core`` included."""
    return set(modules) | {"pyquad._core"}


def _target(name: str, modules: set[str]) -> str | None:
    """The package module ``name`` refers to: itself, or its longest prefix that is one."""
    while name:
        if name in modules:
            return name
        name = name.rpartition(".")[0]
    return None


def _imports(module: str, path: Path, modules: set[str]) -> set[str]:
    """Package modules imported anywhere in the file (also inside functions)."""
    is_package = path.name == "__init__.py"
    base = module if is_package else module.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parent = base.split(".")
                parent = parent[: len(parent) - (node.level - 1)]
                stem = ".".join(parent + ([node.module] if node.module else []))
            else:
                stem = node.module or ""
            # "from . import x" imports the submodule x if there is one, else x from stem.
            names = [
                f"{stem}.{a.name}" if f"{stem}.{a.name}" in modules else stem for a in node.names
            ]
        for n in names:
            if n == "pyquad" or n.startswith("pyquad."):
                t = _target(n, modules)
                if t is not None and t != module:
                    out.add(t)
    return out


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    modules = _sources()
    return {m: _imports(m, p, _known(modules)) for m, p in modules.items()}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    stack: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        stack.append(m)
        for n in sorted(graph.get(m, ())):
            if state.get(n) == 1:
                return stack[stack.index(n) :] + [n]
            if n not in state:
                found = visit(n)
                if found:
                    return found
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state:
            found = visit(m)
            if found:
                return found
    return None


def test_the_import_walker_sees_relative_absolute_and_local_imports():
    g = {"pyquad.results": {"pyquad.metrics"}, "pyquad.metrics": {"pyquad.engine"}}
    assert _cycle(g) is None
    g["pyquad.engine"] = {"pyquad.results"}
    assert _cycle(g) == ["pyquad.engine", "pyquad.results", "pyquad.metrics", "pyquad.engine"]
    modules = _sources()
    # render/files.py imports figures inside a function, and tables at the top.
    files = _imports("pyquad.render.files", modules["pyquad.render.files"], _known(modules))
    assert {"pyquad.render.figures", "pyquad.render.tables", "pyquad.results"} <= files


def test_no_import_cycle(graph):
    cycle = _cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def _layer(module: str) -> int | None:
    if module == "pyquad":
        return len(LAYERS)
    for i, (_, prefixes) in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return i
    return None


def test_every_module_has_a_layer(graph):
    missing = sorted(m for m in graph if _layer(m) is None)
    assert not missing, f"modules with no layer (add them to LAYERS): {missing}"


def test_imports_only_go_down(graph):
    bad = []
    for m, targets in sorted(graph.items()):
        lm = _layer(m)
        for t in sorted(targets):
            lt = _layer(t)
            if lm is not None and lt is not None and lt > lm:
                bad.append(f"{m} ({LAYERS[lm][0] if lm < len(LAYERS) else 'api'}) imports {t}")
    assert not bad, "imports against the layers:\n" + "\n".join(bad)


def test_rendering_imports_no_study_and_the_engine_face_nothing_above_it(graph):
    render = [
        f"{m} -> {t}"
        for m, ts in graph.items()
        if m.startswith("pyquad.render")
        for t in ts
        if t.startswith("pyquad.studies")
    ]
    assert not render, f"rendering imports a study: {render}"
    face = [
        f"{m} -> {t}"
        for m, ts in graph.items()
        if _layer(m) == 0
        for t in ts
        if (_layer(t) or 0) > 0
    ]
    assert not face, f"the engine face imports from above it: {face}"


def _python_files() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py")) + sorted(CLI.rglob("*.py"))


def test_modules_and_functions_stay_small():
    long_modules, long_functions = [], []
    for p in _python_files():
        text = p.read_text()
        n = len(text.splitlines())
        if n > MAX_MODULE_LINES:
            long_modules.append(f"{p.name}: {n} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                size = (node.end_lineno or node.lineno) - node.lineno + 1
                if size > MAX_FUNCTION_LINES:
                    long_functions.append(f"{p.name}:{node.lineno} {node.name}: {size} lines")
    assert not long_modules, f"modules over {MAX_MODULE_LINES} lines: {long_modules}"
    assert not long_functions, f"functions over {MAX_FUNCTION_LINES} lines: {long_functions}"


def _options():
    from quadbench_cli.main import cli

    for name, command in sorted(cli.commands.items()):
        for p in command.params:
            if isinstance(p, click.Option):
                yield name, p


def test_every_option_has_help_that_states_its_default():
    bad = []
    for name, p in _options():
        if p.is_flag or p.required:
            continue
        text = p.help or ""
        if not text:
            bad.append(f"{name} {p.opts[0]}: no help")
        elif not (p.show_default is True or "default" in text.lower()):
            bad.append(f"{name} {p.opts[0]}: help does not state the default")
    assert not bad, "\n".join(bad)


def test_flags_and_required_options_have_help_too():
    missing = [f"{name} {p.opts[0]}" for name, p in _options() if not p.help]
    assert not missing, f"options without help: {missing}"


def test_every_command_renders_its_help():
    from click.testing import CliRunner
    from quadbench_cli.main import cli

    for name in sorted(cli.commands):
        r = CliRunner().invoke(cli, [name, "--help"])
        assert r.exit_code == 0, (name, r.output)
        if any(p.name in ("controller", "controllers") for p in cli.commands[name].params):
            assert (
                "[" + "|".join(pyquad.CONTROLLERS) + "|FILE.py:CLASS|FILE.so:NAME]" in r.output
            ), name

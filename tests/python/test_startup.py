"""Start-up cost (issue 18), checked by what gets imported rather than by timing: the
command line lists its commands without importing them, short commands leave the heavy
libraries out, and pool workers start from the evaluator's module, not the command line."""

from __future__ import annotations

import json
import subprocess
import sys

import click
import pytest
from click.testing import CliRunner
from quadbench_cli.main import COMMANDS, cli, load_command

HEAVY = ("scipy", "matplotlib", "pymoo", "distributed", "dask", "cma")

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
    out = subprocess.run(
        [sys.executable, "-c", PROBE.format(args=args)],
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

"""The one check of a controller's name, and the one name its files carry."""

from __future__ import annotations

import pytest

import pyquad
from pyquad.names import check_controller, check_controllers, controller_label


@pytest.mark.parametrize("ctrl", pyquad.CONTROLLERS)
def test_built_in_controllers_pass_and_label_as_themselves(ctrl):
    assert check_controller(ctrl) == ctrl
    assert controller_label(ctrl) == ctrl


@pytest.mark.parametrize("bad", ["no-such-law", "BSC", "", None, 3])
def test_unknown_controllers_are_named_with_the_allowed_ones(bad):
    with pytest.raises(ValueError, match=f"controller: unknown name {bad!r}; allowed: pid, bsc"):
        check_controller(bad)
    with pytest.raises(ValueError, match="controller: unknown name"):
        controller_label(bad)


def test_several_controllers():
    assert check_controllers(["smc", "pid"]) == ("smc", "pid")
    with pytest.raises(ValueError, match=r"unknown name\(s\) 'a', 'b'; allowed: pid"):
        check_controllers(["a", "bsc", "b"])
    with pytest.raises(ValueError, match="at least one"):
        check_controllers([])


def test_the_cli_controller_type_goes_through_the_same_check(monkeypatch):
    import click
    from quadbench_cli import options

    assert options.CTRL.convert("BSC", None, None) == "bsc"  # case folded where allowed
    strict = options.ControllerType()
    assert strict.convert("ismc", None, None) == "ismc"
    with pytest.raises(click.BadParameter, match="controller: unknown name 'BSC'"):
        strict.convert("BSC", None, None)
    # Whatever check_controller accepts, the CLI accepts: the one place to extend.
    monkeypatch.setattr(options, "check_controller", lambda c: f"checked {c}")
    assert strict.convert("my_law.py:Law", None, None) == "checked my_law.py:Law"


def test_python_laws_pass_as_keys_and_label_by_their_name():
    from pathlib import Path

    example = Path(__file__).parents[2] / "examples" / "pd.py"
    key = check_controller(f"{example}:PD")
    assert key == f"{example.resolve()}:PD"
    assert controller_label(key) == "pd"
    cls = pyquad.resolve_controller(key)
    assert check_controller(cls) == key  # a class checks to the same key
    from pyquad.names import beyond_paper

    assert beyond_paper(key) and beyond_paper("geo") and not beyond_paper("bsc")
    with pytest.raises(ValueError, match="no such file"):
        check_controller("missing_law.py:Law")

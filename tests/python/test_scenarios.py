"""Scenario files: the shipped ones load, and every class of bad input is refused
before anything runs, with the file, the key, the value and the rule named."""

from __future__ import annotations

import tomllib

import pytest

from pyquad.scenario_schema import scenario_document
from pyquad.scenarios import (
    ScenarioError,
    builtin_scenarios,
    load_scenario,
    scenario_text,
    validate_scenario,
)


def test_builtins_are_the_papers_two_with_descriptions():
    names = builtin_scenarios()
    assert {"nominal", "robust"} <= set(names)
    assert all(text for text in names.values())


def test_robust_file_holds_the_papers_numbers():
    data = load_scenario("robust").data
    assert data["plant"]["mass"] == pytest.approx(1.2 * 5.2)
    assert data["model"]["mass"] == 5.2
    (dist,) = data["disturbance"]
    assert (dist["kind"], dist["amplitude"], dist["frequency"]) == ("paper", 2.0, 5.0)
    assert dist["draw"] == "per-axis-step"
    assert data["trajectory"]["kind"] == "spiral"
    assert load_scenario("nominal").data["disturbance"] == []


def test_defaults_fill_an_empty_file(tmp_path):
    path = tmp_path / "empty.toml"
    path.write_text("")
    sc = load_scenario(path)
    assert sc.name == "empty"
    assert sc.data["run"] == {"duration": 20.0, "dt": 0.001, "seed": 0}
    assert sc.data["plant"]["max_rotor_speed"] is None
    assert sc.data["sensors"]["delay"] == 0.0


def test_show_prints_the_file_as_written():
    assert "Eq. 67" in scenario_text("nominal")


def test_a_path_loads_like_a_name(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(scenario_text("robust"))
    assert load_scenario(path).data == load_scenario("robust").data


BAD = [
    ("[run]\nduration = -1", "run.duration"),
    ("[run]\ndt = 0.003", "run.dt"),  # does not divide 20 s
    ("[run]\nseed = true", "run.seed"),
    ("[run]\nseed = -1", "run.seed"),
    ("[plant]\nmass = -5.2", "plant.mass"),
    ('[plant]\nmass = "heavy"', "plant.mass"),
    ("[plant]\nlinear_drag = [1, 2]", "plant.linear_drag"),
    ("[plant]\nmotor_time_constant = 0.0002", "plant.motor_time_constant"),
    ("[plant]\nmass_typo = 1", "plant.mass_typo"),
    ("[sensors]\nposition_noise = -0.1", "sensors.position_noise"),
    ("[sensors]\ndelay = 0.0015", "sensors.delay"),
    ("[sensors]\ndelay = 20.0", "sensors.delay"),
    ("[sensors]\nsample_rate = 300", "sensors.sample_rate"),
    ("[weather]\nrain = 1", "weather"),
    ('[[disturbance]]\nkind = "hail"', "disturbance[0].kind"),
    ('[[disturbance]]\nkind = "force"', "disturbance[0].force"),
    ('[[disturbance]]\nkind = "gust"\nintensity = 1\nlength_scale = 10', "linear_drag"),
    (
        '[trajectory]\nkind = "waypoints"\npoints = [[0, 0, 0, 1, 0], [0, 1, 0, 1, 0]]',
        "points[1].t",
    ),
    ('[trajectory]\nkind = "waypoints"\npoints = [[0, 0, 0, 1]]', "points[0]"),
    (
        '[trajectory]\nkind = "step"\n'
        "steps = [{t = 2.0, position = [0, 0, 1]}, {t = 1.0, position = [0, 0, 2]}]",
        "steps[1].t",
    ),
    ('[readings]\ncorner_unit = "deg"', "readings.corner_unit"),
]


@pytest.mark.parametrize("text,key", BAD, ids=[k for _, k in BAD])
def test_bad_values_are_refused_naming_file_and_key(tmp_path, text, key):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    message = str(err.value)
    assert str(path) in message and key in message


def test_malformed_toml_and_unreadable_files(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("[run\nduration = ")
    with pytest.raises(ScenarioError, match="malformed TOML"):
        load_scenario(path)
    path.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ScenarioError, match="UTF-8"):
        load_scenario(path)
    with pytest.raises(ScenarioError, match="unknown name"):
        load_scenario(tmp_path / "missing.toml")


@pytest.mark.parametrize(
    "csv_text,words",
    [
        ("t,x,y,z\n0,0,0,1\n", "missing column"),
        ("t,x,y,z,psi\n0,0,0,1,0\n1,nan,0,1,0\n", "not finite"),
        ("t,x,y,z,psi\n0,0,0,1,0\n1,a,0,1,0\n", "not a number"),
    ],
)
def test_waypoint_csv_errors_name_the_file_and_line(tmp_path, csv_text, words):
    (tmp_path / "path.csv").write_text(csv_text)
    path = tmp_path / "wp.toml"
    path.write_text('[trajectory]\nkind = "waypoints"\nfile = "path.csv"\n')
    with pytest.raises(ScenarioError, match=words) as err:
        load_scenario(path)
    assert "path.csv" in str(err.value)


def test_waypoint_csv_relative_to_the_scenario_file(tmp_path):
    (tmp_path / "path.csv").write_text("t,x,y,z,psi\n0,0,0,1,0\n2,1,0,1,0.5\n")
    path = tmp_path / "wp.toml"
    path.write_text('[trajectory]\nkind = "waypoints"\nfile = "path.csv"\n')
    traj = load_scenario(path).data["trajectory"]
    assert traj["points"] == [[0.0, 0.0, 0.0, 1.0, 0.0], [2.0, 1.0, 0.0, 1.0, 0.5]]


def test_validate_takes_parsed_documents():
    data = validate_scenario(tomllib.loads("[plant]\nmax_rotor_speed = 1277.0"), "inline")
    assert data["plant"]["max_rotor_speed"] == 1277.0


def test_every_schema_key_is_documented():
    from pathlib import Path

    from pyquad.scenario_schema import DISTURBANCES, SECTIONS, TRAJECTORIES

    doc = (Path(__file__).parents[2] / "docs" / "scenarios.md").read_text()
    for section, keys in SECTIONS.items():
        assert f"### [{section}]" in doc
        for key in keys:
            assert f"| `{key}` |" in doc, f"[{section}] {key} is not in docs/scenarios.md"
    for kinds in (DISTURBANCES, TRAJECTORIES):
        for kind, keys in kinds.items():
            assert f'`kind = "{kind}"`' in doc
            for key in keys:
                assert f"| `{key}` |" in doc, f"{kind}.{key} is not in docs/scenarios.md"


def test_a_circle_given_by_speed_reads_back_and_both_keys_are_refused():
    doc = "[trajectory]\nkind = 'circle'\nradius = 5.0\nspeed = 2.0\n"
    data = validate_scenario(tomllib.loads(doc), "inline")
    assert data["trajectory"]["omega"] == 2.0 / 5.0
    # A study's variant re-checks the checked data, which holds both keys.
    again = validate_scenario(scenario_document(data), "again")
    assert again == data
    for omega in (0.4, 0.5):  # both given, even when they agree: refused
        with pytest.raises(ScenarioError, match="trajectory.omega and trajectory.speed"):
            validate_scenario(tomllib.loads(doc + f"omega = {omega}\n"), "inline")

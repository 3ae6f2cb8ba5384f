"""The params-file loader: shipped configs load, every bad file stops with key and file named."""

import textwrap

import pytest

from dcc_planner_ros.core.settings import (PARAMETERS, Settings, SettingsError, flatten, load_settings,
                                      robot_config_path, settings_from_flat, to_commented_params_yaml)


def write(tmp_path, body: str, name="bad.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(body))
    return path


@pytest.mark.parametrize("robot", ["icub", "talos"])
def test_shipped_configs_are_the_schema_written_out(robot):
    """Each shipped params file is exactly what the schema writes for its values: every parameter
    under its group, with the schema's description and unit above it (a missing, misplaced or
    stale-commented parameter fails)."""
    path = robot_config_path(robot)
    s = load_settings(path)
    assert s.robot.name == robot
    text = path.read_text()
    header = []
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        header.append(line[2:] if line.startswith("# ") else "")
    assert text == to_commented_params_yaml(s, "\n".join(header)), \
        f"config/{robot}.yaml differs from the schema: regenerate it with settings.to_commented_params_yaml"
    assert len(PARAMETERS) == sum(1 for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")
                                  and not line.rstrip().endswith(":"))
    assert len(s.robot.posture) == len(s.robot.joints)


def test_icub_defaults_are_the_published_values(icub_settings):
    c = icub_settings.contact
    assert (c.friction_coefficient, c.dcc_gain, c.dcc_epsilon) == (0.3, 20.0, 0.05)
    assert (c.hyperbolic_scaling, c.hyperbolic_gain, c.classical_epsilon) == (500.0, 250.0, 0.004)
    assert (c.max_force_rate, c.planar_scaling) == (100.0, 10.0)
    assert (icub_settings.horizon.knots, icub_settings.horizon.dt) == (20, 0.1)
    assert len(icub_settings.robot.joints) == 23


def test_defaults_equal_icub_file(icub_settings):
    assert dict(flatten(icub_settings)) == dict(flatten(Settings()))


@pytest.mark.parametrize("body, words", [
    ("""\
     dcc_planner:
       ros__parameters:
         contact:
           frction_coefficient: 0.3
     """, ["contact.frction_coefficient", "unknown"]),
    ("""\
     dcc_planner:
       ros__parameters:
         contact:
           friction_coefficient: high
     """, ["contact.friction_coefficient", "number"]),
    ("""\
     dcc_planner:
       ros__parameters:
         horizon:
           knots: 2.5
     """, ["horizon.knots", "integer"]),
    ("""\
     dcc_planner:
       ros__parameters:
         horizon:
           dt: -0.1
     """, ["horizon.dt", "outside"]),
    ("""\
     dcc_planner:
       ros__parameters:
         contact:
           normal: magic
     """, ["contact.normal", "dcc"]),
    ("""\
     dcc_planner:
       ros__parameters:
         robot:
           posture: [0.0, 0.1]
     """, ["robot.posture", "robot.joints"]),
    ("""\
     dcc_planner:
       ros__parameters:
         robot:
           joints: [a, a]
           posture: [0.0, 0.0]
     """, ["robot.joints", "repeats"]),
    ("""\
     planner:
       ros__parameters: {}
     """, ["planner", "dcc_planner"]),
    ("""\
     dcc_planner:
       parameters: {}
     """, ["ros__parameters"]),
    ("""\
     dcc_planner:
       ros__parameters:
         solver:
           cold_start_relaxations: [3.0, 2.0]
     """, ["solver.cold_start_relaxations", "end with 1"]),
    ("""\
     dcc_planner:
       ros__parameters:
         solver:
           hessian: gauss-newton
           derivatives: casadi
     """, ["solver.hessian", "solver.derivatives"]),
    ("dcc_planner: [unclosed\n", ["YAML"]),
    ("""\
     dcc_planner:
       ros__parameters:
         toy:
           mass: .nan
     """, ["toy.mass", "finite"]),
])
def test_bad_files_name_key_and_file(tmp_path, body, words):
    path = write(tmp_path, body)
    with pytest.raises(SettingsError) as e:
        load_settings(path)
    msg = str(e.value)
    assert str(path) in msg
    for w in words:
        assert w in msg


def test_missing_file_is_named(tmp_path):
    with pytest.raises(SettingsError, match="nothere.yaml"):
        load_settings(tmp_path / "nothere.yaml")


def test_partial_file_keeps_defaults_and_wildcard_node_name(tmp_path):
    path = write(tmp_path, """\
        /**:
          ros__parameters:
            use_sim_time: true
            contact:
              normal: classical
        """, "ok.yaml")
    s = load_settings(path)
    assert s.contact.normal == "classical"
    assert s.contact.dcc_gain == Settings().contact.dcc_gain


def test_ints_are_accepted_for_floats_but_bools_are_not():
    assert settings_from_flat({"contact.dcc_gain": 20}).contact.dcc_gain == 20.0
    with pytest.raises(SettingsError, match="contact.dcc_gain"):
        settings_from_flat({"contact.dcc_gain": True})


def test_unknown_robot_lists_known():
    with pytest.raises(SettingsError, match="icub"):
        robot_config_path("r2d2")


def test_replace_checks_each_changed_value():
    s = Settings().replace(**{"contact.normal": "hyperbolic"})
    assert s.contact.normal == "hyperbolic"
    with pytest.raises(SettingsError, match="contact.normal"):
        Settings().replace(**{"contact.normal": "x"})

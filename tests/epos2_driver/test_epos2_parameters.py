"""The driver node's parameter table: the shipped parameter file, DriverConfig, the loop rule."""

import pytest
from epos2_fixtures import REPO

from epos2_driver.driver import AxisConfig, DriverConfig
from epos2_driver.errors import ConfigError
from epos2_driver.parameters import (
    DRIVER_PARAMETERS,
    MAX_LOOP_PERIOD,
    PARAMETER_DEFAULTS,
    loop_period,
)
from hybrid_description import read_parameters

DRIVER_YAML = REPO / "src" / "epos2_driver" / "config" / "epos2_driver.yaml"


def _in_range(spec, value):
    values = value if isinstance(value, list) else [value]
    if spec.lower is None or spec.upper is None:
        return True
    return all(spec.lower <= v <= spec.upper for v in values)


def _kind_of(value):
    first = value[0] if isinstance(value, list) else value
    kind = {bool: "bool", int: "integer", float: "double", str: "string"}[type(first)]
    return kind + "[]" if isinstance(value, list) else kind


def test_the_parameter_file_holds_every_parameter_of_the_table_with_its_default():
    values = read_parameters(DRIVER_YAML)
    assert set(values) == {p.name for p in DRIVER_PARAMETERS}
    for p in DRIVER_PARAMETERS:
        assert values[p.name] == p.default, p.name
        assert _kind_of(values[p.name]) == p.spec.kind, p.name
        assert _in_range(p.spec, values[p.name]), p.name


def test_every_default_is_in_its_range():
    for p in DRIVER_PARAMETERS:
        assert _kind_of(p.default) == p.spec.kind, p.name
        assert _in_range(p.spec, p.default), p.name
    assert len({p.name for p in DRIVER_PARAMETERS}) == len(DRIVER_PARAMETERS)


def test_loop_period_is_half_the_pvt_period_at_most_5_ms():
    assert MAX_LOOP_PERIOD == 0.005
    assert loop_period(0.01) == 0.005
    assert loop_period(0.004) == 0.002
    assert loop_period(0.255) == 0.005


def test_driver_config_takes_its_defaults_from_the_table(axes, joint_limits):
    config = DriverConfig(
        tuple(
            AxisConfig(a.name, i + 1, a, lim) for i, (a, lim) in enumerate(zip(axes, joint_limits))
        )
    )
    for name in ("heartbeat_period", "heartbeat_timeout", "status_timeout", "pvt_period"):
        assert getattr(config, name) == PARAMETER_DEFAULTS[name]
    assert config.sdo_timeout == PARAMETER_DEFAULTS["sdo_timeout"]
    assert config.loop_period == loop_period(PARAMETER_DEFAULTS["pvt_period"])
    assert (config.ipm.underflow_warning, config.ipm.overflow_warning) == (16, 60)


def test_driver_config_problems_are_config_errors(axes, joint_limits):
    one = (AxisConfig(axes[0].name, 1, axes[0], joint_limits[0]),)
    with pytest.raises(ConfigError, match="heartbeat_timeout") as info:
        DriverConfig(one, heartbeat_period=0.2, heartbeat_timeout=0.2)
    assert info.value.key == "heartbeat_timeout" and isinstance(info.value, ValueError)
    with pytest.raises(ConfigError, match="1..127"):
        AxisConfig(axes[0].name, 128, axes[0], joint_limits[0])
    with pytest.raises(ConfigError, match="distinct"):
        DriverConfig(one + (AxisConfig(axes[1].name, 1, axes[1], joint_limits[1]),))


def test_the_default_home_position_is_the_home_pose_of_the_robot_description():
    from hybrid_kinematics import load_robot

    home = PARAMETER_DEFAULTS["home_position"]
    assert home == pytest.approx(list(load_robot().home_joints), abs=1e-12)
    # none: nothing declares wherever the robot stands to be home unless configured
    assert PARAMETER_DEFAULTS["homing_method"] == [0]
    assert PARAMETER_DEFAULTS["home_on_init"] is False  # homing moves the axes: on request
    assert PARAMETER_DEFAULTS["referenced_externally"] == ""


def test_driver_config_refuses_unknown_externally_referenced_joints(axes, joint_limits):
    one = (AxisConfig(axes[0].name, 1, axes[0], joint_limits[0]),)
    with pytest.raises(ConfigError, match="referenced_externally") as info:
        DriverConfig(one, referenced_externally=("elbow",))
    assert info.value.key == "referenced_externally"
    with pytest.raises(ConfigError, match="homing_timeout"):
        DriverConfig(one, homing_timeout=0.0)


def test_axis_config_checks_its_homing_against_the_joint(axes, joint_limits):
    from epos2_driver.referencing import JointHoming

    cfg = AxisConfig(axes[0].name, 1, axes[0], joint_limits[0], JointHoming(-4, 0.3))
    assert cfg.homing_setup is not None and cfg.homing_setup.home_position == axes[
        0
    ].position_to_counts(0.3)
    with pytest.raises(ConfigError, match="home_position of leg_a"):
        AxisConfig(axes[0].name, 1, axes[0], joint_limits[0], JointHoming(35, 0.1))


def test_readme_node_table_names_every_driver_parameter():
    readme = (REPO / "README.md").read_text()
    row = next(line for line in readme.splitlines() if line.startswith("| `epos2_driver` ("))
    assert [p.name for p in DRIVER_PARAMETERS if f"`{p.name}`" not in row] == []

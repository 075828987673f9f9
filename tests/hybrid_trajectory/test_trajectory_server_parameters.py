"""The trajectory_server's parameter table: the shipped parameter file and the cross-key checks."""

import pytest
from package_deps import REPO

from hybrid_description import ParameterError, read_parameters
from hybrid_trajectory import JOINT_TIME_LAWS, LINEAR_TIME_LAWS
from hybrid_trajectory.server_goals import Tolerances
from hybrid_trajectory.server_parameters import (
    PARAMETER_DEFAULTS,
    SERVER_PARAMETERS,
    ServerConfig,
    whole_milliseconds,
)

SERVER_YAML = REPO / "src" / "hybrid_trajectory" / "config" / "trajectory_server.yaml"


def _kind_of(value):
    return {bool: "bool", int: "integer", float: "double", str: "string"}[type(value)]


def _in_range(spec, value):
    if spec.lower is None or spec.upper is None:
        return True
    return spec.lower <= value <= spec.upper


def test_the_parameter_file_holds_every_parameter_of_the_table_with_its_default():
    values = read_parameters(SERVER_YAML)
    assert set(values) == {p.name for p in SERVER_PARAMETERS}
    for p in SERVER_PARAMETERS:
        assert values[p.name] == p.default, p.name
        assert _kind_of(values[p.name]) == p.spec.kind, p.name
        assert _in_range(p.spec, values[p.name]), p.name


def test_the_file_is_keyed_for_every_node_name_and_namespace():
    assert SERVER_YAML.read_text().count("\n/**:\n") == 1


def test_every_default_is_in_its_range_and_described():
    assert len({p.name for p in SERVER_PARAMETERS}) == len(SERVER_PARAMETERS)
    for p in SERVER_PARAMETERS:
        assert _kind_of(p.default) == p.spec.kind, p.name
        assert _in_range(p.spec, p.default), p.name
        assert p.spec.description.strip(), p.name
        if p.spec.kind == "double":
            assert p.spec.lower is not None and p.spec.upper is not None, p.name


def test_the_defaults_the_issue_names():
    assert PARAMETER_DEFAULTS["start_delay"] == 1.0
    assert PARAMETER_DEFAULTS["refusal_retries"] == 2
    assert PARAMETER_DEFAULTS["default_period"] == 0.01
    assert PARAMETER_DEFAULTS["trajectory_topic"] == "epos2_driver/joint_trajectory"
    assert PARAMETER_DEFAULTS["motion_status_topic"] == "epos2_driver/motion_status"
    assert PARAMETER_DEFAULTS["halt_service"] == "epos2_driver/halt"
    assert PARAMETER_DEFAULTS["driver_state_service"] == "epos2_driver/get_state"
    spec = {p.name: p.spec for p in SERVER_PARAMETERS}
    assert spec["start_delay"].lower >= 0.3  # the driver's set-up allowance (driver.md 8.1)


def test_server_config_takes_the_table_defaults():
    config = ServerConfig.from_values({}, LINEAR_TIME_LAWS, JOINT_TIME_LAWS)
    for p in SERVER_PARAMETERS:
        assert getattr(config, p.name) == p.default, p.name
    assert config == ServerConfig()


def test_server_config_refuses_what_one_range_cannot_say():
    with pytest.raises(ParameterError) as info:
        ServerConfig.from_values(
            {
                "default_period": 0.0105,
                "default_linear_time_law": "ruckig",
                "default_joint_time_law": "toppra",
                "trajectory_topic": " ",
                "no_such_key": 1,
            },
            LINEAR_TIME_LAWS,
            JOINT_TIME_LAWS,
            "of node /x",
        )
    text = str(info.value)
    assert "of node /x" in text
    for key in (
        "default_period",
        "default_linear_time_law",
        "default_joint_time_law",
        "trajectory_topic",
        "no_such_key",
    ):
        assert key in text
    assert len(info.value.problems) == 5


def test_integer_values_of_double_parameters_become_floats():
    config = ServerConfig.from_values({"start_delay": 1}, LINEAR_TIME_LAWS, JOINT_TIME_LAWS)
    assert isinstance(config.start_delay, float) and config.start_delay == 1.0


@pytest.mark.parametrize(
    "seconds, ms",
    [(0.001, 1), (0.01, 10), (0.255, 255), (0.0105, None), (float("nan"), None), (1.0, 1000)],
)
def test_whole_milliseconds(seconds, ms):
    assert whole_milliseconds(seconds) == ms


def test_tolerances_per_joint_kind():
    config = ServerConfig(goal_joint_tolerance_linear=1e-4, goal_joint_tolerance_angular=2e-3)
    tol = Tolerances.from_config(config, [True, True, True, False, False, False, False])
    assert tol.joints.tolist() == [1e-4] * 3 + [2e-3] * 4
    assert tol.position == config.goal_position_tolerance
    assert tol.orientation == config.goal_orientation_tolerance

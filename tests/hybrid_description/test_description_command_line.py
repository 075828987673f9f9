"""The -p assignments of a ROS command line, their rcl types, the one-line refusals, and the
warnings about names no declared parameter has."""

import pytest

from hybrid_description import (
    PARAMETER_SPECS,
    DescriptionError,
    ParameterError,
    ParameterSpec,
    check_value,
)
from hybrid_description.command_line import (
    FileValue,
    ParameterAssignment,
    parameter_assignments,
    undeclared_names,
    value_kind,
    wrong_type_assignments,
)
from hybrid_description.parameters import SPEC_BY_NAME

FQN = "/ik_server"


def test_assignments_only_inside_ros_args_sections():
    argv = [
        "ik_server",
        "-p",
        "user:=1",  # a user argument, not ROS's
        "--ros-args",
        "--params-file",
        "robot.yaml",
        "-p",
        "geometry.d_b:=abc",
        "--param",
        "ik_server:geometry.h_z:=0.1",
        "-r",
        "__ns:=/robot1",
        "--",
        "-p",
        "other:=2",
        "--ros-args",
        "-p",
        "service_qos_depth:=64",
        "-p",
        "malformed",
    ]
    assert parameter_assignments(argv) == [
        ParameterAssignment(None, "geometry.d_b", "abc"),
        ParameterAssignment("ik_server", "geometry.h_z", "0.1"),
        ParameterAssignment(None, "service_qos_depth", "64"),
    ]


@pytest.mark.parametrize(
    "text, kind",
    [
        ("abc", "string"),
        ("'0.18'", "string"),
        ('"1"', "string"),
        ("0.18", "double"),
        ("1e-1", "double"),
        (".inf", "double"),
        ("-.INF", "double"),
        ("nan", "double"),
        ("1", "integer"),
        ("-7", "integer"),
        ("0x10", "integer"),
        ("010", "integer"),  # strtol base 0: octal
        ("1_000", "string"),
        ("true", "bool"),
        ("Off", "bool"),
        ("[1.0, 2.0]", "double[]"),
        ("[1, 2]", "integer[]"),
        ("[a, b]", "string[]"),
        ("[1, 2.0]", None),  # mixed: rcl refuses it itself
        ("[]", None),
        ("{a: 1}", None),
    ],
)
def test_value_kind_follows_rcl(text, kind):
    assert value_kind(text) == kind


def test_wrong_type_assignments_name_the_key_and_both_types():
    argv = [
        "x",
        "--ros-args",
        "-p",
        "geometry.d_b:=abc",
        "-p",
        "geometry.h_z:=1",
        "-p",
        "limits.velocity:=[1, 2, 3, 4, 5, 6, 7]",
        "-p",
        "robot_name:=robot1",
        "-p",
        "geometry.d_a:=-0.05",
        "-p",
        "not_a_description_key:=abc",
        "-p",
        "other_node:geometry.p_a:=abc",  # another node's
        "-p",
        "ik_server:geometry.p_c:=abc",  # this node's (no namespace)
    ]
    problems = wrong_type_assignments(argv, PARAMETER_SPECS, FQN)
    assert problems == [
        "geometry.d_b: -p value 'abc' is a string, expected a double",
        "geometry.h_z: -p value '1' is an integer, expected a double "
        "(write it with a decimal point, e.g. 1.0)",
        "limits.velocity: -p value '[1, 2, 3, 4, 5, 6, 7]' is an integer array, expected a "
        "double array (write it with a decimal point, e.g. 1.0)",
        "geometry.p_c: -p value 'abc' is a string, expected a double",
    ]
    # Under a namespace rcl applies no node-targeted -p (the node part is /<name>).
    assert len(wrong_type_assignments(argv, PARAMETER_SPECS, "/robot1/ik_server")) == 3


def test_check_value_names_key_value_and_bound():
    assert check_value(SPEC_BY_NAME["geometry.d_b"], 5.0) == [
        "geometry.d_b = 5.0 is above its maximum 1.0"
    ]
    assert check_value(SPEC_BY_NAME["geometry.d_b"], 0.18) == []
    assert check_value(SPEC_BY_NAME["limits.velocity"], [1.0]) == [
        "limits.velocity has 1 values, expected 7"
    ]
    depth = ParameterSpec("service_qos_depth", "integer", "depth", 1, 100)
    assert check_value(depth, 0) == ["service_qos_depth = 0 is below its minimum 1"]


def test_errors_summarise_on_one_line():
    err = DescriptionError(["a = 1 is bad", "b is missing"], "of node /robot1/ik_server")
    assert isinstance(err, ParameterError) and isinstance(err, ValueError)
    assert err.summary == (
        "invalid robot description of node /robot1/ik_server: a = 1 is bad; b is missing"
    )
    assert "\n" not in err.summary
    assert ParameterError(["x = 0 is below its minimum 1"], "of node /n").summary == (
        "invalid parameters of node /n: x = 0 is below its minimum 1"
    )


def test_a_second_params_file_of_another_type_is_found_for_the_nodes_it_names(tmp_path):
    # rcl keeps the first file's double and drops the second file's string without a word;
    # the node must refuse it, naming the key, the value and the file.
    first, second = tmp_path / "robot.yaml", tmp_path / "overrides.yaml"
    first.write_text("/**:\n  ros__parameters:\n    geometry:\n      d_b: 0.5\n")
    second.write_text(
        "/**:\n"
        "  ros__parameters:\n"
        "    geometry:\n"
        "      d_b: abc\n"  # of another type
        "      d_a: -0.05\n"  # fine
        "    robot_name: '7'\n"  # quoted: a string, as declared
        "/robot1/ik_server:\n"
        "  ros__parameters:\n"
        "    limits:\n"
        "      velocity: [1, 2, 3, 4, 5, 6, 7]\n"
        "robot2:\n"  # the nested namespace form
        "  ik_server:\n"
        "    ros__parameters:\n"
        "      geometry:\n"
        "        h_z: 1\n"
    )
    argv = ["x", "--ros-args", "--params-file", str(first), "--params-file", str(second)]
    assert wrong_type_assignments(argv, PARAMETER_SPECS, FQN) == [
        f"geometry.d_b = 'abc' is a string, expected a double (in {second})"
    ]
    robot1 = wrong_type_assignments(argv, PARAMETER_SPECS, "/robot1/ik_server")
    assert robot1[1:] == [
        "limits.velocity = [1, 2, 3, 4, 5, 6, 7] is an integer array, expected a double array "
        f"(write it with a decimal point, e.g. 1.0) (in {second})"
    ]
    robot2 = wrong_type_assignments(argv, PARAMETER_SPECS, "/robot2/ik_server")
    assert robot2[1:] == [
        "geometry.h_z = 1 is an integer, expected a double (write it with a decimal point, "
        f"e.g. 1.0) (in {second})"
    ]
    # outside --ros-args, a --params-file is the program's own argument, not rcl's
    assert wrong_type_assignments(["x", "--params-file", str(second)], PARAMETER_SPECS, FQN) == []


@pytest.mark.parametrize(
    "key, node, matches",
    [
        ("/**", "/ik_server", True),
        ("/**", "/robot1/ik_server", True),
        ("/ik_server", "/robot1/ik_server", False),
        ("/**/ik_server", "/robot1/ik_server", True),
        ("/robot1/*", "/robot1/ik_server", True),
        ("/robot1/*", "/robot2/ik_server", False),
        ("/ik_*", "/ik_server", True),
    ],
)
def test_a_files_node_key_matches_as_rcl_matches_it(key, node, matches):
    assert FileValue("f.yaml", key, "x", "double", "1.0").applies_to(node) is matches


DECLARED = ["autostart", "heartbeat_timeout", "joint_state_rate", "use_sim_time", "settle_timeout"]


def test_a_misspelled_p_name_is_named_with_the_closest_declared_one():
    argv = ["x", "--ros-args", "-p", "autostrat:=true", "-p", "zzz:=1", "-p", "autostart:=true"]
    assert undeclared_names(argv, DECLARED, "/epos2_driver") == [
        "-p autostrat:=true ignored: /epos2_driver has no parameter 'autostrat'; "
        "did you mean 'autostart'?",
        "-p zzz:=1 ignored: /epos2_driver has no parameter 'zzz'",
    ]
    # for another node of the process (rcl ignores it for this one), or outside --ros-args
    argv = ["x", "-p", "autostrat:=1", "--ros-args", "-p", "ik_server:autostrat:=1"]
    assert undeclared_names(argv, DECLARED, "/epos2_driver") == []


def test_a_files_names_under_the_nodes_key_are_checked_under_a_wildcard_only_the_close(
    tmp_path,
):
    own = tmp_path / "own.yaml"
    own.write_text(
        "/epos2_driver:\n  ros__parameters:\n    heartbeat_timout: 1.0\n    other: 2\n"
        "ik_server:\n  ros__parameters:\n    heartbeat_timout: 1.0\n"
    )
    shared = tmp_path / "shared.yaml"
    shared.write_text(
        "/**:\n  ros__parameters:\n    joint_state_rat: 50.0\n    service_qos_depth: 10\n"
        "    autostart: true\n    status_timeout: 0.5\n"
    )
    argv = ["x", "--ros-args", "--params-file", str(own), "--params-file", str(shared)]
    assert undeclared_names(argv, DECLARED, "/epos2_driver") == [
        f"heartbeat_timout in {own} ignored: /epos2_driver has no parameter "
        "'heartbeat_timout'; did you mean 'heartbeat_timeout'?",
        f"other in {own} ignored: /epos2_driver has no parameter 'other'",
        # service_qos_depth (far from every name of this node) and status_timeout (0.79 to
        # settle_timeout) under /**: another node's
        f"joint_state_rat in {shared} ignored: /epos2_driver has no parameter "
        "'joint_state_rat'; did you mean 'joint_state_rate'?",
    ]

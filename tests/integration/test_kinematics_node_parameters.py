"""The kinematics nodes as a user starts them: parameters, exit codes, namespaces, debug log.

Every case starts the installed executable and talks to it through DDS, the way the commands
in docs/kinematics.md do.
"""

import subprocess

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from rcl_interfaces.srv import GetParameters  # noqa: E402
from ros_helpers import NodeProcess, call, executable, share  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from hybrid_description import (  # noqa: E402
    default_description_path,
    description_from_parameters,
    read_parameters,
)
from hybrid_interfaces.srv import ComputeFK, ComputeIK  # noqa: E402
from hybrid_kinematics import JOINT_NAMES, HybridRobot, load_robot  # noqa: E402
from hybrid_kinematics.rotations import matrix_to_quaternion  # noqa: E402

ROBOT_YAML = str(share("hybrid_description") / "config" / "robot.yaml")
EXECUTABLES = ("ik_server", "urdf_joint_state_publisher")
DEFAULT = load_robot()
E_X_S = "geometry.e_x_s:=0.30"


def robot_with(**overrides):
    """The library's robot for the shipped description with some keys changed."""
    params = read_parameters(default_description_path())
    params.update(overrides)
    return HybridRobot(description_from_parameters(params))


def start(tmp_path, *args):
    return NodeProcess("hybrid_kinematics", "ik_server", ["--ros-args", *args], log_dir=tmp_path)


def fk_request(q):
    req = ComputeFK.Request()
    req.joint_state = JointState(name=list(JOINT_NAMES), position=[float(v) for v in q])
    return req


def tool_position(res):
    p = res.tool_pose.pose.position
    return np.array([p.x, p.y, p.z])


@pytest.fixture(scope="module")
def client_node():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("kinematics_parameters_test", context=ctx)
    yield node
    node.destroy_node()
    rclpy.shutdown(context=ctx)


# ---------------------------------------------------------------- refused parameters: exit 2
REFUSALS = [
    pytest.param(
        ["-p", "geometry.d_b:=5.0"],
        "geometry.d_b = 5.0 is above its maximum 1.0",
        id="out_of_range",
    ),
    pytest.param(
        ["--params-file", ROBOT_YAML, "-p", "geometry.d_b:=5.0"],
        "geometry.d_b = 5.0 is above its maximum 1.0",
        id="out_of_range_after_file",
    ),
    pytest.param(
        ["-p", "geometry.d_b:=abc"],
        "geometry.d_b: -p value 'abc' is a string, expected a double",
        id="wrong_type",
    ),
    pytest.param(
        # rcl would keep the file's double and drop the string silently.
        ["--params-file", ROBOT_YAML, "-p", "geometry.d_b:=abc"],
        "geometry.d_b: -p value 'abc' is a string, expected a double",
        id="wrong_type_after_file",
    ),
    pytest.param(
        ["--params-file", ROBOT_YAML, "-p", "geometry.h_z:=1"],
        "geometry.h_z: -p value '1' is an integer, expected a double (write it with a "
        "decimal point, e.g. 1.0)",
        id="integer_for_double",
    ),
    pytest.param(
        ["--params-file", ROBOT_YAML, "-p", "limits.velocity:=[1.0, 2.0]"],
        "limits.velocity has 2 values, expected 7",
        id="array_length",
    ),
]


@pytest.mark.parametrize("exe", EXECUTABLES)
@pytest.mark.parametrize("args, problem", REFUSALS)
def test_refused_parameter_ends_with_exit_code_2_and_one_line_naming_it(exe, args, problem):
    done = subprocess.run(
        [str(executable("hybrid_kinematics", exe)), "--ros-args", *args],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2, done.stderr
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith(f"{exe}: error: "), lines[0]
    assert problem in lines[0]
    assert "Traceback" not in done.stdout + done.stderr


def test_a_params_file_with_wrong_types_is_refused_naming_each_key(tmp_path):
    text = (share("hybrid_description") / "config" / "robot.yaml").read_text()
    text = text.replace("h_x: 0.0 ", "h_x: 0 ").replace(
        "robot_name: exechon_hybrid", "robot_name: 7"
    )
    path = tmp_path / "robot_types.yaml"
    path.write_text(text)
    done = subprocess.run(
        [str(executable("hybrid_kinematics", "ik_server")), "--ros-args", "--params-file", path],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2
    assert done.stderr.strip() == (
        "ik_server: error: invalid robot description of node /ik_server: "
        f"robot_name = 7 is an integer, expected a string (in {path}); "
        "geometry.h_x = 0 is an integer, expected a double (write it with a decimal point, "
        f"e.g. 1.0) (in {path})"
    )


@pytest.mark.parametrize("exe", EXECUTABLES)
def test_a_command_line_rcl_cannot_parse_ends_with_exit_code_2(exe):
    done = subprocess.run(
        [str(executable("hybrid_kinematics", exe)), "--ros-args", "-p", "/robot1/x:y:=0.2"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2, done.stderr
    ours = [line for line in done.stderr.splitlines() if line.startswith(f"{exe}: error: ")]
    assert len(ours) == 1, done.stderr  # rcl logs its own [ERROR] line before it
    assert "Couldn't parse parameter override rule: '-p /robot1/x:y:=0.2'" in ours[0]
    assert ", at /" not in ours[0] and "Traceback" not in done.stderr


def test_refused_own_parameter_and_several_keys_at_once():
    done = subprocess.run(
        [
            str(executable("hybrid_kinematics", "ik_server")),
            "--ros-args",
            "-p",
            "service_qos_depth:=0",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2
    assert done.stderr.strip() == (
        "ik_server: error: invalid parameters of node /ik_server: "
        "service_qos_depth = 0 is below its minimum 1"
    )
    done = subprocess.run(
        [
            str(executable("hybrid_kinematics", "ik_server")),
            "--ros-args",
            "-r",
            "__ns:=/robot1",
            "--params-file",
            ROBOT_YAML,
            "-p",
            "geometry.d_b:=abc",
            "-p",
            "geometry.h_a:=0.1",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2
    assert done.stderr.strip() == (
        "ik_server: error: invalid robot description of node /robot1/ik_server: "
        "geometry.d_b: -p value 'abc' is a string, expected a double; "
        "geometry.h_a = 0.1 is above its maximum 0.0"
    )


# ---------------------------------------------------------------- namespaces and -p over file
@pytest.fixture(scope="module")
def namespaced(tmp_path_factory):
    """ik_server processes by full node name, each started with other command-line values."""
    log_dir = tmp_path_factory.mktemp("ik_ns")
    file = ["--params-file", ROBOT_YAML]
    servers = {
        # The documented way: -p after --params-file (rcl: the rightmost assignment wins).
        "/robot1/ik_server": start(log_dir, "-r", "__ns:=/robot1", *file, "-p", E_X_S),
        "/robot2/ik_server": start(
            log_dir, "-r", "__ns:=/robot2", *file, "-p", "geometry.h_z:=0.12"
        ),
        # -p before --params-file: the file's value wins.
        "/robot3/ik_server": start(log_dir, "-r", "__ns:=/robot3", "-p", E_X_S, *file),
        # Node-targeted -p: not applied under a namespace (rcl reads ik_server: as /ik_server) ...
        "/robot4/ik_server": start(
            log_dir, "-r", "__ns:=/robot4", *file, "-p", f"ik_server:{E_X_S}"
        ),
        # ... and, without namespace, beaten by a later file all the same.
        "/ik_server_targeted": start(
            log_dir, "-r", "__node:=ik_server_targeted", "-p", f"ik_server_targeted:{E_X_S}", *file
        ),
    }
    yield servers
    for server in servers.values():
        server.stop()


def test_two_namespaces_answer_with_their_own_parameters(client_node, namespaced):
    node = client_node
    expected = {
        "/robot1/ik_server": robot_with(**{"geometry.e_x_s": 0.30}),
        "/robot2/ik_server": robot_with(**{"geometry.h_z": 0.12}),
        "/robot3/ik_server": DEFAULT,
    }
    answers = {}
    for name, robot in expected.items():
        fk = node.create_client(ComputeFK, f"{name}/compute_fk")
        ik = node.create_client(ComputeIK, f"{name}/compute_ik")
        assert fk.wait_for_service(timeout_sec=30.0), namespaced[name].output()
        assert ik.wait_for_service(timeout_sec=10.0), namespaced[name].output()
        # the first call after wait_for_service may be lost to discovery: resend it
        res = call(node, fk, fk_request(DEFAULT.home_joints), attempts=3)
        assert res.error_code == ComputeFK.Response.SUCCESS, res.message
        T = robot.forward(DEFAULT.home_joints)
        assert np.allclose(tool_position(res), T[:3, 3], atol=1e-9), name
        answers[name] = tool_position(res)
        # IK of that robot's pose gives back the home joints.
        req = ComputeIK.Request()
        req.pose_stamped.header.frame_id = "base_link"
        p = req.pose_stamped.pose
        p.position.x, p.position.y, p.position.z = (float(v) for v in T[:3, 3])
        o = p.orientation
        o.x, o.y, o.z, o.w = matrix_to_quaternion(T[:3, :3])
        out = call(node, ik, req, attempts=3)
        assert out.error_code == ComputeIK.Response.SUCCESS, out.message
        assert np.allclose(out.solution.position, DEFAULT.home_joints, atol=1e-9), name
        node.destroy_client(fk)
        node.destroy_client(ik)
    assert not np.allclose(answers["/robot1/ik_server"], answers["/robot2/ik_server"], atol=1e-3)
    services = {name for name, _ in node.get_service_names_and_types()}
    assert {"/robot1/ik_server/compute_ik", "/robot2/ik_server/compute_fk"} <= services
    assert "/ik_server/compute_ik" not in services and "/ik_server/compute_fk" not in services


def test_command_line_value_is_the_parameter_value(client_node, namespaced):
    node = client_node
    values = {}
    for name in namespaced:
        client = node.create_client(GetParameters, f"{name}/get_parameters")
        assert client.wait_for_service(timeout_sec=30.0), namespaced[name].output()
        res = call(
            node,
            client,
            GetParameters.Request(names=["geometry.e_x_s", "geometry.h_z"]),
            attempts=3,
        )
        values[name] = [v.double_value for v in res.values]
        node.destroy_client(client)
    assert values == {
        "/robot1/ik_server": [0.30, 0.09],
        "/robot2/ik_server": [0.3253, 0.12],
        "/robot3/ik_server": [0.3253, 0.09],
        "/robot4/ik_server": [0.3253, 0.09],
        "/ik_server_targeted": [0.3253, 0.09],
    }


# ---------------------------------------------------------------- logging
def test_debug_level_logs_each_request_outcome_and_time(client_node, namespaced, tmp_path):
    node = client_node
    server = start(tmp_path, "-r", "__node:=ik_server_debug", "--log-level", "debug")
    try:
        fk = node.create_client(ComputeFK, "/ik_server_debug/compute_fk")
        assert fk.wait_for_service(timeout_sec=30.0), server.output()
        assert call(node, fk, fk_request(DEFAULT.home_joints)).error_code == 1
        bad = DEFAULT.home_joints.copy()
        bad[0] = -0.3
        assert call(node, fk, fk_request(bad)).error_code == ComputeFK.Response.INVALID_ROBOT_STATE
        out = server.output()
        assert "[ik_server_debug]: compute_fk: SUCCESS in " in out
        assert "[ik_server_debug]: compute_fk: INVALID_ROBOT_STATE in " in out
        assert "leg_a = -0.3 m" in out
        node.destroy_client(fk)
    finally:
        server.stop()
    # At the default level (info) the requests are not logged.
    fk = node.create_client(ComputeFK, "/robot1/ik_server/compute_fk")
    assert fk.wait_for_service(timeout_sec=30.0)
    assert call(node, fk, fk_request(DEFAULT.home_joints)).error_code == 1
    robot1 = namespaced["/robot1/ik_server"].output()
    assert "compute_fk:" not in robot1
    assert "[robot1.ik_server]: serving /robot1/ik_server/compute_ik" in robot1

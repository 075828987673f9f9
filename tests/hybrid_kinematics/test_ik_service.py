"""The ik_server node, started as its own process and called from an rclpy client in this one."""

import math

import numpy as np
import pytest
import yaml

rclpy = pytest.importorskip("rclpy")

from geometry_msgs.msg import PoseStamped  # noqa: E402
from rcl_interfaces.srv import DescribeParameters  # noqa: E402
from ros_helpers import NodeProcess, call, share  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from hybrid_interfaces.srv import ComputeFK, ComputeIK  # noqa: E402
from hybrid_kinematics import JOINT_NAMES, load_robot  # noqa: E402
from hybrid_kinematics.rotations import matrix_to_quaternion, quaternion_to_matrix  # noqa: E402

ROBOT = load_robot()


@pytest.fixture(scope="module")
def ros(tmp_path_factory):
    rclpy.init()
    node = rclpy.create_node("ik_service_test_client")
    server = NodeProcess(
        "hybrid_kinematics",
        "ik_server",
        [
            "--ros-args",
            "--params-file",
            str(share("hybrid_description") / "config" / "robot.yaml"),
        ],
        log_dir=tmp_path_factory.mktemp("ik_server"),
    )
    ik = node.create_client(ComputeIK, "/ik_server/compute_ik")
    fk = node.create_client(ComputeFK, "/ik_server/compute_fk")
    if not (ik.wait_for_service(timeout_sec=30.0) and fk.wait_for_service(timeout_sec=10.0)):
        out = server.output()
        server.stop()
        pytest.fail("ik_server services did not appear:\n" + out)
    yield node, ik, fk, server
    server.stop()
    node.destroy_node()
    rclpy.shutdown()


def pose_request(T, tool_roll=0.0, frame="base_link"):
    req = ComputeIK.Request()
    req.pose_stamped = PoseStamped()
    req.pose_stamped.header.frame_id = frame
    p = req.pose_stamped.pose
    p.position.x, p.position.y, p.position.z = (float(v) for v in T[:3, 3])
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = matrix_to_quaternion(
        T[:3, :3]
    )
    req.tool_roll = tool_roll
    return req


def joint_state(names, positions):
    js = JointState()
    js.name = list(names)
    js.position = [float(v) for v in positions]
    return js


def test_ik_home(ros):
    node, ik, _, server = ros
    res = call(node, ik, pose_request(ROBOT.forward(ROBOT.home_joints)))
    assert res.error_code == ComputeIK.Response.SUCCESS, res.message
    assert list(res.solution.name) == list(JOINT_NAMES)
    assert np.allclose(res.solution.position, ROBOT.home_joints, atol=1e-9)
    assert np.allclose(res.platform, [math.pi / 2, 0.0, 0.30], atol=1e-9)
    assert 0.0 < res.inverse_condition <= 1.0


def _pose_needing_leg_a(leg_a):
    """tool0 at the home orientation, moved along y until the mechanism's leg_a is ``leg_a``."""
    home = ROBOT.forward(ROBOT.home_joints)
    mech = ROBOT.with_limits(drive_counts=False)
    lo, hi = 0.0, 0.2
    for _ in range(60):
        T = home.copy()
        T[1, 3] += 0.5 * (lo + hi)
        lo, hi = (
            (0.5 * (lo + hi), hi) if mech.inverse(T).joints[0] < leg_a else (lo, 0.5 * (lo + hi))
        )
    return T


def test_ik_refuses_a_pose_beyond_the_drive_counts(ros):
    """leg_a = 0.343 m is inside the 0.390 m joint limit but beyond its drive's -350000 qc."""
    node, ik, _, server = ros
    res = call(node, ik, pose_request(_pose_needing_leg_a(0.343)))
    assert res.error_code == ComputeIK.Response.NO_IK_SOLUTION, res.message
    assert res.message == (
        "pose outside the robot's limits: "
        "leg_a = 0.343 m above its upper limit 0.339222 m (drive counts: -350000 qc)"
    )
    assert server.alive()


def test_ik_then_fk_round_trip(ros):
    node, ik, fk, _ = ros
    q = np.array([*ROBOT.exechon.leg_lengths(1.8, -0.2, 0.32), 0.4, -0.7, 0.3, 0.5])
    T = ROBOT.forward(q)
    req = pose_request(T, tool_roll=0.5)
    req.seed = joint_state(JOINT_NAMES, q)
    res = call(node, ik, req)
    assert res.error_code == 1, res.message
    assert np.allclose(res.solution.position, q, atol=1e-9)
    fk_req = ComputeFK.Request()
    fk_req.joint_state = joint_state(reversed(JOINT_NAMES), list(reversed(res.solution.position)))
    out = call(node, fk, fk_req)
    assert out.error_code == ComputeFK.Response.SUCCESS, out.message
    assert out.tool_pose.header.frame_id == "base_link"
    pos = out.tool_pose.pose.position
    o = out.tool_pose.pose.orientation
    assert np.allclose([pos.x, pos.y, pos.z], T[:3, 3], atol=1e-9)
    assert np.allclose(quaternion_to_matrix(o.x, o.y, o.z, o.w), T[:3, :3], atol=1e-9)
    assert np.allclose(out.platform, [1.8, -0.2, 0.32], atol=1e-9)
    pp = out.platform_pose.pose.position
    assert np.allclose(
        [pp.x, pp.y, pp.z], ROBOT.exechon.platform_origin(1.8, -0.2, 0.32), atol=1e-9
    )


def test_ik_choose_tool_roll(ros):
    node, ik, _, _ = ros
    T = ROBOT.forward(ROBOT.home_joints)
    req = pose_request(T, tool_roll=float("nan"))  # ignored when choose_tool_roll is set
    req.choose_tool_roll = True
    res = call(node, ik, req)
    assert res.error_code == 1, res.message
    assert np.abs(ROBOT.forward(np.array(res.solution.position)) - T).max() < 1e-9


def _bad_ik_requests():
    T = ROBOT.forward(ROBOT.home_joints)
    cases = []

    def case(name, code, match, mutate):
        req = pose_request(T)
        mutate(req)
        cases.append(pytest.param(req, code, match, id=name))

    R = ComputeIK.Response
    case(
        "nan_position",
        R.INVALID_GOAL_CONSTRAINTS,
        "non-finite",
        lambda r: setattr(r.pose_stamped.pose.position, "x", math.nan),
    )
    case(
        "inf_orientation",
        R.INVALID_GOAL_CONSTRAINTS,
        "non-finite",
        lambda r: setattr(r.pose_stamped.pose.orientation, "w", math.inf),
    )
    case(
        "nan_tool_roll",
        R.INVALID_GOAL_CONSTRAINTS,
        "tool_roll",
        lambda r: setattr(r, "tool_roll", math.nan),
    )

    def zero_quat(r):
        o = r.pose_stamped.pose.orientation
        o.x = o.y = o.z = o.w = 0.0

    case("zero_quaternion", R.INVALID_GOAL_CONSTRAINTS, "zero quaternion", zero_quat)
    case(
        "non_unit_quaternion",
        R.INVALID_GOAL_CONSTRAINTS,
        "not a unit quaternion",
        lambda r: setattr(r.pose_stamped.pose.orientation, "w", 2.0),
    )
    case(
        "unknown_frame",
        R.FRAME_TRANSFORM_FAILURE,
        "unknown frame_id 'world'",
        lambda r: setattr(r.pose_stamped.header, "frame_id", "world"),
    )
    case(
        "seed_unknown_name",
        R.INVALID_ROBOT_STATE,
        "unknown joint names elbow",
        lambda r: setattr(r, "seed", joint_state([*JOINT_NAMES[:6], "elbow"], [0.0] * 7)),
    )
    case(
        "seed_missing_joint",
        R.INVALID_ROBOT_STATE,
        "missing joints tool_roll",
        lambda r: setattr(r, "seed", joint_state(JOINT_NAMES[:6], ROBOT.home_joints[:6])),
    )
    case(
        "seed_duplicate",
        R.INVALID_ROBOT_STATE,
        "duplicate joint names leg_a",
        lambda r: setattr(r, "seed", joint_state([*JOINT_NAMES, "leg_a"], [0.3] * 8)),
    )

    def mismatched(r):
        r.seed = joint_state(JOINT_NAMES, ROBOT.home_joints)
        r.seed.position = [0.3] * 6

    case("seed_length_mismatch", R.INVALID_ROBOT_STATE, "7 names but 6 positions", mismatched)
    case(
        "seed_nan",
        R.INVALID_ROBOT_STATE,
        "non-finite positions wrist_1",
        lambda r: setattr(
            r, "seed", joint_state(JOINT_NAMES, [0.3, 0.31, 0.3, math.nan, -0.5, 0, 0])
        ),
    )
    case(
        "working_mode",
        R.INVALID_WORKING_MODE,
        "working_mode 9",
        lambda r: setattr(r, "working_mode", 9),
    )
    case(
        "outside_workspace",
        R.NO_IK_SOLUTION,
        "leg_a = 0.42 m above its upper limit 0.339222 m (drive counts: -350000 qc)",
        lambda r: setattr(r.pose_stamped.pose.position, "z", float(T[2, 3]) + 0.12),
    )
    case(
        "far_away", R.NO_IK_SOLUTION, "", lambda r: setattr(r.pose_stamped.pose.position, "x", 5.0)
    )
    return cases


@pytest.mark.parametrize("request_, code, match", _bad_ik_requests())
def test_ik_bad_input_gets_error_code_and_node_keeps_serving(ros, request_, code, match):
    node, ik, _, server = ros
    res = call(node, ik, request_)
    assert res.error_code == code, res.message
    assert match in res.message
    assert res.message
    assert server.alive(), server.output()
    good = call(node, ik, pose_request(ROBOT.forward(ROBOT.home_joints)))
    assert good.error_code == 1


def test_ik_empty_frame_means_base_link(ros):
    node, ik, _, _ = ros
    res = call(node, ik, pose_request(ROBOT.forward(ROBOT.home_joints), frame=""))
    assert res.error_code == 1, res.message


@pytest.mark.parametrize(
    "names, positions, code, match",
    [
        (["leg_a"], [0.3], ComputeFK.Response.INVALID_ROBOT_STATE, "missing joints"),
        (
            [*JOINT_NAMES[:6], "bogus"],
            [0.3] * 7,
            ComputeFK.Response.INVALID_ROBOT_STATE,
            "unknown joint names bogus",
        ),
        (
            JOINT_NAMES,
            [0.3] * 6,
            ComputeFK.Response.INVALID_ROBOT_STATE,
            "7 names but 6 positions",
        ),
        (
            JOINT_NAMES,
            [0.3, math.inf, 0.3, 0, 0, 0, 0],
            ComputeFK.Response.INVALID_ROBOT_STATE,
            "non-finite",
        ),
        (
            JOINT_NAMES,
            [0.10, 0.30, 0.60, 0, 0, 0, 0],
            ComputeFK.Response.FK_NOT_CONVERGED,
            "no platform pose",
        ),
        # Leg lengths outside the strokes that were an "internal error" (ZeroDivisionError).
        (
            JOINT_NAMES,
            [-0.30, -0.3144, -0.30, 0, -0.5, 0, 0],
            ComputeFK.Response.INVALID_ROBOT_STATE,
            "leg lengths must be positive and finite: leg_a = -0.3 m, leg_b = -0.3144 m",
        ),
        (
            JOINT_NAMES,
            [0.0, 0.0, 0.0, 0, -0.5, 0, 0],
            ComputeFK.Response.INVALID_ROBOT_STATE,
            "leg_a = 0.0 m",
        ),
        (
            JOINT_NAMES,
            [1e-300, 1e-300, 1e-300, 0, -0.5, 0, 0],
            ComputeFK.Response.FK_NOT_CONVERGED,
            "no platform pose of working mode (1, 1) has leg lengths",
        ),
        (
            JOINT_NAMES,
            [-0.30, 0.3144, 0.30, 0, -0.5, 0, 0],
            ComputeFK.Response.INVALID_ROBOT_STATE,
            "leg_a = -0.3 m (no platform pose)",
        ),
    ],
)
def test_fk_bad_input(ros, names, positions, code, match):
    node, _, fk, server = ros
    req = ComputeFK.Request()
    req.joint_state = joint_state(names, positions)
    res = call(node, fk, req)
    assert res.error_code == code, res.message
    assert match in res.message
    assert "internal error" not in res.message
    assert server.alive()


def test_fk_outside_limits_reports_limits_but_fills_poses(ros):
    node, _, fk, _ = ros
    q = ROBOT.home_joints.copy()
    q[4] = 0.3  # wrist_2 above 0.10 rad
    req = ComputeFK.Request()
    req.joint_state = joint_state(JOINT_NAMES, q)
    res = call(node, fk, req)
    assert res.error_code == ComputeFK.Response.JOINT_LIMITS_VIOLATED
    assert "wrist_2 = 0.3 rad above its upper limit 0.0076699 rad (drive counts: 2000 qc)" in (
        res.message
    )
    p = res.tool_pose.pose.position
    assert np.allclose([p.x, p.y, p.z], ROBOT.forward(q)[:3, 3], atol=1e-9)


def test_parameters_are_declared_with_descriptions_and_ranges(ros):
    node, _, _, _ = ros
    client = node.create_client(DescribeParameters, "/ik_server/describe_parameters")
    assert client.wait_for_service(timeout_sec=10.0)
    req = DescribeParameters.Request()
    req.names = [
        "geometry.d_b",
        "limits.position_upper",
        "working_mode.delta_1",
        "service_qos_depth",
    ]
    res = call(node, client, req)
    d_b, upper, delta, depth = res.descriptors
    assert "d_b" in d_b.description and "m." in d_b.description and d_b.read_only
    assert d_b.floating_point_range[0].from_value > 0.0
    assert "7 values" in upper.additional_constraints
    assert delta.integer_range[0].from_value == -1 and delta.integer_range[0].to_value == 1
    assert "History depth" in depth.description and depth.read_only
    assert (depth.integer_range[0].from_value, depth.integer_range[0].to_value) == (1, 100_000)
    node.destroy_client(client)


def test_params_file_changes_the_model_and_bad_file_is_refused(tmp_path):
    """A robot YAML given with --params-file is the model the node serves.

    A bad one is refused, naming the key.
    """
    data = yaml.safe_load((share("hybrid_description") / "config" / "robot.yaml").read_text())
    data["/**"]["ros__parameters"]["geometry"]["h_z"] = 0.12
    good = tmp_path / "robot_hz.yaml"
    good.write_text(yaml.safe_dump(data))
    data["/**"]["ros__parameters"]["working_mode"]["delta_2"] = 0
    bad = tmp_path / "robot_bad.yaml"
    bad.write_text(yaml.safe_dump(data))

    refused = NodeProcess(
        "hybrid_kinematics",
        "ik_server",
        ["--ros-args", "--params-file", str(bad)],
        log_dir=tmp_path,
    )
    try:
        assert refused.wait(timeout=30) == 2
        assert "working_mode.delta_2 = 0: must be +1 or -1" in refused.output()
    finally:
        refused.stop()

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("ik_params_test_client", context=ctx, namespace="/")
    server = NodeProcess(
        "hybrid_kinematics",
        "ik_server",
        ["--ros-args", "-r", "__node:=ik_server_hz", "--params-file", str(good)],
        log_dir=tmp_path,
    )
    try:
        fk = node.create_client(ComputeFK, "/ik_server_hz/compute_fk")
        assert fk.wait_for_service(timeout_sec=30.0), server.output()
        req = ComputeFK.Request()
        req.joint_state = joint_state(JOINT_NAMES, ROBOT.home_joints)
        executor = rclpy.executors.SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        future = fk.call_async(req)
        executor.spin_until_future_complete(future, timeout_sec=10.0)
        res = future.result()
        # Raising S by 3 cm along k (= z at home) raises the tool by 3 cm.
        z_default = ROBOT.forward(ROBOT.home_joints)[2, 3]
        assert res.tool_pose.pose.position.z == pytest.approx(z_default + 0.03, abs=1e-9)
    finally:
        server.stop()
        node.destroy_node()
        rclpy.shutdown(context=ctx)

"""The trajectory_server's goal rules without ROS: checks, codes, relative goals, the end."""

import math
import threading

import numpy as np
import pytest

from hybrid_description import JOINT_NAMES
from hybrid_kinematics.rotations import matrix_to_quaternion, rot_z
from hybrid_trajectory import JOINT_TIME_LAWS, LINEAR_TIME_LAWS
from hybrid_trajectory.errors import (
    BranchJumpError,
    GoalError,
    InvalidRequestError,
    LimitExceededError,
    PlanningError,
    SingularPathError,
    UnreachablePathError,
)
from hybrid_trajectory.server_goals import (
    ERROR_CODES,
    ErrorCode,
    FinalErrors,
    StampSequencer,
    Tolerances,
    ToolPath,
    ToolRollMode,
    check_joint_goal,
    check_linear_goal,
    code_name,
    final_errors,
    linear_plan_arguments,
    planning_error_code,
    progress,
    resolve_max_deviation,
    resolve_period,
    resolve_scaling,
    resolve_time_law,
    rotation_angle,
    split_stamp,
    start_joints,
)
from hybrid_trajectory.server_parameters import ServerConfig

CONFIG = ServerConfig(
    default_velocity_scaling=0.5,
    default_acceleration_scaling=0.25,
    default_linear_time_law="quintic",
    default_joint_time_law="ruckig",
    default_period=0.004,
)
NAN, INF = float("nan"), float("inf")
IDENTITY = (0.0, 0.0, 0.0, 1.0)


def linear(**fields):
    args = dict(
        frame_id="base_link",
        position=(0.1, 0.2, 0.3),
        orientation=IDENTITY,
        relative=False,
        tool_roll_mode=0,
        tool_roll=0.0,
        velocity_scaling=0.0,
        acceleration_scaling=0.0,
        time_law="",
        period=0.0,
        max_deviation=0.0,
        config=CONFIG,
        time_laws=LINEAR_TIME_LAWS,
    )
    args.update(fields)
    return check_linear_goal(**args)


def joints(names=JOINT_NAMES, positions=(0.3, 0.31, 0.3, 0.0, -0.5, 0.0, 0.0), **fields):
    args = dict(
        velocity_scaling=0.0,
        acceleration_scaling=0.0,
        time_law="",
        period=0.0,
        max_deviation=0.0,
        config=CONFIG,
        time_laws=JOINT_TIME_LAWS,
    )
    args.update(fields)
    return check_joint_goal(list(names), list(positions), JOINT_NAMES, **args)


def code_of(call, *args, **kwargs):
    with pytest.raises(GoalError) as info:
        call(*args, **kwargs)
    assert isinstance(info.value, ValueError) and info.value.message
    return info.value.code


# ------------------------------------------------------------------ MoveLinear goal fields
def test_zero_fields_take_the_server_defaults():
    goal = linear()
    assert (goal.velocity_scaling, goal.acceleration_scaling) == (0.5, 0.25)
    assert goal.time_law == "quintic" and goal.period == 0.004 and goal.max_deviation is None
    assert goal.tool_roll_mode is ToolRollMode.HOLD and not goal.relative
    np.testing.assert_allclose(goal.target, _pose(np.eye(3), (0.1, 0.2, 0.3)))


def test_given_fields_are_kept():
    goal = linear(
        velocity_scaling=1.0,
        acceleration_scaling=1e-3,
        time_law="toppra",
        period=0.255,
        max_deviation=1e-5,
        tool_roll_mode=1,
        tool_roll=0.3,
        relative=True,
    )
    assert (goal.velocity_scaling, goal.acceleration_scaling) == (1.0, 1e-3)
    assert goal.time_law == "toppra" and goal.period == 0.255 and goal.max_deviation == 1e-5
    assert goal.tool_roll_mode is ToolRollMode.VALUE and goal.tool_roll == 0.3 and goal.relative


@pytest.mark.parametrize("frame", ["", "base_link"])
def test_base_link_or_empty_frame(frame):
    linear(frame_id=frame)


@pytest.mark.parametrize(
    "fields, code",
    [
        ({"frame_id": "world"}, ErrorCode.FRAME_TRANSFORM_FAILURE),
        ({"frame_id": "tool0"}, ErrorCode.FRAME_TRANSFORM_FAILURE),
        ({"position": (NAN, 0.0, 0.3)}, ErrorCode.INVALID_GOAL_CONSTRAINTS),
        ({"position": (0.0, INF, 0.3)}, ErrorCode.INVALID_GOAL_CONSTRAINTS),
        ({"orientation": (0.0, 0.0, 0.0, 0.0)}, ErrorCode.INVALID_GOAL_CONSTRAINTS),
        ({"orientation": (0.0, 0.0, 0.0, 2.0)}, ErrorCode.INVALID_GOAL_CONSTRAINTS),
        ({"orientation": (NAN, 0.0, 0.0, 1.0)}, ErrorCode.INVALID_GOAL_CONSTRAINTS),
        ({"tool_roll_mode": 3}, ErrorCode.INVALID_TOOL_ROLL_MODE),
        ({"tool_roll_mode": 1, "tool_roll": NAN}, ErrorCode.INVALID_GOAL_CONSTRAINTS),
        ({"max_deviation": -1e-5}, ErrorCode.INVALID_GOAL_CONSTRAINTS),
        ({"max_deviation": NAN}, ErrorCode.INVALID_GOAL_CONSTRAINTS),
        ({"velocity_scaling": 1.5}, ErrorCode.INVALID_SCALING),
        ({"velocity_scaling": -0.5}, ErrorCode.INVALID_SCALING),
        ({"acceleration_scaling": NAN}, ErrorCode.INVALID_SCALING),
        ({"acceleration_scaling": INF}, ErrorCode.INVALID_SCALING),
        ({"time_law": "ruckig"}, ErrorCode.INVALID_TIME_LAW),
        ({"time_law": "Cubic"}, ErrorCode.INVALID_TIME_LAW),
        ({"period": 0.0105}, ErrorCode.INVALID_PERIOD),
        ({"period": 0.256}, ErrorCode.INVALID_PERIOD),
        ({"period": 0.0005}, ErrorCode.INVALID_PERIOD),
        ({"period": -0.01}, ErrorCode.INVALID_PERIOD),
        ({"period": NAN}, ErrorCode.INVALID_PERIOD),
    ],
)
def test_bad_linear_goals_get_their_code(fields, code):
    assert code_of(linear, **fields) == code


def test_the_message_names_the_field_and_value():
    with pytest.raises(GoalError, match=r"velocity_scaling = 1\.5"):
        linear(velocity_scaling=1.5)
    with pytest.raises(GoalError, match="unknown frame_id 'world'"):
        linear(frame_id="world")
    with pytest.raises(GoalError, match="zero quaternion"):
        linear(orientation=(0.0, 0.0, 0.0, 0.0))
    with pytest.raises(GoalError, match=r"time_law 'ruckig' is not one of cubic, quintic, toppra"):
        linear(time_law="ruckig")
    with pytest.raises(GoalError, match=r"period = 0\.0105 s"):
        linear(period=0.0105)


def test_tool_roll_is_ignored_unless_its_mode_is_value():
    assert linear(tool_roll_mode=0, tool_roll=NAN).tool_roll_mode is ToolRollMode.HOLD
    assert linear(tool_roll_mode=2, tool_roll=NAN).tool_roll_mode is ToolRollMode.AUTO


# ------------------------------------------------------------------ the resolve_* rules
def test_scaling_bounds():
    assert resolve_scaling(0.0, 0.7, "s") == 0.7
    assert resolve_scaling(1.0, 0.7, "s") == 1.0
    assert resolve_scaling(1e-9, 0.7, "s") == 1e-9
    for bad in (1.0 + 1e-12, -1e-9, NAN, INF, -INF):
        assert code_of(resolve_scaling, bad, 0.7, "s") == ErrorCode.INVALID_SCALING


def test_period_bounds_and_whole_milliseconds():
    assert resolve_period(0.0, 0.01) == 0.01
    assert resolve_period(0.001, 0.01) == 0.001
    assert resolve_period(0.255, 0.01) == 0.255
    assert resolve_period(0.020000000001, 0.01) == 0.02  # float noise of a whole ms
    for bad in (0.0009, 0.2551, 0.0015, 1.0, INF):
        assert code_of(resolve_period, bad, 0.01) == ErrorCode.INVALID_PERIOD


def test_max_deviation_and_time_law():
    assert resolve_max_deviation(0.0) is None and resolve_max_deviation(2e-5) == 2e-5
    assert resolve_time_law("", LINEAR_TIME_LAWS, "cubic") == "cubic"
    assert resolve_time_law(" toppra ", LINEAR_TIME_LAWS, "cubic") == "toppra"
    assert code_of(resolve_time_law, "spline", LINEAR_TIME_LAWS, "cubic") == (
        ErrorCode.INVALID_TIME_LAW
    )


# ------------------------------------------------------------------ MoveJoints goal fields
def test_joint_goal_in_any_order_is_put_in_robot_order():
    names = list(reversed(JOINT_NAMES))
    positions = [float(i) for i in range(7)]
    goal = joints(names, positions)
    assert goal.positions.tolist() == list(reversed(positions))
    assert goal.time_law == "ruckig" and goal.period == 0.004
    assert (goal.velocity_scaling, goal.acceleration_scaling) == (0.5, 0.25)


@pytest.mark.parametrize(
    "names, positions, code",
    [
        (JOINT_NAMES[:6], [0.0] * 6, ErrorCode.INVALID_JOINT_NAMES),  # tool_roll missing
        (JOINT_NAMES, [0.0] * 6, ErrorCode.INVALID_JOINT_NAMES),  # lengths differ
        ((*JOINT_NAMES[:6], "leg_a"), [0.0] * 7, ErrorCode.INVALID_JOINT_NAMES),  # duplicate
        ((*JOINT_NAMES, "gripper"), [0.0] * 8, ErrorCode.INVALID_JOINT_NAMES),  # unknown
        ((), (), ErrorCode.INVALID_JOINT_NAMES),
        (JOINT_NAMES, [0.3, NAN, 0.3, 0, 0, 0, 0], ErrorCode.INVALID_GOAL_CONSTRAINTS),
        (JOINT_NAMES, [0.3, 0.3, 0.3, 0, INF, 0, 0], ErrorCode.INVALID_GOAL_CONSTRAINTS),
    ],
)
def test_bad_joint_goals_get_their_code(names, positions, code):
    assert code_of(joints, names, positions) == code


def test_joint_goal_messages_name_the_joints():
    with pytest.raises(GoalError, match="missing joints tool_roll"):
        joints(JOINT_NAMES[:6], [0.0] * 6)
    with pytest.raises(GoalError, match="unknown joint names gripper"):
        joints((*JOINT_NAMES, "gripper"), [0.0] * 8)
    with pytest.raises(GoalError, match="leg_b=nan"):
        joints(JOINT_NAMES, [0.3, NAN, 0.3, 0, 0, 0, 0])


@pytest.mark.parametrize(
    "fields, code",
    [
        ({"velocity_scaling": 2.0}, ErrorCode.INVALID_SCALING),
        ({"time_law": "toppra"}, ErrorCode.INVALID_TIME_LAW),
        ({"period": 0.3}, ErrorCode.INVALID_PERIOD),
        ({"max_deviation": -1.0}, ErrorCode.INVALID_GOAL_CONSTRAINTS),
    ],
)
def test_joint_goal_sampling_fields(fields, code):
    assert code_of(joints, **fields) == code


# ------------------------------------------------------------------ start state
def test_start_joints_from_joint_states_with_other_joints():
    names = ["gripper", *reversed(JOINT_NAMES)]
    q = start_joints(names, [9.0, *range(7)], JOINT_NAMES)
    assert q.tolist() == [float(v) for v in reversed(range(7))]


def test_bad_start_states_are_invalid_robot_states():
    assert code_of(start_joints, JOINT_NAMES[:6], [0.0] * 6, JOINT_NAMES) == (
        ErrorCode.INVALID_ROBOT_STATE
    )
    assert code_of(start_joints, JOINT_NAMES, [NAN] + [0.0] * 6, JOINT_NAMES) == (
        ErrorCode.INVALID_ROBOT_STATE
    )
    unknown = ((*JOINT_NAMES, "gripper"), [0.0] * 8, JOINT_NAMES)
    assert start_joints(*unknown).shape == (7,)
    with pytest.raises(GoalError, match="start_state: unknown joint names gripper") as info:
        start_joints(*unknown, what="start_state", ignore_unknown=False)
    assert info.value.code == ErrorCode.INVALID_ROBOT_STATE


# ------------------------------------------------------------------ plan arguments
def _pose(R, p):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def test_absolute_goal_and_tool_roll_modes():
    start_q = np.array([0.3, 0.31, 0.3, 0.0, -0.5, 0.0, 0.25])
    start_T = _pose(rot_z(0.1), (0.0, 0.0, 0.5))
    goal = linear(position=(0.1, -0.2, 0.4))
    goal_T, roll = linear_plan_arguments(goal, start_q, start_T)
    np.testing.assert_allclose(goal_T[:3, 3], [0.1, -0.2, 0.4])
    np.testing.assert_allclose(goal_T[:3, :3], np.eye(3))
    assert roll == 0.25  # HOLD: the start's tool roll
    _, roll = linear_plan_arguments(linear(tool_roll_mode=1, tool_roll=-0.5), start_q, start_T)
    assert roll == (0.25, -0.5)
    _, roll = linear_plan_arguments(linear(tool_roll_mode=2), start_q, start_T)
    assert roll == "auto"


def test_relative_goal_adds_the_offset_in_base_link():
    start_q = np.zeros(7)
    start_T = _pose(rot_z(0.3), (0.1, 0.2, 0.3))
    offset = linear(position=(0.0, 0.1, -0.05), relative=True)
    goal_T, _ = linear_plan_arguments(offset, start_q, start_T)
    np.testing.assert_allclose(goal_T[:3, 3], [0.1, 0.3, 0.25])
    np.testing.assert_allclose(goal_T[:3, :3], start_T[:3, :3])
    q = matrix_to_quaternion(rot_z(0.2))
    turn = linear(position=(0.0, 0.0, 0.0), orientation=q, relative=True)
    goal_T, _ = linear_plan_arguments(turn, start_q, start_T)
    np.testing.assert_allclose(goal_T[:3, :3], rot_z(0.5), atol=1e-12)
    np.testing.assert_allclose(goal_T[:3, 3], start_T[:3, 3])
    np.testing.assert_allclose(goal_T[3], [0, 0, 0, 1])


# ------------------------------------------------------------------ planner errors
@pytest.mark.parametrize(
    "exc, code",
    [
        (UnreachablePathError("x", time=0.5), ErrorCode.NO_IK_SOLUTION),
        (
            LimitExceededError("x", joint="leg_a", limit="velocity"),
            ErrorCode.JOINT_LIMITS_VIOLATED,
        ),
        (SingularPathError("x"), ErrorCode.SINGULARITY),
        (BranchJumpError("x"), ErrorCode.BRANCH_JUMP),
        (InvalidRequestError("x"), ErrorCode.INVALID_GOAL_CONSTRAINTS),
        (PlanningError("x"), ErrorCode.PLANNING_FAILED),
    ],
)
def test_planning_errors_map_to_codes(exc, code):
    assert planning_error_code(exc) == code


# ------------------------------------------------------------------ the end of a motion
def test_final_errors_inside_and_outside_the_tolerances():
    goal_q = np.array([0.3, 0.31, 0.3, 0.0, -0.5, 0.0, 0.0])
    goal_T = _pose(np.eye(3), (0.0, 0.0, 0.5))
    tol = Tolerances(1e-3, 1e-2, np.array([1e-4] * 3 + [1e-3] * 4))

    def forward(q):
        return _pose(rot_z(q[3]), (0.0, q[0] - 0.3, 0.5))

    errors = final_errors(forward, goal_q + 5e-5, goal_q, goal_T)
    assert errors.violations(tol, JOINT_NAMES) == ""
    np.testing.assert_allclose(errors.joint_error, 5e-5)
    assert errors.tool_position_error == pytest.approx(5e-5)
    assert errors.tool_orientation_error == pytest.approx(5e-5)
    off = goal_q.copy()
    off[0] += 2e-3
    text = final_errors(forward, off, goal_q, goal_T).violations(tol, JOINT_NAMES)
    assert "leg_a off by +0.002" in text and "tool0 position off by 0.002 m" in text
    off = goal_q.copy()
    off[3] += 0.05
    text = final_errors(forward, off, goal_q, goal_T).violations(tol, JOINT_NAMES)
    assert "wrist_1" in text and "tool0 orientation off by 0.05 rad" in text


def test_a_failing_forward_kinematics_is_reported():
    def forward(q):
        raise ValueError("no assembly")

    errors = final_errors(forward, np.zeros(7), np.zeros(7), np.eye(4))
    assert (errors.tool_position_error, errors.tool_orientation_error) == (-1.0, -1.0)
    tol = Tolerances(1.0, 1.0, np.ones(7))
    assert "forward kinematics failed" in errors.violations(tol, JOINT_NAMES)
    nan = FinalErrors(np.full(7, NAN), 0.0, 0.0)
    assert nan.violations(tol, JOINT_NAMES).count("off by +nan") == 7


def test_rotation_angle():
    assert rotation_angle(np.eye(3), rot_z(0.7)) == pytest.approx(0.7)
    assert rotation_angle(rot_z(0.2), rot_z(0.2)) == pytest.approx(0.0, abs=1e-7)
    assert rotation_angle(np.eye(3), rot_z(math.pi)) == pytest.approx(math.pi)


# ------------------------------------------------------------------ feedback, stamps, codes
def test_progress_and_time_left():
    assert progress(-0.4, 2.0) == (0.0, 2.4)
    assert progress(0.5, 2.0) == (0.25, 1.5)
    assert progress(3.0, 2.0) == (1.0, 0.0)
    assert progress(-0.1, 0.0) == (0.0, 0.1)
    assert progress(0.0, 0.0) == (1.0, 0.0)


def _line_path(length=0.2, duration=2.0, n=201):
    """A straight path along y at constant speed, sampled at n times."""
    t = np.linspace(0.0, duration, n)
    points = np.zeros((n, 3))
    points[:, 1] = length * t / duration
    return ToolPath(t, points)


def test_a_lagging_tool_on_the_path_has_no_deviation_and_the_lag_in_time_and_distance():
    path = _line_path()  # 0.1 m/s
    where = path.locate([0.0, 0.097, 0.0], at=1.0)  # the plan is at 0.1 m: 30 ms behind
    assert where.deviation == pytest.approx(0.0, abs=1e-12)
    assert where.lag == pytest.approx(0.03) and where.lag_distance == pytest.approx(0.003)
    ahead = path.locate([0.0, 0.1015, 0.0], at=1.0)
    assert ahead.lag == pytest.approx(-0.015) and ahead.lag_distance == pytest.approx(-0.0015)


def test_a_tool_off_the_path_has_that_distance_and_no_lag():
    path = _line_path()
    where = path.locate([2e-6, 0.1, -1e-6], at=1.0)
    assert where.deviation == pytest.approx(math.hypot(2e-6, 1e-6), rel=1e-9)
    assert where.lag == pytest.approx(0.0, abs=1e-9)
    # the old single number (distance to the planned position now) mixed both
    both = path.locate([2e-6, 0.097, -1e-6], at=1.0)
    assert both.deviation == pytest.approx(math.hypot(2e-6, 1e-6), rel=1e-6)
    assert both.lag == pytest.approx(0.03)


def test_beyond_the_ends_the_distance_is_to_the_end_point():
    path = _line_path()
    before = path.locate([0.0, -0.001, 0.0], at=-0.5)  # before the start: the plan is at 0
    assert before.deviation == pytest.approx(0.001) and before.lag == pytest.approx(0.0)
    after = path.locate([0.0, 0.2, 0.0], at=2.5)
    assert after.deviation == pytest.approx(0.0) and after.lag == pytest.approx(0.0)


def test_a_planned_joint_move_the_measured_joints_follow_late():
    from hybrid_kinematics import load_robot
    from hybrid_trajectory import plan_joints

    robot = load_robot()
    goal = robot.home_joints.copy()
    goal[0] += 0.01
    goal[3] += 0.3  # a curved tool0 path
    plan = plan_joints(robot, robot.home_joints, goal)
    path = ToolPath.of_plan(plan, robot.forward_many)
    for t in np.linspace(0.2, plan.duration - 0.2, 7):
        q, _ = plan.sample(t - 0.04)  # the drives 40 ms behind the plan
        where = path.locate(robot.forward(q)[:3, 3], at=t)
        assert where.deviation < 1e-6  # chords of 2 ms samples on a curved path
        assert where.lag == pytest.approx(0.04, abs=1e-3)


def test_a_path_needs_matching_finite_samples():
    with pytest.raises(ValueError, match="differ"):
        ToolPath([0.0, 1.0], np.zeros((3, 3)))
    with pytest.raises(ValueError, match="no finite"):
        ToolPath([0.0], [[float("nan")] * 3])
    path = ToolPath([0.0, 1.0, 2.0], [[0, 0, 0], [float("nan")] * 3, [0, 1, 0]])
    assert len(path.times) == 2  # the sample whose forward kinematics failed is left out


def test_stamps_are_unique_and_increasing_across_threads():
    seq = StampSequencer()
    assert seq.next(100) == 100
    assert seq.next(100) == 101
    assert seq.next(50) == 102
    assert seq.next(1000) == 1000
    out = []

    def worker():
        for _ in range(500):
            out.append(seq.next(2000))

    threads = [threading.Thread(target=worker) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(set(out)) == 2000 and min(out) == 2000
    assert split_stamp(1_500_000_001) == (1, 500_000_001)


def test_error_codes_are_moveit_codes_or_project_codes():
    moveit = {
        "SUCCESS": 1,
        "FAILURE": 99999,
        "PLANNING_FAILED": -1,
        "CONTROL_FAILED": -4,
        "TIMED_OUT": -6,
        "PREEMPTED": -7,
        "INVALID_GOAL_CONSTRAINTS": -16,
        "INVALID_ROBOT_STATE": -17,
        "FRAME_TRANSFORM_FAILURE": -21,
        "NO_IK_SOLUTION": -31,
    }
    for name, value in ERROR_CODES.items():
        assert moveit.get(name, value) == value
        assert name in moveit or value <= -100, name
    assert ERROR_CODES["JOINT_LIMITS_VIOLATED"] == -103  # as in ComputeFK
    assert len(set(ERROR_CODES.values())) == len(ERROR_CODES)
    assert code_name(-114) == "DRIVER_FAULT" and code_name(12345) == "12345"

"""trajectory_server end to end through DDS, as a user's client: the installed executables
``epos2_driver_sim`` (driver and seven simulated drives) and ``trajectory_server`` as
processes, this module's own ROS_DOMAIN_ID, localhost discovery.

In order: a goal while the driver is unconfigured is refused with the reason; the paper's line
(conventions §9: home -> E_home - 0.1 m j_b -> E_home + 0.1 m j_b, constant orientation) ends
SUCCEEDED with /joint_states at the goal; plan_linear returns a trajectory without moving; every
kind of bad goal gets its code and nothing moves; a cancel mid-motion halts the drives; a new
goal preempts a running one; a MoveJoints goal; SIGINT ends the server with exit code 0; a bad
parameter ends it with exit code 2 and one line naming the key.
"""

import signal
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from epos2_node_client import NAMES, recover_if_faulted  # noqa: E402
from ros_helpers import call  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402
from test_trajectory_server_client import (  # noqa: E402
    ABORTED,
    CANCELED,
    SUCCEEDED,
    joint_goal,
    linear_goal,
    own_domain,
    server_process,
    server_stack,
)

from hybrid_interfaces.action import MoveLinear  # noqa: E402
from hybrid_interfaces.msg import MotionStatus  # noqa: E402
from hybrid_interfaces.srv import PlanLinear  # noqa: E402
from hybrid_kinematics import load_robot  # noqa: E402
from hybrid_trajectory.server_goals import rotation_angle  # noqa: E402

R = MoveLinear.Result
FB = MoveLinear.Feedback
#: The server's shipped goal tolerances (config/trajectory_server.yaml).
POSITION_TOLERANCE = 5e-4
ORIENTATION_TOLERANCE = 5e-3
#: Acceleration scaling of the goals that move. TODO(planner): at 1.0 the driver rejects the
#: paper's line at 10 ms (its check of every segment's interpolating cubic, after rounding to
#: qc and rpm, finds 0.114 m/s^2 on a leg in the last segment, limit 0.1): the planner puts
#: the knots' Hermite accelerations at the limit and leaves no margin for that rounding.
ACCELERATION_SCALING = 0.8
#: PVT period of the test server's goals (its default_period). The simulated drives and the
#: driver share one Python process; on a loaded 2-core machine, the driver's refill margin at
#: 10 ms records (the 16-record underflow warning: 160 ms) is missed now and then ("the driver
#: cannot keep up"); 20 ms records double it.
PERIOD = 0.02

robot = load_robot()
E_HOME = robot.forward(robot.home_joints)
LINE_START, LINE_END = E_HOME.copy(), E_HOME.copy()
LINE_START[1, 3] -= 0.1
LINE_END[1, 3] += 0.1


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("trajectory_server")
    domain = own_domain(17)
    try:
        yield from server_stack(
            tmp, "trajsrv", server_args=["-p", f"default_period:={PERIOD}"], wait_active=False
        )
    finally:
        domain.undo()


@pytest.fixture(autouse=True)
def recovered(request):
    """A motion that ended in a FAULT (a starved simulator) does not spoil the next tests,
    which share the stack, nor pytest's rerun of the failed one."""
    if "stack" in request.fixturenames:
        client, driver, _ = request.getfixturevalue("stack")
        recover_if_faulted(client, driver)
    yield


def _output(driver, server):
    return f"--- server:\n{server.output()[-4000:]}\n--- driver:\n{driver.output()[-3000:]}"


def _tool_errors(joints, goal_T):
    T = robot.forward(joints)
    return float(np.linalg.norm(T[:3, 3] - goal_T[:3, 3])), rotation_angle(
        T[:3, :3], goal_T[:3, :3]
    )


def _assert_reached(client, run, goal_T, stack):
    assert run.status == SUCCEEDED and run.result.error_code == R.SUCCESS, (
        f"{run.status} {run.result.error_code} {run.result.message}\n{_output(*stack[1:])}"
    )
    position, orientation = _tool_errors(client.joints(), goal_T)
    assert position < POSITION_TOLERANCE and orientation < ORIENTATION_TOLERANCE
    assert 0.0 <= run.result.tool_position_error < POSITION_TOLERANCE
    assert 0.0 <= run.result.tool_orientation_error < ORIENTATION_TOLERANCE
    assert list(run.result.final_joint_state.name) == NAMES and len(run.result.joint_error) == 7


def test_a_goal_while_the_driver_is_unconfigured_is_refused_with_the_reason(stack):
    client, driver, server = stack
    assert client.state() == "unconfigured"
    for action, goal in (
        (client.move_linear, linear_goal(LINE_START)),
        (client.move_joints, joint_goal(NAMES, robot.home_joints)),
    ):
        run = client.execute(action, goal)
        assert run.status == ABORTED and run.result.error_code == R.DRIVER_NOT_ACTIVE
        assert "unconfigured, not active" in run.result.message
        assert "nothing was moved" in run.result.message
    assert client.trajectory_seqs() == 0  # no trajectory ever reached the driver


def test_the_papers_line_ends_at_each_goal(stack):
    client, driver, server = stack
    assert call(client.node, client.init, Trigger.Request(), timeout=20.0).success
    assert client.state() == "active"
    if client.trajectory_seqs() == 0:  # the stack's first motion: ~/init left the axes at home
        np.testing.assert_allclose(client.joints(), robot.home_joints, atol=1e-6)
    else:  # pytest's rerun after a failure: back home first
        client.move_to(E_HOME, acceleration_scaling=ACCELERATION_SCALING)
    for target in (LINE_START, LINE_END):
        goal = linear_goal(target, acceleration_scaling=ACCELERATION_SCALING)

        def scenario(goal=goal):
            return len(client.statuses), client.execute(client.move_linear, goal)

        n, run = client.retry_starved(scenario)
        _assert_reached(client, run, target, stack)
        # The driver's FINISHED is about this goal's trajectory (its number in the result).
        finished = [s for s in client.statuses[n:] if s.state == MotionStatus.FINISHED]
        assert [s.trajectory_seq for s in finished] == [run.result.trajectory_seq]
        assert run.result.duration > 0.0
        # Feedback: PLANNING at once, then STARTING, MOVING; progress 0..1 never backwards.
        fb = run.feedback
        assert len(fb) >= 5 * run.result.duration
        assert fb[0].state == FB.STATE_PLANNING and fb[0].time_left == -1.0
        assert fb[0].path_deviation == -1.0 and not fb[0].desired.name
        states = [f.state for f in fb]
        assert states == sorted(states) and states[-1] == FB.STATE_MOVING, states
        planned = [f for f in fb if f.state != FB.STATE_PLANNING]
        progress = [f.progress for f in planned]
        assert progress == sorted(progress) and 0.0 <= progress[0] and progress[-1] >= 0.8
        # the start delay comes on top: 1 s, up to 7 s when the driver refused the stamp twice
        assert all(0.0 <= f.time_left <= run.result.duration + 7.0 for f in planned)
        assert list(fb[-1].desired.name) == NAMES and len(fb[-1].measured.position) == 7
        # Measured tool0 against the planned path, in two numbers: off the path by 0.6-0.9 um
        # (median), 2.4 um at most, measured; behind the plan along it by 9 to 36 ms (2 to
        # 3.5 mm), the age of joint_states (the status TPDOs') and now and then a hold-up of
        # the simulator's clock thread (up to 0.17 s; the bound leaves room for 0.5 s on a
        # loaded machine). The bound on the distance leaves room for the drives' status
        # TPDOs of one joint_states message coming from different instants.
        moving = [f for f in planned if f.state == FB.STATE_MOVING]
        deviations = [round(f.path_deviation, 7) for f in moving]
        assert all(0.0 <= d < 5e-4 for d in deviations), deviations
        lags = sorted(f.path_lag for f in moving)
        assert 0.0 < lags[len(lags) // 2] < 0.6 and lags[-1] < 1.0, lags
        assert all(abs(f.path_lag_distance) <= 0.2 * abs(f.path_lag) + 1e-6 for f in moving)
        assert fb[-1].trajectory_seq == run.result.trajectory_seq


def test_plan_linear_returns_a_trajectory_and_moves_nothing(stack):
    client, driver, server = stack
    before, seqs = client.joints(), client.trajectory_seqs()
    here = robot.forward(before)[:3, 3]
    far = max((LINE_START, LINE_END), key=lambda T: np.linalg.norm(T[:3, 3] - here))
    request = PlanLinear.Request()
    goal = linear_goal(far, acceleration_scaling=ACCELERATION_SCALING)
    for name in PlanLinear.Request.get_fields_and_field_types():
        if name != "start_state":
            setattr(request, name, getattr(goal, name))
    res = client.plan_linear(request)
    assert res.error_code == PlanLinear.Response.SUCCESS, res.message
    traj = res.trajectory
    # 0.1 m or more at a tool speed below 0.1 m/s: more than 1 s of knots
    assert list(traj.joint_names) == NAMES and len(traj.points) > 1.0 / PERIOD
    last = traj.points[-1].time_from_start
    assert res.duration == pytest.approx(last.sec + last.nanosec * 1e-9)
    assert (traj.header.stamp.sec, traj.header.stamp.nanosec) == (0, 0)
    np.testing.assert_allclose(traj.points[0].positions, before, atol=1e-6)
    np.testing.assert_allclose(res.start_state.position, before)
    np.testing.assert_allclose(robot.forward(traj.points[-1].positions)[:3, 3], far[:3, 3])
    assert len(traj.points[0].velocities) == 7 and res.deviation >= -1.0
    # From a given start state: home.
    request.start_state.name = list(NAMES)
    request.start_state.position = [float(v) for v in robot.home_joints]
    res = client.plan_linear(request)
    assert res.error_code == PlanLinear.Response.SUCCESS, res.message
    np.testing.assert_allclose(res.trajectory.points[0].positions, robot.home_joints, atol=1e-9)
    request.start_state.name = ["leg_a"]
    request.start_state.position = [0.3]
    res = client.plan_linear(request)
    assert res.error_code == PlanLinear.Response.INVALID_ROBOT_STATE
    assert "missing joints" in res.message and not res.trajectory.points
    client.spin(0.2)
    np.testing.assert_array_equal(client.joints(), before)
    assert client.trajectory_seqs() == seqs


def test_a_line_beyond_the_drive_counts_is_refused_before_anything_is_published(stack):
    """Home -> y + 0.15 m needs leg_a 0.346 m: inside its 0.390 m joint limit, past its drive's
    -350000 qc (0.339222 m). ~/plan_linear and ~/move_linear refuse it at planning, naming
    leg_a and the drive counts; no trajectory reaches the driver."""
    client, driver, server = stack
    before, seqs = client.joints(), client.trajectory_seqs()
    goal_T = E_HOME.copy()
    goal_T[1, 3] += 0.15
    words = "m above its upper limit 0.339222 m (drive counts: -350000 qc)"
    request = PlanLinear.Request()
    goal = linear_goal(goal_T, acceleration_scaling=ACCELERATION_SCALING)
    for name in PlanLinear.Request.get_fields_and_field_types():
        if name != "start_state":
            setattr(request, name, getattr(goal, name))
    request.start_state.name = list(NAMES)
    request.start_state.position = [float(v) for v in robot.home_joints]
    res = client.plan_linear(request)
    assert res.error_code == PlanLinear.Response.NO_IK_SOLUTION, res.message
    assert ": leg_a = 0.339" in res.message and res.message.endswith(words), res.message
    assert not res.trajectory.points
    run = client.execute(client.move_linear, goal)
    assert run.status == ABORTED, run.result.message
    assert run.result.error_code == R.NO_IK_SOLUTION, run.result.message
    assert ": leg_a = 0.339" in run.result.message and words in run.result.message
    client.spin(0.2)
    np.testing.assert_array_equal(client.joints(), before)
    assert client.trajectory_seqs() == seqs  # nothing was published
    assert server.alive()


def _unit_offset(**fields):
    return linear_goal(np.eye(4), relative=True, **fields)


def test_every_bad_goal_gets_its_code_and_nothing_moves(stack):
    client, driver, server = stack
    before, seqs = client.joints(), client.trajectory_seqs()
    nan_goal = linear_goal(LINE_START)
    nan_goal.target.pose.position.x = float("nan")
    inf_goal = linear_goal(LINE_START)
    inf_goal.target.pose.orientation.w = float("inf")
    zero_q = linear_goal(LINE_START)
    o = zero_q.target.pose.orientation
    o.x = o.y = o.z = o.w = 0.0
    world = linear_goal(LINE_START)
    world.target.header.frame_id = "world"
    far = LINE_START.copy()
    far[0, 3] += 0.3  # takes leg_c past its drive's count limit (0.339 m) on the way
    cases = [
        (client.move_linear, nan_goal, R.INVALID_GOAL_CONSTRAINTS, "non-finite"),
        (client.move_linear, inf_goal, R.INVALID_GOAL_CONSTRAINTS, "non-finite"),
        (client.move_linear, zero_q, R.INVALID_GOAL_CONSTRAINTS, "zero quaternion"),
        (client.move_linear, world, R.FRAME_TRANSFORM_FAILURE, "world"),
        (client.move_linear, _unit_offset(velocity_scaling=1.5), R.INVALID_SCALING, "1.5"),
        (client.move_linear, _unit_offset(acceleration_scaling=-0.1), R.INVALID_SCALING, "-0.1"),
        (client.move_linear, _unit_offset(period=0.0105), R.INVALID_PERIOD, "0.0105"),
        (client.move_linear, _unit_offset(period=0.256), R.INVALID_PERIOD, "0.256"),
        (client.move_linear, _unit_offset(time_law="ruckig"), R.INVALID_TIME_LAW, "ruckig"),
        (client.move_linear, _unit_offset(tool_roll_mode=7), R.INVALID_TOOL_ROLL_MODE, "7"),
        (client.move_linear, _unit_offset(max_deviation=-1.0), R.INVALID_GOAL_CONSTRAINTS, "-1"),
        (
            client.move_linear,
            linear_goal(far),
            R.NO_IK_SOLUTION,
            "m above its upper limit 0.339222 m (drive counts: -350000 qc)",
        ),
        (client.move_joints, joint_goal(NAMES[:6], [0.0] * 6), R.INVALID_JOINT_NAMES, "tool_roll"),
        (
            client.move_joints,
            joint_goal([*NAMES[:6], "leg_a"], [0.3] * 7),
            R.INVALID_JOINT_NAMES,
            "duplicate",
        ),
        (
            client.move_joints,
            joint_goal([*NAMES, "gripper"], [0.3] * 8),
            R.INVALID_JOINT_NAMES,
            "gripper",
        ),
        (
            client.move_joints,
            joint_goal(NAMES, [*robot.home_joints[:3], 3.0, *robot.home_joints[4:]]),
            R.NO_IK_SOLUTION,
            "wrist_1",
        ),
        (
            client.move_joints,
            joint_goal(NAMES, robot.home_joints, time_law="toppra"),
            R.INVALID_TIME_LAW,
            "toppra",
        ),
    ]
    for action, goal, code, text in cases:
        run = client.execute(action, goal)
        assert run.status == ABORTED, (code, run.result.message)
        assert run.result.error_code == code, (code, run.result.message)
        assert text in run.result.message, (code, run.result.message)
    client.spin(0.2)
    np.testing.assert_array_equal(client.joints(), before)
    assert client.trajectory_seqs() == seqs  # nothing was published
    assert server.alive()


def test_a_cancel_mid_motion_halts_the_drives(stack):
    client, driver, server = stack
    goal = linear_goal(LINE_START, velocity_scaling=0.3, acceleration_scaling=ACCELERATION_SCALING)

    def scenario():
        client.move_to(LINE_END, acceleration_scaling=ACCELERATION_SCALING)
        n = len(client.statuses)
        run = client.send_goal(client.move_linear, goal)
        assert run.handle.accepted
        client.wait_for(lambda: run.progressed(0.15), 15.0, "motion under way")
        assert client.cancel(run).return_code == 0
        return n, client.wait_result(run, 15.0)

    n, run = client.retry_starved(scenario)
    assert run.status == CANCELED, run.result.message
    assert run.result.error_code == R.PREEMPTED and run.result.message.startswith("canceled")
    halted = [s for s in client.statuses[n:] if s.state == MotionStatus.HALTED]
    assert halted and halted[0].trajectory_seq == run.result.trajectory_seq
    assert "HALTED" in run.result.message
    stopped = client.standstill()
    assert _tool_errors(stopped, LINE_START)[0] > 0.01  # stopped on the way
    assert not any(s.state == MotionStatus.FAULT for s in client.statuses[n:])


def test_a_new_goal_preempts_the_running_one(stack):
    client, driver, server = stack
    slow = linear_goal(LINE_END, velocity_scaling=0.3, acceleration_scaling=ACCELERATION_SCALING)
    home = linear_goal(E_HOME, acceleration_scaling=ACCELERATION_SCALING)

    def scenario():
        client.move_to(LINE_START, acceleration_scaling=ACCELERATION_SCALING)
        n = len(client.statuses)
        first = client.send_goal(client.move_linear, slow)
        client.wait_for(lambda: first.progressed(0.1), 15.0, "first under way")
        second = client.send_goal(client.move_linear, home)
        assert second.handle.accepted
        client.wait_result(first, 15.0)
        assert first.status == ABORTED and first.result.error_code == R.PREEMPTED
        assert "preempted by goal" in first.result.message, first.result.message
        return n, first, client.wait_result(second, 20.0)

    n, first, second = client.retry_starved(scenario)
    _assert_reached(client, second, E_HOME, stack)
    # while the first motion stopped and the second was planned again: planning feedback at
    # once and then at feedback_rate (the stop, the standstill and the plan take > 0.2 s)
    planning = [f for f in second.feedback if f.state == FB.STATE_PLANNING]
    assert second.feedback[0].state == FB.STATE_PLANNING and len(planning) >= 2, planning
    replaced = [s for s in client.statuses[n:] if s.state == MotionStatus.REPLACED]
    assert replaced and replaced[0].trajectory_seq == first.result.trajectory_seq


def test_a_move_joints_goal(stack):
    client, driver, server = stack
    goal_q = robot.home_joints.copy()
    goal_q[3] += 0.2
    goal_q[6] = 0.1
    order = list(reversed(NAMES))  # any order
    goal = joint_goal(
        order, [goal_q[NAMES.index(n)] for n in order], acceleration_scaling=ACCELERATION_SCALING
    )
    run = client.retry_starved(lambda: client.execute(client.move_joints, goal))
    assert run.status == SUCCEEDED, f"{run.result.message}\n{_output(driver, server)}"
    np.testing.assert_allclose(client.joints(), goal_q, atol=1e-4)
    assert max(abs(e) for e in run.result.joint_error) < 1e-3
    assert 0.0 <= run.result.tool_position_error < POSITION_TOLERANCE


def test_sigint_ends_the_server_cleanly(stack):
    client, driver, server = stack
    server.proc.send_signal(signal.SIGINT)
    assert server.wait(10.0) == 0, server.output()
    out = server.output()
    assert "shutting down" in out and "Traceback" not in out
    time.sleep(0.1)
    assert driver.alive()


@pytest.mark.parametrize(
    "assignment, text",
    [
        ("default_period:=0.0105", "default_period = 0.0105: must be a whole number of milli"),
        ("start_delay:=0.1", "start_delay = 0.1 is below its minimum 0.3"),
    ],
)
def test_a_bad_parameter_ends_the_server_with_exit_code_2(tmp_path, assignment, text):
    domain = own_domain(71)  # no graph needed: the node never comes up
    try:
        proc = server_process(tmp_path, "-p", assignment)
        assert proc.wait(30.0) == 2
        out = proc.output().strip()
        proc.stop()
    finally:
        domain.undo()
    assert out.startswith("trajectory_server: error: invalid parameters of node")
    assert text in out and len(out.splitlines()) == 1

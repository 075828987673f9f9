"""trajectory_server and the drivers it finds on the graph, through DDS, on this module's own
ROS_DOMAIN_ID: the installed ``trajectory_server`` as a process, the drivers either stand-ins
in this process (nodes with a driver's topics) or the installed ``epos2_driver_sim``.

* Two drivers on the driver's topics (the issue: a second stack on the same domain) refuse a
  goal with DRIVER_CONFLICT naming them, and nothing is published; one driver beside a
  recorder (a subscriber that publishes no robot state) is no conflict.
* A trajectory the driver refuses for a reason a later start cannot change (outside its
  count limits) aborts the goal at once with the driver's reason, published once.
* The idle server beside the driver's 50 Hz joint_states takes a small share of a core.
"""

import os
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from lifecycle_msgs.msg import State  # noqa: E402
from lifecycle_msgs.srv import GetState  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from test_trajectory_server_client import (  # noqa: E402
    ABORTED,
    linear_goal,
    own_domain,
    server_process,
    server_stack,
)
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from hybrid_interfaces.action import MoveLinear  # noqa: E402
from hybrid_interfaces.msg import MotionStatus  # noqa: E402
from hybrid_kinematics import load_robot  # noqa: E402

R = MoveLinear.Result
TRAJECTORY = "/epos2_driver/joint_trajectory"
STATUS = "/epos2_driver/motion_status"
robot = load_robot()
E_HOME = robot.forward(robot.home_joints)


@pytest.fixture(scope="module")
def domain():
    patch = own_domain(61)
    yield
    patch.undo()


@pytest.fixture
def context(domain):
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


class StandIn:
    """A node with a driver's topics (``publishes_state``: it subscribes to the trajectory
    topic and publishes motion statuses and serves get_state, answering ``unconfigured``) or
    an observer (it only subscribes to the trajectory topic, as a bag recorder)."""

    def __init__(self, context, name: str, publishes_state: bool) -> None:
        self.node = rclpy.create_node(name, context=context)
        self.received = []
        self.node.create_subscription(JointTrajectory, TRAJECTORY, self.received.append, 10)
        if publishes_state:
            latched = QoSProfile(
                depth=1,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL,
            )
            self.node.create_publisher(MotionStatus, STATUS, latched).publish(MotionStatus())
            self.node.create_publisher(JointState, "/joint_states", 10)
            self.node.create_service(GetState, "/epos2_driver/get_state", self._state)

    @staticmethod
    def _state(request, response):
        response.current_state.id = State.PRIMARY_STATE_UNCONFIGURED
        response.current_state.label = "unconfigured"
        return response


def _goal_result(context, nodes, server, timeout=30.0):
    """Send a MoveLinear goal to the server and spin ``nodes`` until its result."""
    client_node = rclpy.create_node("drivers_test_client", context=context)
    executor = SingleThreadedExecutor(context=context)
    for n in [client_node, *nodes]:
        executor.add_node(n)
    action = ActionClient(client_node, MoveLinear, "/trajectory_server/move_linear")
    end = time.monotonic() + timeout
    while not action.server_is_ready() and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    assert action.server_is_ready(), server.output()
    sent = action.send_goal_async(linear_goal(E_HOME))
    while not sent.done() and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    started = time.monotonic()
    done = sent.result().get_result_async()
    while not done.done() and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    assert done.done(), server.output()
    took = time.monotonic() - started
    for _ in range(10):  # a trajectory published at the end would arrive meanwhile
        executor.spin_once(timeout_sec=0.02)
    executor.shutdown()
    client_node.destroy_node()
    return done.result(), took


def test_two_drivers_on_the_drivers_topics_refuse_the_goal_and_nothing_is_published(
    context, tmp_path
):
    # the stand-ins exist before the server starts: it has discovered them once it serves
    first = StandIn(context, "epos2_driver", publishes_state=True)
    second = StandIn(context, "epos2_driver", publishes_state=True)  # a second stack's
    recorder = StandIn(context, "bag_record", publishes_state=False)
    server = server_process(tmp_path)
    try:
        answer, took = _goal_result(context, [first.node, second.node, recorder.node], server)
    finally:
        server.stop()
    result = answer.result
    assert answer.status == ABORTED and result.error_code == R.DRIVER_CONFLICT, result.message
    assert result.message.startswith(
        f"2 drivers subscribe to {TRAJECTORY} (/epos2_driver, /epos2_driver); "
        f"2 nodes publish {STATUS} (/epos2_driver, /epos2_driver)"
    ), result.message
    assert "nothing was moved" in result.message and "bag_record" not in result.message
    assert took < 3.0  # before the driver's state was asked (driver_timeout 3 s)
    assert not first.received and not second.received and not recorder.received


def test_one_driver_beside_a_recorder_is_no_conflict(context, tmp_path):
    driver = StandIn(context, "epos2_driver", publishes_state=True)
    recorder = StandIn(context, "bag_record", publishes_state=False)
    server = server_process(tmp_path)
    try:
        answer, _ = _goal_result(context, [driver.node, recorder.node], server)
    finally:
        server.stop()
    # past the check: the stand-in's lifecycle state refuses it
    assert answer.result.error_code == R.DRIVER_NOT_ACTIVE, answer.result.message
    assert "unconfigured, not active" in answer.result.message


# ------------------------------------------------------------------ with the simulated driver
#: The simulated driver's leg_a count limit, narrower than the server's robot description:
#: leg_a may extend to about 0.306 m only (the shipped -350000 qc: 0.339 m), so the driver
#: refuses a trajectory the server's planner finds inside every limit it knows of.
LEG_A_COUNT_LOWER = -230000


@pytest.fixture(scope="module")
def stack(domain, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("trajectory_server_drivers")
    lower = [LEG_A_COUNT_LOWER, -350000, -350000, -352000, -380000, -270000, -405000]
    yield from server_stack(
        tmp,
        "drivers",
        [
            "-p",
            "autostart:=true",
            "-p",
            "master_heartbeat_timeout:=1.0",
            "-p",
            f"actuators.count_lower:=[{', '.join(str(v) for v in lower)}]",
        ],
        ["-p", "default_period:=0.02"],
    )


def test_a_refusal_a_later_start_cannot_change_aborts_at_once_with_the_drivers_reason(stack):
    client, driver, server = stack
    target = E_HOME.copy()
    target[1, 3] += 0.05  # leg_a to 0.3096 m: beyond the driver's count limit
    n, seqs = len(client.statuses), client.trajectory_seqs()
    started = time.monotonic()
    run = client.execute(client.move_linear, linear_goal(target, acceleration_scaling=0.8))
    took = time.monotonic() - started
    assert run.status == ABORTED and run.result.error_code == R.DRIVER_REJECTED, (
        f"{run.result.message}\n{server.output()[-3000:]}"
    )
    rejected = [s for s in client.statuses[n:] if s.state == MotionStatus.REJECTED]
    assert len(rejected) == 1 and "leg_a" in rejected[0].reason, rejected
    assert run.result.message == f"the driver refused the trajectory: {rejected[0].reason}"
    assert client.trajectory_seqs() == seqs + 1  # published once, not again
    assert "publishing it again" not in server.output()
    assert took < 6.0  # start_delay 1 s and the driver's check; the retries took 2 + 4 s more
    np.testing.assert_allclose(client.joints(), robot.home_joints, atol=1e-6)  # nothing moved


def _cpu_seconds(pid: int) -> float:
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime + stime


def test_the_idle_server_beside_the_drivers_joint_states_takes_little_cpu(stack):
    client, driver, server = stack
    count = len(client.joint_states)
    before, since = _cpu_seconds(server.proc.pid), time.monotonic()
    client.spin(5.0)
    share = (_cpu_seconds(server.proc.pid) - before) / (time.monotonic() - since)
    rate = (len(client.joint_states) - count) / 5.0
    assert rate > 20.0  # the driver's joint_states flow (50 Hz)
    # measured 5-6 % of a core (rclpy's MultiThreadedExecutor alone: 86-95 %)
    assert share < 0.35, f"{share:.0%} of a core at {rate:.0f} joint_states/s"

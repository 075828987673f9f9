"""Two robots under /robot1 and /robot2, each an installed ``epos2_driver_sim`` and an installed
``trajectory_server`` (on its shipped parameter file) started with ``-r __ns:=...``: a goal to
``/robot1/trajectory_server`` moves ``/robot1/epos2_driver`` and nothing of robot2's; nothing is
published on the root names (the server's driver names are relative by default).

The module's own ROS_DOMAIN_ID, localhost discovery.
"""

import os
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from epos2_node_client import HOME, NAMES, sim_process  # noqa: E402
from ros_helpers import call  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402
from test_trajectory_server_client import (  # noqa: E402
    SUCCEEDED,
    ServerClient,
    joint_goal,
    own_domain,
    server_process,
)
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from hybrid_interfaces.msg import MotionStatus  # noqa: E402

#: As in test_trajectory_server_actions: the planner's acceleration margin, 20 ms records for
#: simulated drives on a loaded machine (here two simulators share the two cores).
ACCELERATION_SCALING = 0.8
PERIOD = 0.02
NAMESPACES = ("/robot1", "/robot2")
INIT_ATTEMPTS = 3


def _init(client, driver):
    """~/init (configure, activate, home), once more if the first failed: two simulators
    starting together on two loaded cores can miss an SDO answer during configure."""
    for _ in range(INIT_ATTEMPTS):
        answer = call(client.node, client.init, Trigger.Request(), timeout=20.0)
        if answer.success:
            assert client.state() == "active"
            return
        print(f"{client.fqn}: ~/init failed ({answer.message}); again")
    pytest.fail(f"{client.fqn}: ~/init failed {INIT_ATTEMPTS} times:\n{driver.output()[-3000:]}")


@pytest.fixture
def robots(tmp_path):
    domain = own_domain(29)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("trajectory_server_namespace_test_client", context=ctx)
    tag = f"{os.getpid()}-{time.monotonic_ns()}"
    procs, clients = [], []
    try:
        for i, ns in enumerate(NAMESPACES, 1):
            channel = f"trajns{i}-{tag}"
            procs.append(sim_process(tmp_path, channel, ["-r", f"__ns:={ns}"]))
            procs.append(
                server_process(tmp_path, "-r", f"__ns:={ns}", "-p", f"default_period:={PERIOD}")
            )
        clients += [ServerClient(node, ns) for ns in NAMESPACES]
        for client, driver, server in zip(clients, procs[0::2], procs[1::2]):
            client.wait_until_up(driver)
            client.wait_for_server(server)
        for c, driver in zip(clients, procs[0::2]):
            _init(c, driver)
            c.wait_for(lambda c=c: bool(c.joint_states), 10.0, f"{c.fqn} joint_states")
        yield node, clients, procs
    finally:
        for proc in procs:
            proc.stop()
        for client in clients:
            client.close()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        domain.undo()


def test_a_goal_to_robot1_moves_robot1_and_not_robot2(robots):
    node, (r1, r2), procs = robots
    root_joint_states, root_trajectories = [], []
    node.create_subscription(JointState, "/joint_states", root_joint_states.append, 10)
    node.create_subscription(
        JointTrajectory, "/epos2_driver/joint_trajectory", root_trajectories.append, 10
    )
    np.testing.assert_allclose(r1.joints(), HOME, atol=1e-6)
    np.testing.assert_allclose(r2.joints(), HOME, atol=1e-6)
    goal_q = np.array(HOME)
    goal_q[3] += 0.1
    goal_q[6] = 0.1
    goal = joint_goal(NAMES, goal_q, acceleration_scaling=ACCELERATION_SCALING)
    run = r1.retry_starved(lambda: r1.execute(r1.move_joints, goal))
    assert run.status == SUCCEEDED, (
        f"{run.result.message}\n--- robot1 server:\n{procs[1].output()[-3000:]}"
    )
    # robot1's driver ran the server's trajectory and its joints are at the goal
    assert run.result.trajectory_seq >= 1
    finished = [s for s in r1.statuses if s.state == MotionStatus.FINISHED]
    assert finished and finished[-1].trajectory_seq == run.result.trajectory_seq
    np.testing.assert_allclose(r1.joints(), goal_q, atol=1e-4)
    # robot2's driver never received a trajectory and did not move
    r2.spin(0.3)
    assert r2.trajectory_seqs() == 0, [s.reason for s in r2.statuses]
    assert not any(s.state == MotionStatus.MOVING for s in r2.statuses)
    np.testing.assert_allclose(r2.joints(), HOME, atol=1e-6)
    # nothing of either robot on the root names
    assert not root_joint_states and not root_trajectories

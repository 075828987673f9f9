"""A drive fault during a MoveLinear goal, end to end through DDS: the driver node and its seven
simulated drives run in this process (so that an EMCY can be injected into one drive), the
installed trajectory_server in its own, on this module's own ROS_DOMAIN_ID.

The EMCY mid-motion aborts the goal with DRIVER_FAULT and the driver's reason (drive, code);
a goal while the drives are in fault is refused at once (nothing published); after the
driver's ~/recover the server moves again.
"""

import os
import threading
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.parameter import Parameter  # noqa: E402
from ros_helpers import call  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402
from test_trajectory_server_client import (  # noqa: E402
    ABORTED,
    SUCCEEDED,
    ServerClient,
    Starved,
    linear_goal,
    own_domain,
    server_process,
)

from epos2_driver.driver_node import Epos2DriverNode  # noqa: E402
from epos2_sim.sim_group import SimulatedDrives  # noqa: E402
from hybrid_description.ros_executor import PoolExecutor  # noqa: E402
from hybrid_interfaces.action import MoveLinear  # noqa: E402
from hybrid_interfaces.msg import MotionStatus  # noqa: E402
from hybrid_kinematics import load_robot  # noqa: E402

R = MoveLinear.Result
robot = load_robot()
E_HOME = robot.forward(robot.home_joints)
LINE_START = E_HOME.copy()
LINE_START[1, 3] -= 0.1
#: As in test_trajectory_server_actions (the planner's acceleration margin, the sim's time).
ACCELERATION_SCALING = 0.8
PERIOD = 0.02


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("trajectory_server_fault")
    domain = own_domain(53)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    driver = Epos2DriverNode(
        context=ctx,
        parameter_overrides=[
            Parameter("can_interface", Parameter.Type.STRING, "sim_socketcan"),
            Parameter("can_channel", Parameter.Type.STRING, f"trajfault-{os.getpid()}"),
            Parameter("heartbeat_timeout", Parameter.Type.DOUBLE, 1.0),
            Parameter("status_timeout", Parameter.Type.DOUBLE, 0.5),
            # the simulated drives power up unreferenced; ~/init homes them (method 35)
            Parameter("home_on_init", Parameter.Type.BOOL, True),
            Parameter("homing_method", Parameter.Type.INTEGER_ARRAY, [35]),  # at home
        ],
    )
    config = driver.build_config()
    sims = SimulatedDrives(
        "virtual",
        driver.get_parameter("can_channel").value,
        [a.node_id for a in config.axes],
        [a.scaling for a in config.axes],
        tuple(robot.home_joints),
        limits=[a.limits for a in config.axes],  # commissioned: limits, speeds, accelerations
    ).start()
    executor = PoolExecutor(num_threads=3, context=ctx)
    executor.add_node(driver)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    server = server_process(tmp, "-p", f"default_period:={PERIOD}")
    node = rclpy.create_node("trajectory_server_fault_client", context=ctx)
    client = ServerClient(node)
    try:
        client.wait_until_up(server)
        client.wait_for_server(server)
        assert call(node, client.init, Trigger.Request(), timeout=20.0).success
        yield client, sims, server
    finally:
        server.stop()
        client.close()
        node.destroy_node()
        executor.shutdown()
        driver.release_bus()
        driver.destroy_node()
        sims.close()
        rclpy.shutdown(context=ctx)
        thread.join(timeout=5)
        domain.undo()


def test_a_drive_fault_mid_motion_aborts_the_goal_with_the_drivers_reason(stack):
    client, sims, server = stack
    goal = linear_goal(LINE_START, velocity_scaling=0.3, acceleration_scaling=ACCELERATION_SCALING)

    def scenario():
        n = len(client.statuses)
        base = sims.drives[6].model.segments_completed
        run = client.send_goal(client.move_linear, goal)
        assert run.handle.accepted
        client.wait_for(lambda: run.progressed(0.1), 15.0, "motion under way")
        client.wait_for(
            lambda: sims.drives[6].model.segments_completed > base + 5 or run.progressed(1.0),
            5.0,
            "drive 6 interpolating",
        )
        if not run.result_future.done():
            sims.drives[6].inject_emcy(0x2310)  # over-current on wrist_3
        return n, client.wait_result(run, 15.0)

    n, run = client.retry_starved(scenario)
    assert run.status == ABORTED and run.result.error_code == R.DRIVER_FAULT, run.result.message
    fault = next(s for s in client.statuses[n:] if s.state == MotionStatus.FAULT)
    assert run.result.message == f"driver fault: {fault.reason}"
    assert "drive 6 (wrist_3)" in run.result.message and "0x2310" in run.result.message
    assert fault.trajectory_seq == run.result.trajectory_seq
    assert len(run.result.final_joint_state.position) == 7 and run.result.duration > 0.0


def test_a_goal_while_the_drives_are_in_fault_is_refused_with_the_reason(stack):
    client, sims, server = stack
    seqs = client.trajectory_seqs()
    started = time.monotonic()
    run = client.execute(client.move_linear, linear_goal(E_HOME))
    assert run.status == ABORTED and run.result.error_code == R.DRIVER_FAULT
    assert "in fault" in run.result.message and "~/recover" in run.result.message
    assert "0x2310" in run.result.message
    assert time.monotonic() - started < 5.0
    client.spin(0.2)
    assert client.trajectory_seqs() == seqs  # nothing was published


def test_after_recover_the_server_moves_again(stack):
    client, sims, server = stack
    assert call(client.node, client.recover, Trigger.Request(), timeout=20.0).success
    goal = linear_goal(E_HOME, acceleration_scaling=ACCELERATION_SCALING)
    try:
        run = client.retry_starved(lambda: client.execute(client.move_linear, goal))
    except Starved as exc:  # pragma: no cover - reported with its reason
        pytest.fail(f"the simulated drives kept losing time: {exc}")
    assert run.status == SUCCEEDED, run.result.message
    assert run.result.tool_position_error < 5e-4
    assert server.alive()

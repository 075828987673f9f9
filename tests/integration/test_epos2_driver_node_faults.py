"""Fault reporting through the ROS shell: the node and the simulated drives in this process
(so a fault can be injected), a client node on the same graph.

An EMCY during a motion: ~/motion_status says FAULT with the drive and the code, /diagnostics
marks that drive ERROR, no further PVT frame is sent, and ~/recover brings the drives back.
"""

import os
import threading
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from builtin_interfaces.msg import Duration  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from epos2_helpers import smooth_move  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402

from epos2_driver.driver_node import Epos2DriverNode  # noqa: E402
from epos2_driver.protocol.cia402 import State402  # noqa: E402
from epos2_sim.sim_group import SimulatedDrives  # noqa: E402
from hybrid_description.ros_executor import PoolExecutor  # noqa: E402
from hybrid_interfaces.msg import MotionStatus  # noqa: E402

HOME = (0.30, 0.31438193332314757, 0.30, 0.0, -0.5, 0.0, 0.0)


@pytest.fixture
def stack():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    channel = f"nodefault-{os.getpid()}-{time.monotonic_ns()}"
    node = Epos2DriverNode(
        context=ctx,
        parameter_overrides=[
            Parameter("can_interface", Parameter.Type.STRING, "sim_socketcan"),
            Parameter("can_channel", Parameter.Type.STRING, channel),
            Parameter("diagnostics_rate", Parameter.Type.DOUBLE, 10.0),
            Parameter("heartbeat_timeout", Parameter.Type.DOUBLE, 1.0),
            Parameter("status_timeout", Parameter.Type.DOUBLE, 0.5),
            # the simulated drives power up unreferenced; ~/init homes them (method 35)
            Parameter("home_on_init", Parameter.Type.BOOL, True),
            Parameter("homing_method", Parameter.Type.INTEGER_ARRAY, [35]),  # at home
        ],
    )
    config = node.build_config()
    sims = SimulatedDrives(
        "virtual",
        channel,
        [a.node_id for a in config.axes],
        [a.scaling for a in config.axes],
        HOME,
        limits=[a.limits for a in config.axes],  # commissioned: limits, speeds, accelerations
    ).start()
    client = rclpy.create_node("fault_test_client", context=ctx)
    executor = PoolExecutor(num_threads=3, context=ctx)
    executor.add_node(node)
    executor.add_node(client)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    yield node, client, sims
    executor.shutdown()
    node.release_bus()
    node.destroy_node()
    client.destroy_node()
    sims.close()
    rclpy.shutdown(context=ctx)
    thread.join(timeout=5)


def wait(predicate, timeout, what):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return
        time.sleep(0.01)
    pytest.fail(f"timed out waiting for {what}")


def test_emcy_reported_in_motion_status_and_diagnostics(stack):
    node, client, sims = stack
    latched = QoSProfile(
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    statuses, diags = [], []
    client.create_subscription(
        MotionStatus, "/epos2_driver/motion_status", statuses.append, latched
    )
    client.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 10)
    pub = client.create_publisher(JointTrajectory, "/epos2_driver/joint_trajectory", 10)
    init = client.create_client(Trigger, "/epos2_driver/init")
    recover = client.create_client(Trigger, "/epos2_driver/recover")
    assert init.wait_for_service(timeout_sec=10)
    res = init.call(Trigger.Request())
    assert res.success, res.message

    names, t, pos, vel = smooth_move(2.0, 10, home=HOME)
    msg = JointTrajectory()
    msg.joint_names = list(names)
    for ti, p, v in zip(t, pos, vel):
        pt = JointTrajectoryPoint(
            positions=[float(x) for x in p], velocities=[float(x) for x in v]
        )
        pt.time_from_start = Duration(sec=int(ti), nanosec=int(round((ti - int(ti)) * 1e9)))
        msg.points.append(pt)
    wait(lambda: pub.get_subscription_count() > 0, 5, "subscription")
    pub.publish(msg)
    wait(lambda: any(s.state == MotionStatus.MOVING for s in statuses), 5, "MOVING")
    # MOVING is published on acceptance; on a loaded machine the set-up (SDO writes, prefill)
    # may still run. Inject the fault once the drives interpolate, so that records were sent.
    wait(lambda: sims.drives[6].model.segments_completed > 5, 5, "drive 6 interpolating")
    sims.drives[6].inject_emcy(0x2310)  # over-current on wrist_3
    wait(lambda: any(s.state == MotionStatus.FAULT for s in statuses), 5, "FAULT")
    fault = next(s for s in statuses if s.state == MotionStatus.FAULT)
    assert fault.node_id == 6 and fault.joint == "wrist_3"
    assert "0x2310" in fault.reason and "all drives halted" in fault.reason
    assert 0 < fault.points_sent < fault.points_total

    diags.clear()
    wait(lambda: diags, 5, "/diagnostics")
    arr = diags[-1]
    drive = next(s for s in arr.status if "wrist_3 (node 6)" in s.name)
    assert drive.level == DiagnosticStatus.ERROR and "0x2310" in drive.message
    values = {kv.key: kv.value for kv in drive.values}
    assert "0x2310" in values["error_history"]
    overall = next(s for s in arr.status if s.name.endswith(": driver"))
    assert overall.level == DiagnosticStatus.ERROR

    # A stream while faulted is refused with the reason.
    n = len(statuses)
    pub.publish(msg)
    wait(lambda: any(s.state == MotionStatus.REJECTED for s in statuses[n:]), 5, "REJECTED")
    assert "recover" in next(s for s in statuses[n:] if s.state == MotionStatus.REJECTED).reason

    res = recover.call(Trigger.Request())
    assert res.success, res.message
    for sim in sims.drives.values():
        assert sim.model.state is State402.OPERATION_ENABLED
    assert statuses[-1].state == MotionStatus.IDLE

    # What ~/recover recovered from is cleared on /diagnostics: every entry OK again, the
    # EMCY gone from last_emcy and error_history, no drive marked lost.
    diags.clear()
    wait(lambda: len(diags) >= 2, 5, "/diagnostics after recover")
    arr = diags[-1]
    assert len(arr.status) == 8
    for entry in arr.status:
        assert entry.level == DiagnosticStatus.OK, (entry.name, entry.message)
    drive = next(s for s in arr.status if "wrist_3 (node 6)" in s.name)
    values = {kv.key: kv.value for kv in drive.values}
    assert values["last_emcy"] == "" and values["error_history"] == ""
    assert values["lost"] == "false"
    assert values["cia402_state"] == "OPERATION ENABLED"
    overall = next(s for s in arr.status if s.name == "/epos2_driver: driver")
    assert overall.message == "active"
    assert {kv.key: kv.value for kv in overall.values}["motion_reason"] == "recovered"

    # A new EMCY after the recovery is reported again (the history starts afresh).
    sims.drives[2].inject_emcy(0x4210)  # over-temperature on leg_b, outside any motion
    wait(lambda: statuses[-1].state == MotionStatus.FAULT, 5, "FAULT outside a motion")
    diags.clear()
    wait(lambda: diags, 5, "/diagnostics")
    drive = next(s for s in diags[-1].status if "leg_b (node 2)" in s.name)
    values = {kv.key: kv.value for kv in drive.values}
    assert drive.level == DiagnosticStatus.ERROR and values["error_history"] == "0x4210"
    wrist = next(s for s in diags[-1].status if "wrist_3 (node 6)" in s.name)
    assert {kv.key: kv.value for kv in wrist.values}["error_history"] == ""

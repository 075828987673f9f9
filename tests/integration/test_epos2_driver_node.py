"""The epos2_driver node, run by epos2_driver_sim (driver + seven simulated drives) in its own
process, driven from an rclpy client here: lifecycle services, the PVT stream, /joint_states,
/diagnostics, ~/motion_status, ~/init ~/home ~/halt ~/recover, the candump log, bad
trajectories. The lifecycle path (configure, activate by ~/change_state) does not home: the
first test homes through ~/home, as a user of a real robot would.
"""

import os
import sys
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from lifecycle_msgs.msg import Transition  # noqa: E402
from lifecycle_msgs.srv import ChangeState, GetState  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from hybrid_interfaces.msg import MotionStatus  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from epos2_helpers import smooth_move  # noqa: E402
from epos2_node_client import Spinner, starved, trajectory_message  # noqa: E402
from ros_helpers import NodeProcess, call  # noqa: E402

HOME = (0.30, 0.31438193332314757, 0.30, 0.0, -0.5, 0.0, 0.0)
NAMES = ["leg_a", "leg_b", "leg_c", "wrist_1", "wrist_2", "wrist_3", "tool_roll"]


class Client(Spinner):
    """Subscriptions and service clients of the test, spun on demand."""

    def __init__(self, node):
        self.node = node
        latched = QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self.statuses = []
        self.joint_states = []
        self.diagnostics = []
        node.create_subscription(
            MotionStatus, "/epos2_driver/motion_status", self.statuses.append, latched
        )
        node.create_subscription(JointState, "/joint_states", self.joint_states.append, 10)
        node.create_subscription(DiagnosticArray, "/diagnostics", self.diagnostics.append, 10)
        self.traj_pub = node.create_publisher(
            JointTrajectory, "/epos2_driver/joint_trajectory", 10
        )
        self.change = node.create_client(ChangeState, "/epos2_driver/change_state")
        self.get = node.create_client(GetState, "/epos2_driver/get_state")
        self.init = node.create_client(Trigger, "/epos2_driver/init")
        self.halt = node.create_client(Trigger, "/epos2_driver/halt")
        self.recover = node.create_client(Trigger, "/epos2_driver/recover")
        self.home = node.create_client(Trigger, "/epos2_driver/home")

    def state(self):
        return call(self.node, self.get, GetState.Request()).current_state.label

    def transition(self, transition_id):
        req = ChangeState.Request()
        req.transition.id = transition_id
        return call(self.node, self.change, req, timeout=20.0).success

    def send(self, names, times, positions, velocities):
        msg = trajectory_message(names, times, positions, velocities)
        n = len(self.statuses)
        self.traj_pub.publish(msg)
        return n

    def next_final_status(self, since, timeout=15.0):
        final = (
            MotionStatus.FINISHED,
            MotionStatus.FAULT,
            MotionStatus.REJECTED,
            MotionStatus.HALTED,
        )
        self.wait_for(
            lambda: any(s.state in final for s in self.statuses[since:]), timeout, "end of motion"
        )
        return next(s for s in self.statuses[since:] if s.state in final)


@pytest.fixture(scope="module")
def ros(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("epos2_node")
    log = tmp / "bus.log"
    rclpy.init()
    node = rclpy.create_node("epos2_node_test_client")
    proc = NodeProcess(
        "epos2_sim",
        "epos2_driver_sim",
        [
            "--ros-args",
            "-p",
            f"can_channel:=sim-{os.getpid()}",
            "-p",
            f"can_log:={log}",
            "-p",
            "joint_state_rate:=50.0",
            "-p",
            "diagnostics_rate:=5.0",
            # generous: the simulated drives share this loaded 2-core machine with the tests
            "-p",
            "heartbeat_timeout:=1.0",
            "-p",
            "status_timeout:=0.5",
        ],
        log_dir=tmp,
    )
    client = Client(node)
    if not client.change.wait_for_service(timeout_sec=30.0):
        out = proc.output()
        proc.stop()
        pytest.fail("epos2_driver_sim did not come up:\n" + out)
    yield client, proc, log
    proc.stop()
    node.destroy_node()
    rclpy.shutdown()


def _last_moving(v):
    """The velocities with the last point still moving (0.1 mm/s: 11 rpm on a leg)."""
    v = v.copy()
    v[-1] = 1e-4
    return v


def home_move(duration=0.9, home=HOME, sign=1.0):
    amp = sign * np.array((0.01, -0.01, 0.008, 0.2, 0.2, -0.3, 0.3))
    return smooth_move(duration, 10, home=home, amplitude=amp)


#: Runs of a motion that a starved simulator spoiled (epos2_node_client.STARVED).
ATTEMPTS = 3


def stream(client, move):
    """Send ``move`` (from its first point, t = 0) and return its final status.

    After a FAULT of the starved simulator the drives are recovered, taken back to the move's
    first point (a one-point trajectory at 1 s, from where they are) and the move is sent
    again, so that a loaded machine does not fail this module, whose tests share one node.
    """
    names, t, pos, vel = move
    for attempt in range(ATTEMPTS):
        status = client.next_final_status(client.send(names, t, pos, vel))
        if not (status.state == MotionStatus.FAULT and starved(status.reason)):
            return status
        print(f"attempt {attempt + 1}: the simulated drives lost time ({status.reason})")
        if attempt < ATTEMPTS - 1:
            assert call(client.node, client.recover, Trigger.Request(), timeout=20.0).success
            n = client.send(names, [1.0], pos[:1], np.zeros_like(pos[:1]))
            assert client.next_final_status(n).state == MotionStatus.FINISHED
    return status


def test_01_lifecycle_and_stream(ros):
    client, proc, log = ros
    assert client.state() == "unconfigured"
    n = client.send(*home_move())
    status = client.next_final_status(n, timeout=5.0)
    assert status.state == MotionStatus.REJECTED and "not active" in status.reason
    assert client.transition(Transition.TRANSITION_CONFIGURE), proc.output()
    assert client.state() == "inactive"
    n = client.send(*home_move())
    status = client.next_final_status(n, timeout=5.0)
    assert status.state == MotionStatus.REJECTED and "inactive" in status.reason
    assert client.transition(Transition.TRANSITION_ACTIVATE), proc.output()
    assert client.state() == "active"
    # the drives powered up unreferenced: no motion, and no /joint_states, until homed
    n = client.send(*home_move())
    status = client.next_final_status(n, timeout=5.0)
    assert status.state == MotionStatus.REJECTED and "not referenced" in status.reason
    assert "~/home" in status.reason and not client.joint_states
    res = call(client.node, client.home, Trigger.Request(), timeout=30.0)
    assert res.success and "homed leg_a, leg_b" in res.message, res.message
    client.wait_for(lambda: len(client.joint_states) > 3, 5.0, "/joint_states")
    js = client.joint_states[-1]
    assert list(js.name) == NAMES
    assert np.allclose(js.position, HOME, atol=1e-5)
    names, t, pos, vel = home_move()
    n = len(client.statuses)
    status = stream(client, (names, t, pos, vel))
    assert any(s.state == MotionStatus.MOVING for s in client.statuses[n:])
    assert status.state == MotionStatus.FINISHED, status.reason
    assert status.points_total == len(t) == status.points_sent
    client.spin(0.2)
    assert np.allclose(client.joint_states[-1].position, pos[-1], atol=2e-5), (
        "drives did not track the stream"
    )


def test_02_diagnostics_one_status_per_drive(ros):
    client, _, _ = ros
    client.diagnostics.clear()
    client.wait_for(lambda: client.diagnostics, 5.0, "/diagnostics")
    arr = client.diagnostics[-1]
    names = [s.name for s in arr.status]
    assert len(arr.status) == 8
    assert any("leg_a (node 1)" in n for n in names) and any(
        "tool_roll (node 7)" in n for n in names
    )
    drive = next(s for s in arr.status if "wrist_2 (node 5)" in s.name)
    values = {kv.key: kv.value for kv in drive.values}
    assert values["cia402_state"] == "OPERATION ENABLED"
    assert {"buffer_fill", "last_emcy", "error_history", "statusword", "heartbeat_age"} <= set(
        values
    )
    assert drive.level == DiagnosticStatus.OK


@pytest.mark.parametrize(
    "mutate, reason",
    [
        (lambda n, t, p, v: (n[:6] + ["elbow"], t, p, v), "elbow"),
        (lambda n, t, p, v: (n[:6], t, p[:, :6], v[:, :6]), "tool_roll"),
        (lambda n, t, p, v: (n[:6] + ["leg_a"], t, p, v), "leg_a"),
        (lambda n, t, p, v: (n, t[::-1].copy(), p, v), "time"),
        (
            lambda n, t, p, v: (n, t, p, _last_moving(v)),
            "end at rest",
        ),
        (
            lambda n, t, p, v: (
                n,
                t,
                np.where(np.arange(len(t))[:, None] == 5, p + [0.2, 0, 0, 0, 0, 0, 0], p),
                v,
            ),
            "leg_a",
        ),
        (lambda n, t, p, v: (n, t, p, v * 1e6), "velocity"),
    ],
    ids=[
        "unknown_name",
        "missing_joint",
        "duplicate_name",
        "non_increasing_times",
        "last_point_moving",
        "position_outside_limits",
        "velocity_overflow",
    ],
)
def test_03_bad_trajectory_rejected_whole_before_any_frame(ros, mutate, reason):
    client, _, log = ros
    names, t, pos, vel = mutate(*home_move(home=client.joint_states[-1].position))
    before = _pvt_frames(log)
    n = client.send(names, t, pos, vel)
    status = client.next_final_status(n, timeout=5.0)
    assert status.state == MotionStatus.REJECTED, status
    assert reason in status.reason, status.reason
    client.spin(0.2)
    assert _pvt_frames(log) == before, "a PVT frame went on the bus for a rejected trajectory"


def test_04_halt_and_recover_services(ros):
    client, _, _ = ros
    start = client.joint_states[-1].position
    n = client.send(*home_move(duration=3.0, home=start, sign=-1.0))
    client.wait_for(
        lambda: any(s.state == MotionStatus.MOVING for s in client.statuses[n:]), 5.0, "MOVING"
    )
    client.spin(0.3)
    res = call(client.node, client.halt, Trigger.Request())
    assert res.success, res.message
    status = client.next_final_status(n)
    assert status.state == MotionStatus.HALTED
    res = call(client.node, client.recover, Trigger.Request(), timeout=20.0)
    assert res.success, res.message
    client.spin(0.5)
    assert stream(client, home_move(home=client.joint_states[-1].position)).state == (
        MotionStatus.FINISHED
    )


def test_05_can_log_is_candump_format_with_both_directions(ros):
    _, _, log = ros
    lines = [line for line in Path(log).read_text().splitlines() if line.strip()]
    assert lines, "the can_log file is empty"
    first = lines[0].split()
    assert first[0].startswith("(") and first[0].endswith(")") and "#" in first[2]
    ids = {int(line.split()[2].split("#")[0], 16) for line in lines}
    assert 0x000 in ids, "NMT frames (sent by the driver) missing"
    assert any(0x601 <= i <= 0x607 for i in ids), "SDO requests (sent) missing"
    assert any(0x581 <= i <= 0x587 for i in ids), "SDO responses (received) missing"
    assert any(0x201 <= i <= 0x207 for i in ids), "PVT RPDOs (sent) missing"
    assert any(0x181 <= i <= 0x187 for i in ids), "status TPDOs (received) missing"


def test_06_deactivate_cleanup_and_init_service(ros):
    client, proc, _ = ros
    assert client.transition(Transition.TRANSITION_DEACTIVATE)
    assert client.state() == "inactive"
    assert client.transition(Transition.TRANSITION_CLEANUP)
    assert client.state() == "unconfigured"
    res = call(client.node, client.init, Trigger.Request(), timeout=20.0)
    assert res.success, res.message
    assert client.state() == "active"
    assert proc.alive()


def _pvt_frames(log):
    try:
        text = Path(log).read_text()
    except FileNotFoundError:
        return 0
    pvt_ids = {f"{0x200 + i:03X}" for i in range(1, 8)}
    return sum(
        1 for line in text.splitlines() if len(line.split()) > 2 and line.split()[2][:3] in pvt_ids
    )


def test_configure_without_vcan_says_how_to_create_it(tmp_path):
    """The real driver on socketcan:vcan0 of a kernel without CAN: configure fails with the fix."""
    import socket

    try:
        s = socket.socket(socket.PF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
        s.close()
        pytest.skip("this machine has SocketCAN; the missing-interface message is not reachable")
    except (OSError, AttributeError):
        pass
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("epos2_vcan_test_client", context=ctx)
    proc = NodeProcess(
        "epos2_driver",
        "epos2_driver",
        ["--ros-args", "-r", "__node:=epos2_driver", "-r", "__ns:=/vcantest"],
        log_dir=tmp_path,
    )
    try:
        init = node.create_client(Trigger, "/vcantest/epos2_driver/init")
        assert init.wait_for_service(timeout_sec=30.0), proc.output()
        executor = rclpy.executors.SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        future = init.call_async(Trigger.Request())
        executor.spin_until_future_complete(future, timeout_sec=20.0)
        res = future.result()
        assert not res.success
        assert "ip link add dev vcan0 type vcan" in res.message and "virtual" in res.message
        assert proc.alive(), "a configure failure must not kill the node"
    finally:
        proc.stop()
        node.destroy_node()
        rclpy.shutdown(context=ctx)

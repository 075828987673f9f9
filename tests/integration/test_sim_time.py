"""Sim time, through the installed executables (docs/user-guide.md, "Sim time").

The drives run on wall time: the nodes that command them (epos2_driver, epos2_driver_sim,
trajectory_server) refuse ``use_sim_time:=true`` at start-up with exit code 2 and one line
saying why and what to do, and the driver refuses a later ``ros2 param set`` of it. The
nodes that only observe take it: urdf_joint_state_publisher under ``bag_play --clock``
publishes every replayed state with its bag stamp while its clock follows the bag's
``/clock``; ik_server (stateless) serves with it. (bag_record's sim time:
tests/hybrid_bringup/test_bag_record_play.py.)
"""

import subprocess
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from builtin_interfaces.msg import Time as TimeMsg  # noqa: E402
from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterType  # noqa: E402
from rcl_interfaces.msg import ParameterValue as Value  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from ros_helpers import NodeProcess, call, executable, share  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from hybrid_bringup.bags import BagWriter  # noqa: E402
from hybrid_description.ros_parameters import SIM_TIME_REFUSAL  # noqa: E402
from hybrid_interfaces.srv import ComputeFK  # noqa: E402
from hybrid_kinematics import JOINT_NAMES, load_robot  # noqa: E402

ROBOT_YAML = str(share("hybrid_description") / "config" / "robot.yaml")
COMMAND_PATH = [
    ("epos2_driver", "epos2_driver"),
    ("epos2_sim", "epos2_driver_sim"),
    ("hybrid_trajectory", "trajectory_server"),
]
NS = "/simtime"
BAG_T0 = 1000  # s: the replayed states' bag time, far from today's wall time
N, PERIOD_NS = 20, 50_000_000  # states in the bag, 20 Hz


def refusal_line(done, exe):
    assert done.returncode == 2, done.stdout + done.stderr
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith(f"{exe}: error: ") and SIM_TIME_REFUSAL in lines[0], lines[0]
    assert "Traceback" not in done.stdout + done.stderr
    return lines[0]


@pytest.mark.parametrize("package, exe", COMMAND_PATH)
def test_a_node_that_commands_the_drives_refuses_sim_time_with_exit_code_2(package, exe):
    done = subprocess.run(
        [str(executable(package, exe)), "--ros-args", "-p", "use_sim_time:=true"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    refusal_line(done, exe)


def test_sim_time_from_a_parameter_file_is_refused_too(tmp_path):
    params = tmp_path / "sim.yaml"
    params.write_text("/**:\n  ros__parameters:\n    use_sim_time: true\n")
    done = subprocess.run(
        [str(executable("epos2_driver", "epos2_driver")), "--ros-args", "--params-file", params],
        capture_output=True,
        text=True,
        timeout=60,
    )
    refusal_line(done, "epos2_driver")


class Client:
    def __init__(self, name):
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node(name, context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)

    def spin_until(self, predicate, timeout, what, *procs):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)
            if predicate():
                return
        pytest.fail(f"timed out waiting for {what}:\n" + "\n".join(p.output() for p in procs))

    def set_use_sim_time(self, fqn, value, proc):
        client = self.node.create_client(SetParameters, f"{fqn}/set_parameters")
        assert client.wait_for_service(timeout_sec=30.0), proc.output()
        param = Parameter(
            name="use_sim_time", value=Value(type=ParameterType.PARAMETER_BOOL, bool_value=value)
        )
        result = call(self.node, client, SetParameters.Request(parameters=[param]), 10.0, 3)
        return result.results[0]

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)


@pytest.fixture
def client():
    c = Client("sim_time_test_client")
    yield c
    c.close()


def test_the_driver_refuses_a_later_set_of_use_sim_time(client, tmp_path):
    proc = NodeProcess(
        "epos2_driver", "epos2_driver", ["--ros-args", "-r", f"__ns:={NS}"], log_dir=tmp_path
    )
    try:
        result = client.set_use_sim_time(f"{NS}/epos2_driver", True, proc)
        assert not result.successful and result.reason == SIM_TIME_REFUSAL
        assert client.set_use_sim_time(f"{NS}/epos2_driver", False, proc).successful
        assert proc.alive(), proc.output()
    finally:
        proc.stop()


def write_bag(path):
    """N actuated joint states at the robot's home, bag time BAG_T0 s on, 20 Hz."""
    home = [float(v) for v in load_robot().home_joints]
    stamps = []
    with BagWriter(path) as bag:
        bag.add_topic(f"{NS}/joint_states", "sensor_msgs/msg/JointState")
        for i in range(N):
            ns = BAG_T0 * 1_000_000_000 + i * PERIOD_NS
            msg = JointState(name=list(JOINT_NAMES), position=home)
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
            bag.write(f"{NS}/joint_states", serialize_message(msg), ns)
            stamps.append(ns)
    return stamps


def test_an_observer_on_sim_time_follows_a_bag_replayed_with_clock(client, tmp_path):
    stamps = write_bag(tmp_path / "bag")
    node = client.node
    received, events = [], []
    node.create_subscription(JointState, f"{NS}/urdf_joint_states", received.append, 100)
    node.create_subscription(ParameterEvent, "/parameter_events", events.append, 100)
    publisher = NodeProcess(
        "hybrid_kinematics",
        "urdf_joint_state_publisher",
        ["--ros-args", "-r", f"__ns:={NS}", "--params-file", ROBOT_YAML]
        + ["-p", "use_sim_time:=true"],
        log_dir=tmp_path,
    )
    player = None
    try:
        out_topic = f"{NS}/urdf_joint_states"
        client.spin_until(lambda: node.count_publishers(out_topic) > 0, 30.0, "it", publisher)
        player = NodeProcess(
            "hybrid_bringup",
            "bag_play",
            [str(tmp_path / "bag"), "--clock", "--wait-for-subscribers", "30"],
            log_dir=tmp_path,
        )
        client.spin_until(lambda: len(received) == N, 30.0, "all states", publisher, player)
        client.spin_until(lambda: not player.alive(), 30.0, "the end of the replay", player)
        assert player.wait(1.0) == 0, player.output()
        # one output per replayed state, stamped in bag time (the input's stamp)
        got = [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for m in received]
        assert got == stamps
        assert all(len(m.name) == 8 for m in received)
        # its clock is the bag's: a parameter event it publishes is stamped with it
        fqn = f"{NS}/urdf_joint_state_publisher"
        assert client.set_use_sim_time(fqn, True, publisher).successful
        client.spin_until(lambda: any(e.node == fqn for e in events), 10.0, "event", publisher)
        stamp = next(e.stamp for e in events if e.node == fqn)
        assert BAG_T0 <= stamp.sec <= BAG_T0 + 2, stamp
        assert publisher.alive() and "[WARN]" not in publisher.output(), publisher.output()
    finally:
        if player is not None:
            player.stop()
        publisher.stop()


def test_the_stateless_ik_server_serves_on_sim_time(client, tmp_path):
    node = client.node
    clock = node.create_publisher(Clock, "/clock", 10)
    fk = node.create_client(ComputeFK, f"{NS}/ik_server/compute_fk")
    home = [float(v) for v in load_robot().home_joints]
    request = ComputeFK.Request(joint_state=JointState(name=list(JOINT_NAMES), position=home))
    proc = NodeProcess(
        "hybrid_kinematics",
        "ik_server",
        ["--ros-args", "-r", f"__ns:={NS}", "-p", "use_sim_time:=true"],
        log_dir=tmp_path,
    )
    try:
        assert fk.wait_for_service(timeout_sec=30.0), proc.output()
        deadline = time.monotonic() + 30.0
        while True:  # until its clock has the test's /clock (the first may precede the match)
            clock.publish(Clock(clock=TimeMsg(sec=BAG_T0)))
            response = call(node, fk, request, timeout=10.0, attempts=3)
            assert response.error_code == ComputeFK.Response.SUCCESS, response.message
            if response.tool_pose.header.stamp.sec == BAG_T0 or time.monotonic() > deadline:
                break
        assert response.tool_pose.header.stamp.sec == BAG_T0, "stamped in sim time"
        assert proc.alive() and "[WARN]" not in proc.output(), proc.output()
    finally:
        proc.stop()

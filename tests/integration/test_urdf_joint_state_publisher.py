"""urdf_joint_state_publisher under a namespace: actuated joint states in, the URDF's out.

A client publishes the seven actuated joints on ``/robot1/joint_states`` (what the drives
report) and reads ``/robot1/urdf_joint_states``, what robot_state_publisher would draw.
"""

import time
import xml.etree.ElementTree as ET

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from builtin_interfaces.msg import Time  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from ros_helpers import NodeProcess, share  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from hybrid_kinematics import JOINT_NAMES, load_robot  # noqa: E402

ROBOT = load_robot()
WARNING_PERIOD = 2.0  # s, the node's warning_period in this test
ROBOT_YAML = str(share("hybrid_description") / "config" / "robot.yaml")


def installed_urdf_movable_joints():
    root = ET.parse(share("hybrid_description") / "urdf" / "hybrid_robot.urdf").getroot()
    return [j.get("name") for j in root.iter("joint") if j.get("type") != "fixed"]


def configurations(n, seed=7):
    """Home, then n - 1 joint vectors inside every limit."""
    rng = np.random.default_rng(seed)
    out = [ROBOT.home_joints]
    while len(out) < n:
        platform = (rng.uniform(1.2, 2.0), rng.uniform(-0.4, 0.4), rng.uniform(0.26, 0.37))
        legs = ROBOT.exechon.leg_lengths(*platform)
        q = np.array([*legs, *rng.uniform(ROBOT.lower[3:], ROBOT.upper[3:])])
        if not ROBOT.check_limits(q, platform=platform):
            out.append(q)
    return out


class Graph:
    """A client node: publisher of actuated states, recorder of URDF states per topic."""

    def __init__(self, ctx):
        self.node = rclpy.create_node("urdf_state_test_client", context=ctx)
        self.pub = self.node.create_publisher(JointState, "/robot1/joint_states", 10)
        self.received = {"/robot1/urdf_joint_states": [], "/urdf_joint_states": []}
        for topic, box in self.received.items():
            self.node.create_subscription(JointState, topic, box.append, 100)
        self.executor = SingleThreadedExecutor(context=ctx)
        self.executor.add_node(self.node)

    def spin_for(self, seconds, until=lambda: False):
        end = time.monotonic() + seconds
        while time.monotonic() < end and not until():
            self.executor.spin_once(timeout_sec=0.02)

    def publish(self, q, stamp_sec, names=JOINT_NAMES, extra=True):
        msg = JointState()
        msg.header.stamp = Time(sec=stamp_sec, nanosec=123)
        order = list(reversed(range(len(names))))  # any order
        msg.name = [names[n] for n in order] + (["gripper_finger"] if extra else [])
        msg.position = [float(q[n]) for n in order] + ([0.02] if extra else [])
        self.pub.publish(msg)

    def by_stamp(self):
        return {m.header.stamp.sec: m for m in self.received["/robot1/urdf_joint_states"]}


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = NodeProcess(
        "hybrid_kinematics",
        "urdf_joint_state_publisher",
        [
            "--ros-args",
            "-r",
            "__ns:=/robot1",
            "--params-file",
            ROBOT_YAML,
            "-p",
            f"warning_period:={WARNING_PERIOD}",
        ],
        log_dir=tmp_path_factory.mktemp("urdf_state"),
    )
    g = Graph(ctx)
    g.node_process = node
    # Discovery both ways before the first message.
    sub = next(s for s in g.node.subscriptions if s.topic_name == "/robot1/urdf_joint_states")
    g.spin_for(
        30.0, until=lambda: g.pub.get_subscription_count() > 0 and sub.get_publisher_count() > 0
    )
    assert g.pub.get_subscription_count() > 0, node.output()
    yield g
    node.stop()
    g.executor.shutdown()
    g.node.destroy_node()
    rclpy.shutdown(context=ctx)


def test_publishes_every_urdf_joint_with_the_library_values_and_the_input_stamp(graph):
    for box in graph.received.values():  # pytest's rerun of this test starts afresh
        box.clear()
    qs = configurations(25)
    for k, q in enumerate(qs):
        graph.publish(q, stamp_sec=1000 + k)
        graph.spin_for(0.05)  # 20 Hz: a node's subscription queue (depth 10) never overflows
    graph.spin_for(15.0, until=lambda: len(graph.by_stamp()) >= len(qs))
    got = graph.by_stamp()
    assert sorted(got) == [1000 + k for k in range(len(qs))], graph.node_process.output()
    movable = installed_urdf_movable_joints()
    for k, q in enumerate(qs):
        msg = got[1000 + k]
        assert msg.header.stamp.nanosec == 123
        assert sorted(msg.name) == sorted(movable) and len(msg.name) == len(movable)
        expected = ROBOT.urdf_joint_positions(q)
        assert np.allclose(msg.position, [expected[n] for n in msg.name], atol=1e-9), k
    # One output per input: no more, and nothing on the global topic.
    assert len(graph.received["/robot1/urdf_joint_states"]) == len(qs)
    assert graph.received["/urdf_joint_states"] == []


def test_a_state_without_solution_is_not_published_and_warned_throttled(graph):
    negative_leg = [-0.3, 0.3144, 0.30, 0.0, -0.5, 0.0, 0.0]
    no_assembly = [0.10, 0.30, 0.60, 0.0, -0.5, 0.0, 0.0]
    home = ROBOT.home_joints
    before = len(graph.received["/robot1/urdf_joint_states"])
    sequence = [(2000, home), (2001, negative_leg), (2002, no_assembly), (2003, home)]
    for stamp, q in sequence:
        graph.publish(q, stamp_sec=stamp)
    graph.spin_for(10.0, until=lambda: {2000, 2003} <= set(graph.by_stamp()))
    time.sleep(WARNING_PERIOD + 0.5)
    graph.publish(no_assembly, stamp_sec=2004)
    graph.publish(home, stamp_sec=2005)
    graph.spin_for(10.0, until=lambda: 2005 in graph.by_stamp())
    graph.spin_for(0.5)
    got = graph.by_stamp()
    assert {2000, 2003, 2005} <= set(got), graph.node_process.output()
    assert not {2001, 2002, 2004} & set(got)
    assert len(graph.received["/robot1/urdf_joint_states"]) == before + 3
    warnings = [line for line in graph.node_process.output().splitlines() if "[WARN]" in line]
    # 2002 comes within warning_period of 2001: not warned; 2004 after it: warned.
    assert len(warnings) == 2, warnings
    assert "joint state of stamp 2001.000000123 not published" in warnings[0]
    assert "leg_a = -0.3 m" in warnings[0]
    assert "joint state of stamp 2004.000000123 not published" in warnings[1]
    assert "no platform pose of working mode" in warnings[1]
    assert graph.node_process.alive()


def test_a_state_missing_a_joint_is_not_published(graph):
    before = len(graph.received["/robot1/urdf_joint_states"])
    graph.publish(ROBOT.home_joints, stamp_sec=4000, names=JOINT_NAMES[:6], extra=False)
    graph.publish(ROBOT.home_joints, stamp_sec=4001)
    graph.spin_for(10.0, until=lambda: 4001 in graph.by_stamp())
    assert 4001 in graph.by_stamp() and 4000 not in graph.by_stamp()
    assert len(graph.received["/robot1/urdf_joint_states"]) == before + 1

"""A second driver on the same topics (e.g. a second stack in one ROS domain), through DDS:
the installed epos2_driver warns once, naming the other node, about a node that publishes
its ~/motion_status, a node that takes its ~/joint_trajectory and publishes a motion status
of its own (another driver), and a second node of its name; not about a node that only
subscribes to its trajectories (a recorder).
"""

import re
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from ros_helpers import NodeProcess  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from hybrid_interfaces.msg import MotionStatus  # noqa: E402

NS = "/graph"
DRIVER = f"{NS}/epos2_driver"
STATUS, TRAJECTORY = f"{DRIVER}/motion_status", f"{DRIVER}/joint_trajectory"
LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


def driver(tmp_path):
    return NodeProcess(
        "epos2_driver", "epos2_driver", ["--ros-args", "-r", f"__ns:={NS}"], log_dir=tmp_path
    )


@pytest.fixture
def ctx():
    context = rclpy.Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    yield context, executor
    executor.shutdown()
    rclpy.shutdown(context=context)


def warnings(proc):
    return [line for line in proc.output().splitlines() if line.startswith("[WARN]")]


def wait_for_warning(executor, proc, pattern, timeout=30.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
        if any(re.search(pattern, line) for line in warnings(proc)):
            return
    pytest.fail(f"no warning {pattern!r}:\n{proc.output()}")


def test_the_driver_warns_once_about_each_other_driver_on_its_topics(ctx, tmp_path):
    context, executor = ctx
    first = driver(tmp_path)
    second = None
    try:
        # a node that publishes the driver's motion status
        intruder = rclpy.create_node("status_intruder", context=context)
        intruder.create_publisher(MotionStatus, STATUS, LATCHED)
        # a recorder: it takes the trajectories, publishes no motion status
        recorder = rclpy.create_node("recorder_like", context=context)
        recorder.create_subscription(JointTrajectory, TRAJECTORY, lambda m: None, 10)
        for node in (intruder, recorder):
            executor.add_node(node)
        wait_for_warning(
            executor, first, rf"\]: /status_intruder also publishes {STATUS}: statuses mix$"
        )
        # another driver: takes the trajectories and publishes a motion status of its own
        other = rclpy.create_node("other_driver", context=context)
        other.create_subscription(JointTrajectory, TRAJECTORY, lambda m: None, 10)
        other.create_publisher(MotionStatus, "/other_driver/motion_status", LATCHED)
        executor.add_node(other)
        wait_for_warning(
            executor,
            first,
            rf"\]: another driver, /other_driver, takes {TRAJECTORY} too$",
        )
        # a second stack's driver: the same name
        second = driver(tmp_path)
        same = rf"\]: a second {DRIVER} is on the graph \(another stack in this ROS domain\?\)$"
        wait_for_warning(executor, first, same)
        wait_for_warning(executor, second, same)
        lines = warnings(first)
        # once each, though the check ran again since (the later warnings came later)
        assert len(lines) == 3, first.output()
        assert not any("recorder_like" in line for line in lines)
        assert all(len(line) <= 160 for line in lines), lines
    finally:
        for proc in (first, second):
            if proc is not None:
                proc.stop()

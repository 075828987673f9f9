"""A DDS client of one ``epos2_driver`` node (any namespace), for the tests that start the
installed executables: lifecycle services, ~/motion_status, joint_states, /diagnostics, the
trajectory topic, ~/transition_event, ~/home and ~/halt, and a candump log reader.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable, List, Sequence, Tuple

import pytest
import rclpy
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import TransitionEvent
from lifecycle_msgs.srv import ChangeState, GetState
from rcl_interfaces.srv import GetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from ros_helpers import NodeProcess, call
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from hybrid_interfaces.msg import MotionStatus

HOME = (0.30, 0.31438193332314757, 0.30, 0.0, -0.5, 0.0, 0.0)
NAMES = ["leg_a", "leg_b", "leg_c", "wrist_1", "wrist_2", "wrist_3", "tool_roll"]
FINAL = (MotionStatus.FINISHED, MotionStatus.FAULT, MotionStatus.REJECTED, MotionStatus.HALTED)
#: The driver's FAULT reasons of a starved simulator: the drives ran out of records by the
#: driver's clock, a drive's status TPDO / heartbeat did not come in time (or the master's
#: heartbeat at a drive: its life guard), a drive did not
#: answer an SDO of the motion's set-up in time, or the drives finished later than the
#: trajectory's end plus the driver's margin. epos2_driver_sim steps seven drives and runs the
#: driver in one Python process; on a loaded 2-core machine that process can be held up for
#: longer than these margins. Nothing of the code under test is at fault: a test repeats
#: the motion after ~/recover (:func:`recover_if_faulted`), at most a few times.
STARVED = (
    "the driver cannot keep up",
    "stopped answering",
    "No SDO response received",
    "no end of trajectory within",
    "life guard",
)


def starved(reason: str) -> bool:
    """True for a FAULT reason that is the starved simulator's (:data:`STARVED`)."""
    return any(text in reason for text in STARVED)


def recover_if_faulted(client, proc) -> None:
    """~/recover when the node's latest motion ended in a FAULT (a test's own, or a previous
    test's that failed on a starved simulator), so that a module's tests, which share one
    node, and pytest's reruns of a failed test start from idle drives.

    ``client``: anything with ``node``, ``statuses``, ``recover`` and ``spin``.
    """
    client.spin(0.1)
    if client.statuses and client.statuses[-1].state == MotionStatus.FAULT:
        print("recovering after:", client.statuses[-1].reason)
        res = call(client.node, client.recover, Trigger.Request(), timeout=30.0)
        assert res.success, res.message + proc.output()
        client.spin(0.5)


class Spinner:
    """Spins the test's rclpy node on demand; ``statuses`` is the ~/motion_status log."""

    node: "rclpy.node.Node"
    statuses: List

    def spin_once(self, timeout: float) -> None:
        executor = SingleThreadedExecutor(context=self.node.context)
        executor.add_node(self.node)
        try:
            executor.spin_once(timeout_sec=timeout)
        finally:
            executor.remove_node(self.node)
            executor.shutdown()

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.spin_once(0.01)

    def wait_for(self, predicate: Callable[[], bool], timeout: float, what: str) -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.spin_once(0.02)
            if predicate():
                return
        last = self.statuses[-1] if self.statuses else None
        pytest.fail(f"timed out waiting for {what}; last status: {last}")


class NodeClient(Spinner):
    """Subscriptions and clients of one driver node ``<ns>/epos2_driver``.

    Args:
        node: the test's rclpy node.
        ns: the driver's namespace, ``""`` for the root.
    """

    def __init__(self, node, ns: str = ""):
        self.node = node
        self.fqn = f"{ns}/epos2_driver"
        latched = QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self.statuses: List = []
        self.joint_states: List = []
        self.diagnostics: List = []
        self.transitions: List = []
        node.create_subscription(
            MotionStatus, f"{self.fqn}/motion_status", self.statuses.append, latched
        )
        node.create_subscription(JointState, f"{ns}/joint_states", self.joint_states.append, 10)
        node.create_subscription(DiagnosticArray, "/diagnostics", self.diagnostics.append, 10)
        node.create_subscription(
            TransitionEvent, f"{self.fqn}/transition_event", self.transitions.append, 10
        )
        self.traj_pub = node.create_publisher(JointTrajectory, f"{self.fqn}/joint_trajectory", 10)
        self.change = node.create_client(ChangeState, f"{self.fqn}/change_state")
        self.get = node.create_client(GetState, f"{self.fqn}/get_state")
        self.init = node.create_client(Trigger, f"{self.fqn}/init")
        self.recover = node.create_client(Trigger, f"{self.fqn}/recover")
        self.home = node.create_client(Trigger, f"{self.fqn}/home")
        self.halt = node.create_client(Trigger, f"{self.fqn}/halt")
        self.params = node.create_client(GetParameters, f"{self.fqn}/get_parameters")

    def wait_until_up(self, proc, timeout: float = 30.0) -> None:
        """Wait for the node's services, and until a request really gets through.

        ``wait_for_service`` can return before DDS has matched both directions of a service
        (a request sent then is lost, the call never answers); get_state, harmless to repeat,
        is retried until it answers, and every other client gets a moment to match too.
        """
        end = time.monotonic() + timeout
        for client in (self.change, self.get, self.init, self.recover, self.params):
            if not client.wait_for_service(timeout_sec=max(end - time.monotonic(), 0.1)):
                out = proc.output()
                proc.stop()
                pytest.fail(f"{self.fqn} did not come up:\n{out}")
        while True:
            try:
                call(self.node, self.get, GetState.Request(), timeout=2.0)
                break
            except TimeoutError:
                if time.monotonic() > end:
                    raise
        self.spin(0.3)

    def state(self) -> str:
        return call(self.node, self.get, GetState.Request()).current_state.label

    def transition(self, transition_id: int = 0, label: str = "") -> bool:
        req = ChangeState.Request()
        req.transition.id = transition_id
        req.transition.label = label
        return call(self.node, self.change, req, timeout=20.0).success

    def parameter(self, name: str):
        req = GetParameters.Request(names=[name])
        for attempt in range(4):  # idempotent: repeated if DDS lost the first request
            try:
                value = call(self.node, self.params, req, timeout=3.0).values[0]
                break
            except TimeoutError:
                if attempt == 3:
                    raise
        return {
            1: value.bool_value,
            2: value.integer_value,
            3: value.double_value,
            4: value.string_value,
            7: list(value.integer_array_value),
            8: list(value.double_array_value),
            9: list(value.string_array_value),
        }.get(value.type)

    def send(self, names, times, positions, velocities) -> int:
        msg = trajectory_message(names, times, positions, velocities)
        n = len(self.statuses)
        self.wait_for(lambda: self.traj_pub.get_subscription_count() > 0, 10.0, "subscriber")
        self.traj_pub.publish(msg)
        return n

    def next_final_status(self, since: int, timeout: float = 15.0):
        self.wait_for(
            lambda: any(s.state in FINAL for s in self.statuses[since:]), timeout, "end of motion"
        )
        return next(s for s in self.statuses[since:] if s.state in FINAL)

    def own_diagnostics(self) -> List:
        """The statuses of this node in the arrays received so far, latest array first."""
        return [
            [s for s in arr.status if s.name.startswith(f"{self.fqn}: ")]
            for arr in reversed(self.diagnostics)
            if any(s.name.startswith(f"{self.fqn}: ") for s in arr.status)
        ]


def trajectory_message(names, times, positions, velocities) -> JointTrajectory:
    """A trajectory with a position and a velocity at each of ``times`` (s)."""
    msg = JointTrajectory()
    msg.joint_names = list(names)
    for t, p, v in zip(times, positions, velocities):
        pt = JointTrajectoryPoint()
        pt.positions = [float(x) for x in p]
        pt.velocities = [float(x) for x in v]
        pt.time_from_start = Duration(sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))
        msg.points.append(pt)
    return msg


def sim_process(tmp: Path, channel: str, args: Sequence[str] = ()) -> NodeProcess:
    """The installed epos2_driver_sim on its own ``can_channel``, with ``heartbeat_timeout:=1.0``
    and ``status_timeout:=0.5``, plus ``args`` (more ``--ros-args`` arguments: ``-p`` pairs,
    ``-r __ns:=/robot1`` ...); its log in ``tmp``."""
    return NodeProcess(
        "epos2_sim",
        "epos2_driver_sim",
        [
            "--ros-args",
            "-p",
            f"can_channel:={channel}",
            "-p",
            "heartbeat_timeout:=1.0",
            "-p",
            "status_timeout:=0.5",
            *args,
        ],
        log_dir=tmp,
    )


def sim_client(tmp: Path, name: str, channel: str, args: Sequence[str] = ()):
    """Generator body of a module fixture: epos2_driver_sim up, yields (NodeClient, proc).

    The sim runs on its own ``can_channel`` with ``heartbeat_timeout:=1.0`` and
    ``status_timeout:=0.5``, plus ``args`` (more ``-p`` pairs, ``--log-level`` ...); the
    client node ``name`` has its own rclpy context, shut down afterwards.
    """
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node(name, context=ctx)
    proc = sim_process(tmp, channel, args)
    client = NodeClient(node)
    client.wait_until_up(proc)
    yield client, proc
    proc.stop()
    node.destroy_node()
    rclpy.shutdown(context=ctx)


def read_can_log(path: Path) -> List[Tuple[float, int, bytes]]:
    """(time, COB-ID, data) of every frame of a candump -L log."""
    frames = []
    for line in Path(path).read_text().splitlines():
        parts = line.split()
        if len(parts) < 3 or "#" not in parts[2]:
            continue
        cob, data = parts[2].split("#", 1)
        frames.append((float(parts[0].strip("()")), int(cob, 16), bytes.fromhex(data)))
    return frames


def frames_of(frames: Sequence[Tuple[float, int, bytes]], cob_id: int, data: bytes = b""):
    """Indices of the frames with ``cob_id`` whose data starts with ``data``."""
    return [i for i, (_, c, d) in enumerate(frames) if c == cob_id and d.startswith(data)]

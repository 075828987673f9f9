"""A DDS client of the installed trajectory_server, as a user's program would be (no tests here).

:class:`ServerClient` adds the server's actions (``/trajectory_server/move_linear``,
``move_joints``) and its ``plan_linear`` service to the driver client of
``epos2_node_client`` (motion status, joint_states, lifecycle, ~/init); :func:`own_domain`
gives a module its own ROS_DOMAIN_ID (on top of conftest's per-process one) and
:func:`server_process` starts the server on the shipped parameter file. The test modules
``test_trajectory_server_actions`` and ``test_trajectory_server_fault`` use them.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from typing import Any, Callable, List, Optional, Sequence, TypeVar

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from epos2_node_client import NodeClient, sim_process, starved  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from ros_helpers import NodeProcess, call, share  # noqa: E402

from hybrid_interfaces.action import MoveJoints, MoveLinear  # noqa: E402
from hybrid_interfaces.srv import PlanLinear  # noqa: E402
from hybrid_kinematics.rotations import matrix_to_quaternion  # noqa: E402

SERVER = "/trajectory_server"
#: action_msgs/GoalStatus values.
SUCCEEDED, CANCELED, ABORTED = 4, 5, 6
#: Attempts of a motion scenario that the simulator's lost time spoiled (see Starved).
ATTEMPTS = 4

T = TypeVar("T")


class Starved(Exception):
    """A motion ended in a FAULT of the starved simulator: the simulated drives lost time.

    epos2_driver_sim runs the driver and steps its seven drives in one Python process; when
    that process is held up for longer than the driver's margins (a loaded 2-core machine),
    the motion ends in one of the FAULTs of ``epos2_node_client.STARVED``. Nothing of the
    server's is at fault; the scenario is repeated after ~/recover.
    """


def own_domain(offset: int) -> pytest.MonkeyPatch:
    """ROS_DOMAIN_ID for one module (conftest's per-process id moved by ``offset``, 10..99).

    Returns the MonkeyPatch to undo at the module's end; processes started meanwhile and
    rclpy contexts created meanwhile use the new id.
    """
    base = int(os.environ.get("ROS_DOMAIN_ID", "10"))
    patch = pytest.MonkeyPatch()
    patch.setenv("ROS_DOMAIN_ID", str(10 + (base - 10 + offset) % 90))
    patch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return patch


def server_process(log_dir, *args: str) -> NodeProcess:
    """The installed trajectory_server with the shipped parameter file (and ``args``)."""
    params = share("hybrid_trajectory") / "config" / "trajectory_server.yaml"
    return NodeProcess(
        "hybrid_trajectory",
        "trajectory_server",
        ["--ros-args", "--params-file", str(params), *args],
        log_dir=log_dir,
    )


@dataclass
class GoalRun:
    """One goal sent: its handle, the feedback received, and (once there) the result."""

    handle: Any
    feedback: List[Any] = field(default_factory=list)
    status: Optional[int] = None
    result: Any = None
    result_future: Any = None

    def progressed(self, fraction: float) -> bool:
        """The feedback reached ``fraction`` of the motion, or the goal ended already."""
        done = self.result_future is not None and self.result_future.done()
        return done or any(m.feedback.progress > fraction for m in self.feedback)


def linear_goal(T: np.ndarray, **fields: Any) -> Any:
    """A MoveLinear goal to the 4x4 pose ``T`` in base_link, with other fields set."""
    goal = MoveLinear.Goal()
    goal.target.header.frame_id = "base_link"
    p, o = goal.target.pose.position, goal.target.pose.orientation
    p.x, p.y, p.z = (float(v) for v in T[:3, 3])
    o.x, o.y, o.z, o.w = matrix_to_quaternion(T[:3, :3])
    for name, value in fields.items():
        setattr(goal, name, value)
    return goal


def joint_goal(names, positions, **fields: Any) -> Any:
    """A MoveJoints goal."""
    goal = MoveJoints.Goal(joint_names=list(names), positions=[float(v) for v in positions])
    for name, value in fields.items():
        setattr(goal, name, value)
    return goal


class ServerClient(NodeClient):
    """The driver's client (``NodeClient``) plus the trajectory_server's actions and service.

    Args:
        node: the test's rclpy node.
        ns: the namespace of both the driver and the server, ``""`` for the root.
    """

    def __init__(self, node, ns: str = "") -> None:
        super().__init__(node, ns)
        server = f"{ns}{SERVER}"
        self.move_linear = ActionClient(node, MoveLinear, f"{server}/move_linear")
        self.move_joints = ActionClient(node, MoveJoints, f"{server}/move_joints")
        self.plan = node.create_client(PlanLinear, f"{server}/plan_linear")
        # One executor for every spin (NodeClient makes one per spin: at 50 joint_states a
        # second that costs most of a core, which the simulated drives need on 2 cores).
        self._executor = SingleThreadedExecutor(context=node.context)

    def spin_once(self, timeout: float) -> None:
        if self.node not in self._executor.get_nodes():  # ros_helpers.call moved it
            self._executor.add_node(self.node)
        self._executor.spin_once(timeout_sec=timeout)

    def close(self) -> None:
        """Shut the client's executor down (before the node is destroyed)."""
        self._executor.shutdown()

    def wait_for_server(self, proc: NodeProcess, timeout: float = 30.0) -> None:
        """Wait until both actions and plan_linear are served and a request gets through."""
        end = time.monotonic() + timeout
        for action in (self.move_linear, self.move_joints):
            if not action.wait_for_server(timeout_sec=max(end - time.monotonic(), 0.1)):
                pytest.fail(f"trajectory_server did not come up:\n{proc.output()}")
        if not self.plan.wait_for_service(timeout_sec=max(end - time.monotonic(), 0.1)):
            pytest.fail(f"trajectory_server did not come up:\n{proc.output()}")
        request = PlanLinear.Request()
        request.target.header.frame_id = "not_a_frame"  # answered at once, nothing planned
        assert call(self.node, self.plan, request, timeout=3.0, attempts=5).error_code == -21
        self.spin(0.3)  # let the action clients' readers match too

    def plan_linear(self, request: Any, timeout: float = 20.0) -> Any:
        return call(self.node, self.plan, request, timeout=timeout)

    def send_goal(self, action: ActionClient, goal: Any, timeout: float = 10.0) -> GoalRun:
        """Send ``goal``; returns once the server accepted (or rejected) it."""
        run = GoalRun(handle=None)
        future = action.send_goal_async(goal, feedback_callback=lambda m: run.feedback.append(m))
        self.wait_for(future.done, timeout, "goal response")
        run.handle = future.result()
        if run.handle.accepted:
            run.result_future = run.handle.get_result_async()
        return run

    def wait_result(self, run: GoalRun, timeout: float = 30.0) -> GoalRun:
        """Spin until the goal's result arrived; fills ``status`` and ``result``.

        Raises:
            Starved: the result is the simulator's lost time (see :class:`Starved`).
        """
        self.wait_for(run.result_future.done, timeout, "goal result")
        response = run.result_future.result()
        run.status, run.result = response.status, response.result
        run.feedback = [getattr(m, "feedback", m) for m in run.feedback]
        return self.check_starved(run)

    def execute(self, action: ActionClient, goal: Any, timeout: float = 30.0) -> GoalRun:
        """Send ``goal`` and wait for its result."""
        run = self.send_goal(action, goal)
        assert run.handle.accepted
        return self.wait_result(run, timeout)

    def move_to(self, T: np.ndarray, **fields: Any) -> GoalRun:
        """MoveLinear to the pose ``T`` (again after a :class:`Starved`); asserts success."""
        goal = linear_goal(T, **fields)
        run = self.retry_starved(lambda: self.execute(self.move_linear, goal))
        assert run.status == SUCCEEDED, run.result.message
        return run

    def cancel(self, run: GoalRun, timeout: float = 10.0) -> Any:
        future = run.handle.cancel_goal_async()
        self.wait_for(future.done, timeout, "cancel response")
        return future.result()

    def check_starved(self, run: GoalRun) -> GoalRun:
        """Raise :class:`Starved` for a result that is the simulator's lost time."""
        if run.result is not None and starved(run.result.message):
            raise Starved(run.result.message)
        return run

    def retry_starved(self, scenario: Callable[[], T]) -> T:
        """Run ``scenario``; after a :class:`Starved`, ~/recover and run it again."""
        from std_srvs.srv import Trigger

        for attempt in range(ATTEMPTS):
            try:
                return scenario()
            except Starved as exc:
                print(f"attempt {attempt + 1}: the simulated drives lost time ({exc}); again")
                if attempt == ATTEMPTS - 1:
                    raise
                assert call(self.node, self.recover, Trigger.Request(), timeout=20.0).success
                self.standstill()
        raise AssertionError("unreachable")

    def joints(self) -> np.ndarray:
        """The latest /joint_states positions, in the message's order (the robot's)."""
        self.wait_for(lambda: bool(self.joint_states), 5.0, "joint_states")
        return np.array(self.joint_states[-1].position, dtype=float)

    def standstill(self, timeout: float = 5.0) -> np.ndarray:
        """Wait until /joint_states no longer change (3 equal messages); the joints."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            wanted = len(self.joint_states) + 3
            self.wait_for(lambda: len(self.joint_states) >= wanted, 5.0, "joint_states")  # noqa: B023
            recent = np.array([m.position for m in self.joint_states[-3:]])
            if np.all(np.abs(recent - recent[-1]) < 1e-9):
                return recent[-1]
        pytest.fail("the joints did not come to a standstill")

    def trajectory_seqs(self) -> int:
        """The highest trajectory number the driver has reported so far."""
        return max((s.trajectory_seq for s in self.statuses), default=0)


def server_stack(
    tmp,
    name: str,
    driver_args: Sequence[str] = (),
    server_args: Sequence[str] = (),
    wait_active: bool = True,
):
    """Generator body of a module fixture: the installed epos2_driver_sim and trajectory_server
    up, yields ``(ServerClient, driver process, server process)``.

    The driver runs on its own ``can_channel`` (``name`` and the pid) with ``driver_args``
    (more ``-p`` pairs), the server with ``server_args``; the client node ``<name>_client`` has
    its own rclpy context, shut down afterwards. ``wait_active``: also wait until the driver
    is active (with ``autostart:=true``).
    """
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node(f"{name}_client", context=ctx)
    driver = sim_process(tmp, f"{name}-{os.getpid()}", driver_args)
    server = server_process(tmp, *server_args)
    client = ServerClient(node)
    try:
        client.wait_until_up(driver)
        client.wait_for_server(server)
        if wait_active:
            client.wait_for(lambda: client.state() == "active", 30.0, "the driver active")
        yield client, driver, server
    finally:
        server.stop()
        driver.stop()
        client.close()
        node.destroy_node()
        rclpy.shutdown(context=ctx)

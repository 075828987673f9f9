"""ROS 2 node ``trajectory_server``: MoveLinear / MoveJoints actions and the plan-only service.

Interface (relative to the node, so ``-r __ns:=/robot1`` moves it to ``/robot1/...``):

* action ``~/move_linear`` (hybrid_interfaces/action/MoveLinear): the paper's straight-line
  motion of tool0 to a pose (or by an offset), planned and validated whole, then executed by
  the EPOS2 driver;
* action ``~/move_joints`` (hybrid_interfaces/action/MoveJoints): a joint-space move;
* service ``~/plan_linear`` (hybrid_interfaces/srv/PlanLinear): the MoveLinear planning alone.

What a goal does: check its fields (:mod:`~hybrid_trajectory.server_goals`), check on the ROS
graph that one driver has the driver's topics (DRIVER_CONFLICT otherwise), ask the driver's
lifecycle state (``driver_state_service``) and its latest motion status (not in fault), take
the start state from ``joint_states``, plan (``plan_linear`` / ``plan_joints``; every failure
is a result code, nothing is published), publish the trajectory on ``trajectory_topic``
stamped ``now + start_delay`` (unique per trajectory; published again only for a refusal a
later start cures), follow the driver's statuses about that stamp
(:mod:`~hybrid_trajectory.server_tracking`) with feedback at ``feedback_rate`` (from the
acceptance on: STATE_PLANNING, then STATE_STARTING, STATE_MOVING, with the measured tool's
distance from the planned path and its lag along it), and on FINISHED compare the measured
joints and tool pose with the goal tolerances. A cancel calls
the driver's ``halt_service``. A new goal preempts a running one: the running goal ends
ABORTED with PREEMPTED, the driver stops it with its smooth stop (an empty trajectory, spliced
into the motion), and the new motion starts from rest there (docs/trajectory.md).

Parameters (read-only): every key of hybrid_description's ``config/robot.yaml`` (as
``ik_server``) and the table of :mod:`~hybrid_trajectory.server_parameters` (shipped in
``config/trajectory_server.yaml``). A refused parameter ends the process with exit code 2 and
one line on stderr naming the key.

Start-up: a short plan with every time law (:meth:`TrajectoryServer._warm_up`) before the
actions are offered, so that no goal pays for loading the planner.

Threads: a multi-threaded executor (rclpy's, without its busy loop:
:class:`hybrid_description.ros_executor.PoolExecutor`); goals run in a reentrant group (a
new goal executes while the old one is still being stopped), the subscriptions and the
driver's service clients in a group of their own, so that waiting goals never block
statuses, joint states or feedback.
SIGINT / SIGTERM: running goals halt the drives and end ABORTED (HALTED, "server shutting
down"), then the node exits 0.

Run: ``trajectory_server [--ros-args --params-file <share>/hybrid_description/config/robot.yaml
--params-file <share>/hybrid_trajectory/config/trajectory_server.yaml]``.
"""

from __future__ import annotations

import signal
import sys
import threading
import time
from dataclasses import dataclass
from types import FrameType
from typing import Any, Callable, List, Optional, Set, Tuple

import numpy as np
import rclpy
import rclpy.executors
from builtin_interfaces.msg import Time  # type: ignore[import-untyped]
from lifecycle_msgs.msg import State  # type: ignore[import-untyped]
from lifecycle_msgs.srv import GetState  # type: ignore[import-untyped]
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState  # type: ignore[import-untyped]
from std_srvs.srv import Trigger  # type: ignore[import-untyped]
from trajectory_msgs.msg import JointTrajectory  # type: ignore[import-untyped]

from hybrid_description import ParameterError, description_from_parameters
from hybrid_description.ros_executor import PoolExecutor, drain
from hybrid_description.ros_parameters import (
    declare_checked_parameters,
    declare_description_parameters,
    refuse_sim_time,
)
from hybrid_interfaces.action import MoveJoints, MoveLinear  # type: ignore[import-untyped]
from hybrid_interfaces.msg import MotionStatus  # type: ignore[import-untyped]
from hybrid_interfaces.srv import PlanLinear  # type: ignore[import-untyped]
from hybrid_kinematics import HybridRobot, KinematicsError, UnreachableError

from . import JOINT_TIME_LAWS, LINEAR_TIME_LAWS, Plan, PlanningError, plan_joints, plan_linear
from .errors import GoalError, _Canceled, _Preempted, _Refused, _ShuttingDown
from .server_goals import (
    ErrorCode,
    FeedbackState,
    FinalErrors,
    JointGoal,
    LinearGoal,
    StampSequencer,
    Tolerances,
    ToolPath,
    check_joint_goal,
    check_linear_goal,
    code_name,
    final_errors,
    linear_plan_arguments,
    planning_error_code,
    progress,
    split_stamp,
    start_joints,
)
from .server_parameters import SERVER_PARAMETERS, ServerConfig
from .server_tracking import (
    STATE_TYPES,
    DriverMonitor,
    Outcome,
    StatusView,
    TrajectoryTracker,
    driver_conflict,
    verdict,
)

__all__ = ["TrajectoryServer", "EXIT_BAD_PARAMETERS", "main"]

#: Exit code of a node whose command line or parameters were refused.
EXIT_BAD_PARAMETERS = 2
#: Threads of the executor: two goals at once (one preempting the other), the subscriptions,
#: the driver's service answers, the action services, plan_linear.
EXECUTOR_THREADS = 8
#: Depth of the motion status subscription (every status is read, none may be dropped).
STATUS_DEPTH = 100
#: A joint moving less than this fraction of its goal tolerance between two joint_states
#: messages is at rest (the standstill test after a stop).
STANDSTILL_FRACTION = 0.1
#: How many consecutive still joint_states messages make a standstill.
STANDSTILL_MESSAGES = 3
#: Longest wait for the drives to stand still after a stop, s.
STANDSTILL_TIMEOUT = 2.0
#: m or rad. The move planned with every time law at start-up (:meth:`_warm_up`): 10 mm of
#: tool0 along y from home, 10 mrad of wrist_1.
WARM_UP_MOVE = 0.01
#: Longest wait for the running goals to end once the server shuts down, s.
SHUTDOWN_WAIT = 3.0
#: A trajectory the driver refused (REJECTED: nothing of it was sent) for a reason a later
#: start cures (:func:`~.server_tracking.later_start_can_cure`) is published again
#: (refusal_retries times at most), stamped this many times further ahead each time: the
#: driver skips the points due within its set-up allowance (0.3 s, or 1.5 times its last
#: set-up, at most 1 s) and rejects the jump that makes.
RETRY_DELAY_FACTOR = 2.0


@dataclass
class _Measured:
    """One joint_states message: the joints in robot order, or why they are unusable."""

    msg: Any
    q: Optional[np.ndarray]
    error: Optional[GoalError]
    count: int


class _JointStates:
    """The latest joint_states messages, waited on by the goals."""

    def __init__(self, joint_names: Tuple[str, ...]) -> None:
        self._names = joint_names
        self._cond = threading.Condition()
        self._latest: Optional[_Measured] = None
        self._count = 0

    def put(self, msg: Any) -> None:
        q: Optional[np.ndarray] = None
        error: Optional[GoalError] = None
        try:
            q = start_joints(msg.name, msg.position, self._names)
        except GoalError as exc:
            error = exc
        with self._cond:
            self._count += 1
            self._latest = _Measured(msg, q, error, self._count)
            self._cond.notify_all()

    @property
    def count(self) -> int:
        with self._cond:
            return self._count

    def latest(self) -> Optional[_Measured]:
        with self._cond:
            return self._latest

    def wait_after(self, count: int, timeout: float, topic: str) -> _Measured:
        """The first message after the ``count``-th one, within ``timeout`` s.

        Raises:
            GoalError: NO_JOINT_STATES when none arrives in time, INVALID_ROBOT_STATE when it
                lacks a robot joint or holds a non-finite position.
        """
        with self._cond:
            if not self._cond.wait_for(lambda: self._count > count, timeout=timeout):
                raise GoalError(
                    ErrorCode.NO_JOINT_STATES,
                    f"no message on {topic} within {timeout:g} s "
                    "(joint_states_timeout): is the driver configured?",
                )
            latest = self._latest
        assert latest is not None
        if latest.error is not None:
            raise latest.error
        return latest

    def fresh(self, timeout: float, topic: str) -> np.ndarray:
        """Joints of a message received from now on (the start state)."""
        measured = self.wait_after(self.count, timeout, topic)
        assert measured.q is not None
        return measured.q


class _GoalRun:
    """One goal being executed."""

    def __init__(self, handle: Any, action: str, action_type: Any) -> None:
        self.handle = handle
        self.action = action
        self.action_type = action_type
        self.id = bytes(handle.goal_id.uuid).hex()[:8]
        self.preempted_by = ""
        self.tracker: Optional[TrajectoryTracker] = None
        self.done = threading.Event()
        self.started = time.monotonic()
        #: PLANNING until its trajectory is published (the planning feedback's timer reads
        #: it), then STARTING / MOVING; None once the goal ended.
        self.state: Optional[FeedbackState] = FeedbackState.PLANNING
        self.feedback_lock = threading.Lock()

    @property
    def preempted(self) -> bool:
        return bool(self.preempted_by)


@dataclass
class _Motion:
    """A planned motion and its goal, for following and judging it."""

    plan: Plan
    goal_q: np.ndarray
    goal_T: np.ndarray  # noqa: N815 (the paper's symbol, as everywhere in the workspace)
    path: Optional[ToolPath] = None  # tool0's planned path, made for the first feedback


class TrajectoryServer(Node):
    """The MoveLinear / MoveJoints action servers and the plan_linear service.

    Args:
        argv: the process's command line, for the check of ``-p`` assignments (default
            ``sys.argv``).
        **kwargs: passed to ``rclpy.node.Node`` (e.g. ``context``, ``namespace``).

    Attributes:
        robot: the kinematics of the described robot.
        config: the server's own parameters.

    Raises:
        ParameterError: a parameter is refused (a DescriptionError for the robot description).
    """

    def __init__(self, argv: Optional[List[str]] = None, **kwargs: Any) -> None:
        super().__init__("trajectory_server", **kwargs)
        refuse_sim_time(self)  # the drives run on wall time
        source = f"of node {self.get_fully_qualified_name()}"
        own = declare_checked_parameters(
            self, [(p.spec, p.default) for p in SERVER_PARAMETERS], argv
        )
        values = declare_description_parameters(self, argv=argv)
        self.robot = HybridRobot(description_from_parameters(values, source=source))
        self.config = ServerConfig.from_values(own, LINEAR_TIME_LAWS, JOINT_TIME_LAWS, source)
        cfg = self.config
        self._joint_names: Tuple[str, ...] = tuple(self.robot.joint_names)
        self._tolerances = Tolerances.from_config(
            cfg, [a.is_prismatic for a in self.robot.description.actuators]
        )
        self._lock = threading.Lock()  # the goal owning the driver, publishing
        self._owner: Optional[_GoalRun] = None
        self._runs: Set[_GoalRun] = set()
        self._status_cond = threading.Condition()  # statuses, trackers, stop requests
        self._trackers: Set[TrajectoryTracker] = set()
        self._monitor = DriverMonitor()
        self._stamps = StampSequencer()
        self._shutting_down = threading.Event()
        self._joint_states = _JointStates(self._joint_names)

        self._io_group = ReentrantCallbackGroup()
        self._goal_group = ReentrantCallbackGroup()
        self._plan_group = MutuallyExclusiveCallbackGroup()
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(
            depth=STATUS_DEPTH,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self.create_subscription(
            JointState,
            cfg.joint_states_topic,
            self._joint_states.put,
            reliable,
            callback_group=self._io_group,
        )
        self._status_sub = self.create_subscription(
            MotionStatus,
            cfg.motion_status_topic,
            self._on_status,
            latched,
            callback_group=self._io_group,
        )
        self._trajectory_pub = self.create_publisher(
            JointTrajectory, cfg.trajectory_topic, reliable
        )
        self._halt = self.create_client(Trigger, cfg.halt_service, callback_group=self._io_group)
        self._get_state = self.create_client(
            GetState, cfg.driver_state_service, callback_group=self._io_group
        )
        self._warm_up()  # before the actions and plan_linear are offered
        self._actions = [
            ActionServer(
                self,
                action_type,
                name,
                execute_callback=execute,
                goal_callback=self._on_goal,
                cancel_callback=self._on_cancel,
                callback_group=self._goal_group,
            )
            for action_type, name, execute in (
                (MoveLinear, "~/move_linear", self._execute_linear),
                (MoveJoints, "~/move_joints", self._execute_joints),
            )
        ]
        self.create_service(
            PlanLinear, "~/plan_linear", self._on_plan_linear, callback_group=self._plan_group
        )
        self.create_timer(
            1.0 / cfg.feedback_rate, self._planning_feedback, callback_group=self._io_group
        )
        name = self.get_fully_qualified_name()
        self.get_logger().info(
            f"serving {name}/move_linear, {name}/move_joints and {name}/plan_linear for "
            f"'{self.robot.description.robot_name}'; driver: {cfg.trajectory_topic}, "
            f"{cfg.motion_status_topic}, {cfg.halt_service}, {cfg.driver_state_service}"
        )

    def _warm_up(self) -> None:
        """Plan a short move with every time law once, so that no goal pays for the first one.

        The first plan of a process imports toppra (which imports matplotlib, 0.3 to 1 s) and
        ruckig and fills numpy's and scipy's caches; without this the first goal or
        plan_linear waited for it. A failure (a robot description whose home pose cannot move
        10 mm) is logged; goals plan as before.
        """
        start = time.perf_counter()
        q0 = np.array(self.robot.home_joints, dtype=float)
        try:
            T0 = self.robot.forward(q0)
            T1 = T0.copy()
            T1[1, 3] += WARM_UP_MOVE
            q1 = q0.copy()
            q1[3] += WARM_UP_MOVE
            plans = [
                plan_linear(self.robot, T0, T1, time_law=law, seed=q0) for law in LINEAR_TIME_LAWS
            ]
            plans += [plan_joints(self.robot, q0, q1, time_law=law) for law in JOINT_TIME_LAWS]
            for plan in plans:
                plan.to_joint_trajectory()
                ToolPath.of_plan(plan, self.robot.forward_many)
        except (PlanningError, KinematicsError, ValueError) as exc:
            self.get_logger().warning(
                f"warm-up plan from home failed ({exc}); goals plan as usual"
            )
            return
        self.get_logger().debug(
            f"warm-up: {len(plans)} plans ({', '.join(LINEAR_TIME_LAWS + JOINT_TIME_LAWS)}) in "
            f"{time.perf_counter() - start:.2f} s"
        )

    # ------------------------------------------------------------------ inputs
    def _on_status(self, msg: Any) -> None:
        view = StatusView.of(msg)
        with self._status_cond:
            self._monitor.update(view)
            for tracker in self._trackers:
                tracker.update(view)
            self._status_cond.notify_all()

    def _on_goal(self, goal_request: Any) -> GoalResponse:
        if self._shutting_down.is_set():
            self.get_logger().warning("goal rejected: the server is shutting down")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _on_cancel(self, goal_handle: Any) -> CancelResponse:
        with self._status_cond:
            self._status_cond.notify_all()  # wake the goal's wait
        return CancelResponse.ACCEPT

    def _wake(self) -> None:
        with self._status_cond:
            self._status_cond.notify_all()

    # ------------------------------------------------------------------ planning feedback
    def _planning_feedback(self) -> None:
        """The timer at feedback_rate: feedback for every goal still planning."""
        with self._lock:
            runs = [r for r in self._runs if r.state is FeedbackState.PLANNING]
        for run in runs:
            self._send_planning(run)

    def _send_planning(self, run: _GoalRun) -> None:
        """One STATE_PLANNING feedback of ``run``, unless it published its trajectory."""
        fb = run.action_type.Feedback()
        fb.state = int(FeedbackState.PLANNING)
        fb.time_left = -1.0
        fb.path_deviation = -1.0
        latest = self._joint_states.latest()
        if latest is not None:
            fb.measured = latest.msg
        with run.feedback_lock:
            if run.state is FeedbackState.PLANNING:
                run.handle.publish_feedback(fb)

    # ------------------------------------------------------------------ shutdown
    def shut_down(self) -> None:
        """Stop accepting goals; running goals halt the drives and end (HALTED)."""
        self._shutting_down.set()
        self._wake()

    def busy(self) -> bool:
        """A goal is still running."""
        with self._lock:
            return bool(self._runs)

    # ------------------------------------------------------------------ driver
    def _call(self, client: Any, request: Any, what: str) -> Any:
        """Call a driver service from a goal's thread, within ``driver_timeout``.

        Raises:
            GoalError: DRIVER_NOT_ACTIVE when the service does not exist or answer in time.
        """
        timeout = self.config.driver_timeout
        if not client.wait_for_service(timeout_sec=timeout):
            raise GoalError(
                ErrorCode.DRIVER_NOT_ACTIVE,
                f"the driver's {client.srv_name} is not available within {timeout:g} s "
                f"(is the driver running?); {what}",
            )
        future = client.call_async(request)
        answered = threading.Event()
        future.add_done_callback(lambda _f: answered.set())
        if not answered.wait(timeout):
            client.remove_pending_request(future)
            raise GoalError(
                ErrorCode.DRIVER_NOT_ACTIVE,
                f"the driver's {client.srv_name} did not answer within {timeout:g} s; {what}",
            )
        return future.result()

    def _check_unique_driver(self) -> None:
        """One driver on the driver's topics (the ROS graph as this node sees it now).

        Raises:
            GoalError: DRIVER_CONFLICT naming the topic and the nodes (:func:`driver_conflict`).
        """
        trajectory_topic = self._trajectory_pub.topic_name
        subscribers = [
            (_full_name(info), self._publishes_state(info.node_name, info.node_namespace))
            for info in self.get_subscriptions_info_by_topic(trajectory_topic)
        ]
        status_topic = self._status_sub.topic_name
        publishers = [_full_name(i) for i in self.get_publishers_info_by_topic(status_topic)]
        problem = driver_conflict(trajectory_topic, subscribers, status_topic, publishers)
        if problem:
            raise GoalError(ErrorCode.DRIVER_CONFLICT, problem)

    def _publishes_state(self, node_name: str, node_namespace: str) -> bool:
        """The node publishes a driver's state (:data:`STATE_TYPES`): it is a driver."""
        try:
            topics = self.get_publisher_names_and_types_by_node(node_name, node_namespace)
        except Exception:  # the node left the graph meanwhile (rclpy's NodeNameNonExistentError)
            return False
        return any(t in STATE_TYPES for _, types in topics for t in types)

    def _check_driver(self) -> None:
        """One driver on its topics, active, and its drives are not in fault.

        Raises:
            GoalError: DRIVER_CONFLICT (a second driver or a bag replay on the driver's
                topics), DRIVER_NOT_ACTIVE (no state service, not active, no motion status),
                DRIVER_FAULT (the latest FAULT was not recovered from).
        """
        self._check_unique_driver()
        state = self._call(self._get_state, GetState.Request(), "nothing was moved")
        current = state.current_state
        if current.id != State.PRIMARY_STATE_ACTIVE:
            raise GoalError(
                ErrorCode.DRIVER_NOT_ACTIVE,
                f"the driver is {current.label or current.id}, not active (configure and "
                "activate it, e.g. with its ~/init service); nothing was moved",
            )
        timeout = self.config.driver_timeout
        with self._status_cond:
            if not self._status_cond.wait_for(lambda: self._monitor.count > 0, timeout):
                raise GoalError(
                    ErrorCode.DRIVER_NOT_ACTIVE,
                    f"no motion status on {self.config.motion_status_topic} within "
                    f"{timeout:g} s; nothing was moved",
                )
            if self._monitor.faulted:
                raise GoalError(
                    ErrorCode.DRIVER_FAULT,
                    f"the drives are in fault ({self._monitor.fault_reason}); call the "
                    "driver's ~/recover first; nothing was moved",
                )

    def _call_halt(self) -> str:
        """Halt the drives (the driver's ``~/halt``); what the driver answered, in words."""
        try:
            res = self._call(self._halt, Trigger.Request(), "the drives were not halted")
        except GoalError as exc:
            self.get_logger().error(exc.message)
            return exc.message
        text = f"{self.config.halt_service}: {res.message}"
        if not res.success:
            self.get_logger().error(f"halt failed: {text}")
        return text

    def _register(self, tracker: TrajectoryTracker) -> None:
        with self._status_cond:
            self._trackers.add(tracker)

    def _unregister(self, tracker: Optional[TrajectoryTracker]) -> None:
        if tracker is not None:
            with self._status_cond:
                self._trackers.discard(tracker)

    def _next_stamp(self, delay: Optional[float] = None) -> int:
        """A unique stamp ``delay`` s (default start_delay) from now, in ns."""
        ahead = self.config.start_delay if delay is None else delay
        now = self.get_clock().now().nanoseconds
        return self._stamps.next(now + int(round(ahead * 1e9)))

    def _wait_subscriber(self) -> None:
        """Wait for the driver's subscription; check (again) that it is the only driver."""
        self._check_unique_driver()
        deadline = time.monotonic() + self.config.driver_timeout
        while self._trajectory_pub.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                raise GoalError(
                    ErrorCode.CONTROL_FAILED,
                    f"nobody subscribes to {self.config.trajectory_topic} within "
                    f"{self.config.driver_timeout:g} s (the driver's trajectory topic?); "
                    "nothing was moved",
                )
            time.sleep(0.01)

    def _send_stop_locked(self) -> TrajectoryTracker:
        """Publish an empty trajectory (the driver's smooth stop); call with ``_lock`` held."""
        msg = JointTrajectory()
        msg.joint_names = list(self._joint_names)
        stamp = self._next_stamp()
        sec, nanosec = split_stamp(stamp)
        msg.header.stamp = Time(sec=sec, nanosec=nanosec)
        tracker = TrajectoryTracker(stamp)
        self._register(tracker)
        self._trajectory_pub.publish(msg)
        return tracker

    # ------------------------------------------------------------------ planning
    def _plan_linear(
        self, goal: LinearGoal, q0: np.ndarray, goal_T: Optional[np.ndarray] = None
    ) -> _Motion:
        """Plan a checked MoveLinear goal from ``q0``.

        Args:
            goal: the checked goal.
            q0: (7,) start joints.
            goal_T: the goal pose resolved before (a relative goal replanned after a
                preemption keeps the target of its first plan); ``None``: from ``goal``.

        Raises:
            GoalError: the planner's code and message, or INVALID_ROBOT_STATE for a start
                state without a forward kinematics.
        """
        cfg = self.config
        try:
            start_T = self.robot.forward(q0)
        except KinematicsError as exc:
            raise GoalError(ErrorCode.INVALID_ROBOT_STATE, f"start state: {exc}") from None
        resolved, roll = linear_plan_arguments(goal, q0, start_T)
        if goal_T is None:
            goal_T = resolved
        plan = self._planned(
            lambda: plan_linear(
                self.robot,
                start_T,
                goal_T,
                tool_roll=roll,
                velocity_scaling=goal.velocity_scaling,
                acceleration_scaling=goal.acceleration_scaling,
                period=goal.period,
                time_law=goal.time_law,
                seed=q0,
                max_deviation=goal.max_deviation,
                max_cartesian_speed=cfg.max_cartesian_speed or None,
                max_cartesian_acceleration=cfg.max_cartesian_acceleration or None,
                min_inverse_condition=cfg.min_inverse_condition,
            )
        )
        return _Motion(plan, np.array(plan.goal, dtype=float), goal_T)

    def _plan_joints(self, goal: JointGoal, q0: np.ndarray) -> _Motion:
        """Plan a checked MoveJoints goal from ``q0``.

        Raises:
            GoalError: the planner's code and message.
        """
        plan = self._planned(
            lambda: plan_joints(
                self.robot,
                q0,
                goal.positions,
                velocity_scaling=goal.velocity_scaling,
                acceleration_scaling=goal.acceleration_scaling,
                period=goal.period,
                time_law=goal.time_law,
                max_deviation=goal.max_deviation,
                min_inverse_condition=self.config.min_inverse_condition,
            )
        )
        goal_q = np.array(plan.goal, dtype=float)
        try:
            goal_T = self.robot.forward(goal_q)
        except KinematicsError as exc:
            raise GoalError(ErrorCode.NO_IK_SOLUTION, f"goal joints: {exc}") from None
        return _Motion(plan, goal_q, goal_T)

    @staticmethod
    def _planned(make: Callable[[], Plan]) -> Plan:
        try:
            return make()
        except PlanningError as exc:
            raise GoalError(planning_error_code(exc), str(exc)) from None
        except UnreachableError as exc:
            raise GoalError(ErrorCode.NO_IK_SOLUTION, str(exc)) from None
        except KinematicsError as exc:
            raise GoalError(ErrorCode.PLANNING_FAILED, str(exc)) from None

    def _linear_goal(self, goal: Any) -> LinearGoal:
        p, o = goal.target.pose.position, goal.target.pose.orientation
        return check_linear_goal(
            goal.target.header.frame_id,
            (p.x, p.y, p.z),
            (o.x, o.y, o.z, o.w),
            goal.relative,
            goal.tool_roll_mode,
            goal.tool_roll,
            goal.velocity_scaling,
            goal.acceleration_scaling,
            goal.time_law,
            goal.period,
            goal.max_deviation,
            self.config,
            LINEAR_TIME_LAWS,
        )

    # ------------------------------------------------------------------ plan_linear
    def _on_plan_linear(self, request: Any, response: Any) -> Any:
        """The ``~/plan_linear`` callback: never raises, every failure is a code."""
        start = time.perf_counter()
        try:
            goal = self._linear_goal(request)
            if request.start_state.name or request.start_state.position:
                q0 = start_joints(
                    request.start_state.name,
                    request.start_state.position,
                    self._joint_names,
                    what="start_state",
                    ignore_unknown=False,
                )
            else:
                q0 = self._joint_states.fresh(
                    self.config.joint_states_timeout, self.config.joint_states_topic
                )
            motion = self._plan_linear(goal, q0)
            response.start_state.name = list(self._joint_names)
            response.start_state.position = [float(v) for v in q0]
            response.trajectory = motion.plan.to_joint_trajectory()
            response.duration = motion.plan.duration
            deviation = motion.plan.deviation
            response.deviation = float(deviation) if deviation is not None else -1.0
            response.error_code, response.message = int(ErrorCode.SUCCESS), ""
        except GoalError as exc:
            response.error_code, response.message = int(exc.code), exc.message
        except Exception as exc:  # never out of a callback: the server keeps serving
            response.error_code = int(ErrorCode.FAILURE)
            response.message = f"internal error: {type(exc).__name__}: {exc}"
            self.get_logger().error(f"plan_linear: {response.message}")
        ms = (time.perf_counter() - start) * 1e3
        self.get_logger().debug(
            f"plan_linear: {code_name(response.error_code)} in {ms:.1f} ms"
            + (f": {response.message}" if response.message else "")
        )
        return response

    # ------------------------------------------------------------------ goals
    def _execute_linear(self, goal_handle: Any) -> Any:
        def prepare() -> Callable[[np.ndarray], _Motion]:
            goal = self._linear_goal(goal_handle.request)
            first: List[np.ndarray] = []  # the target of the first plan (relative goals)

            def plan_from(q0: np.ndarray) -> _Motion:
                motion = self._plan_linear(goal, q0, first[0] if first else None)
                first.append(motion.goal_T)
                return motion

            return plan_from

        return self._execute(goal_handle, "move_linear", MoveLinear, prepare)

    def _execute_joints(self, goal_handle: Any) -> Any:
        def prepare() -> Callable[[np.ndarray], _Motion]:
            g = goal_handle.request
            goal = check_joint_goal(
                g.joint_names,
                g.positions,
                self._joint_names,
                g.velocity_scaling,
                g.acceleration_scaling,
                g.time_law,
                g.period,
                g.max_deviation,
                self.config,
                JOINT_TIME_LAWS,
            )
            return lambda q0: self._plan_joints(goal, q0)

        return self._execute(goal_handle, "move_joints", MoveJoints, prepare)

    def _execute(
        self,
        goal_handle: Any,
        action: str,
        action_type: Any,
        prepare: Callable[[], Callable[[np.ndarray], _Motion]],
    ) -> Any:
        """Run one goal to its end; the goal handle is always terminated, nothing raises."""
        run = _GoalRun(goal_handle, action, action_type)
        self._send_planning(run)  # at once: the client knows the goal is being planned
        with self._lock:
            self._runs.add(run)
        result = action_type.Result()
        result.tool_position_error = result.tool_orientation_error = -1.0
        ending = "abort"
        try:
            ending = self._run(run, prepare, result)
        except GoalError as exc:
            result.error_code, result.message = int(exc.code), exc.message
        except _Canceled:
            result.error_code, result.message = int(ErrorCode.PREEMPTED), "canceled"
            ending = "canceled"
        except _Preempted:
            result.error_code = int(ErrorCode.PREEMPTED)
            result.message = f"preempted by goal {run.preempted_by} before it moved"
        except _ShuttingDown:
            result.error_code = int(ErrorCode.HALTED)
            result.message = "the server is shutting down; nothing was moved"
        except Exception as exc:  # never out of a callback: the server keeps serving
            result.error_code = int(ErrorCode.FAILURE)
            result.message = f"internal error: {type(exc).__name__}: {exc}"
            self.get_logger().error(f"{action} goal {run.id}: {result.message}")
        finally:
            with run.feedback_lock:
                run.state = None
            self._unregister(run.tracker)
            with self._lock:
                if self._owner is run:
                    self._owner = None
        if ending == "succeed":
            goal_handle.succeed()
        elif ending == "canceled" and goal_handle.is_cancel_requested:
            goal_handle.canceled()
        else:
            goal_handle.abort()
        took = time.monotonic() - run.started
        done = {"succeed": "succeeded", "canceled": "canceled"}.get(ending, "aborted")
        code = (
            "" if result.error_code == ErrorCode.SUCCESS else f" ({code_name(result.error_code)})"
        )
        text = f"{action} goal {run.id}: {done}{code} after {took:.2f} s" + (
            f": {result.message}" if result.message else ""
        )
        if result.error_code == ErrorCode.SUCCESS:
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)
        with self._lock:
            self._runs.discard(run)
        run.done.set()
        self._wake()
        return result

    def _check_stop(self, run: _GoalRun) -> None:
        """Raise when the goal must stop before it publishes anything."""
        if self._shutting_down.is_set():
            raise _ShuttingDown()
        if run.handle.is_cancel_requested:
            raise _Canceled()
        if run.preempted:
            raise _Preempted()

    def _run(
        self,
        run: _GoalRun,
        prepare: Callable[[], Callable[[np.ndarray], _Motion]],
        result: Any,
    ) -> str:
        """Check, plan, take over the driver, publish, follow; returns how the goal ends."""
        cfg = self.config
        plan_from = prepare()  # the goal's fields: GoalError before anything else
        self._check_stop(run)
        self._check_driver()
        self._check_stop(run)
        q0 = self._joint_states.fresh(cfg.joint_states_timeout, cfg.joint_states_topic)
        motion = plan_from(q0)  # a goal that cannot be planned leaves a running one alone
        result.duration = motion.plan.duration
        self._check_stop(run)
        with self._lock:
            previous, self._owner = self._owner, run
            stop: Optional[TrajectoryTracker] = None
            if previous is not None:
                previous.preempted_by = run.id
                tracker = previous.tracker
                if tracker is not None and not tracker.done:
                    stop = self._send_stop_locked()
        if previous is not None:
            self._wake()
            self._take_over(previous, stop)
            self._check_stop(run)
            self._check_driver()  # e.g. a fault while the preempted motion was stopped
            q0 = self._joint_states.fresh(cfg.joint_states_timeout, cfg.joint_states_topic)
            motion = plan_from(q0)
            result.duration = motion.plan.duration
            self._check_stop(run)
        delay, retries = cfg.start_delay, cfg.refusal_retries
        while True:
            tracker = self._publish(run, motion.plan, delay)
            try:
                return self._follow(run, motion, tracker, result, may_retry=retries > 0)
            except _Refused as exc:
                self._unregister(tracker)
                delay, retries = delay * RETRY_DELAY_FACTOR, retries - 1
                self.get_logger().warning(
                    f"{run.action} goal {run.id}: {exc} (trajectory {tracker.seq}); "
                    f"publishing it again, stamped {delay:g} s ahead"
                )

    def _take_over(self, previous: _GoalRun, stop: Optional[TrajectoryTracker]) -> None:
        """Wait until the preempted goal ended and its motion stopped (bounded)."""
        timeout = 2.0 * self.config.driver_timeout
        if not previous.done.wait(timeout):
            self.get_logger().warning(
                f"goal {previous.id} did not end within {timeout:g} s of its preemption"
            )
        if stop is not None:
            with self._status_cond:
                self._status_cond.wait_for(lambda: stop.done, self.config.driver_timeout)
            self._unregister(stop)
            if stop.outcome is not Outcome.FINISHED:
                what = stop.final.describe() if stop.final else "no status"
                self.get_logger().warning(f"the smooth stop of goal {previous.id}: {what}")
        self._wait_standstill()

    def _wait_standstill(self) -> None:
        """Wait (bounded) until consecutive joint_states no longer move."""
        limit = STANDSTILL_FRACTION * self._tolerances.joints
        deadline = time.monotonic() + STANDSTILL_TIMEOUT
        last: Optional[np.ndarray] = None
        still = 0
        count = self._joint_states.count
        while still < STANDSTILL_MESSAGES - 1 and time.monotonic() < deadline:
            try:
                measured = self._joint_states.wait_after(
                    count, self.config.joint_states_timeout, self.config.joint_states_topic
                )
            except GoalError:
                return
            count = measured.count
            q = measured.q
            if q is not None and last is not None and np.all(np.abs(q - last) <= limit):
                still += 1
            else:
                still = 0
            last = q

    def _publish(self, run: _GoalRun, plan: Plan, delay: float) -> TrajectoryTracker:
        """Publish the plan stamped ``delay`` s from now; the tracker of its statuses."""
        self._wait_subscriber()
        msg = plan.to_joint_trajectory(names=self._joint_names)
        with self._lock:
            if self._owner is not run:
                raise _Preempted()
            self._check_stop(run)
            stamp = self._next_stamp(delay)
            sec, nanosec = split_stamp(stamp)
            msg.header.stamp = Time(sec=sec, nanosec=nanosec)
            tracker = TrajectoryTracker(stamp)
            self._register(tracker)
            run.tracker = tracker
            with run.feedback_lock:
                run.state = FeedbackState.STARTING
            self._trajectory_pub.publish(msg)
        self.get_logger().info(
            f"{run.action} goal {run.id}: {len(plan)} knots over {plan.duration:.3f} s "
            f"({plan.time_law}) published, stamp {sec}.{nanosec:09d}"
        )
        return tracker

    def _follow(
        self,
        run: _GoalRun,
        motion: _Motion,
        tracker: TrajectoryTracker,
        result: Any,
        may_retry: bool = False,
    ) -> str:
        """Feedback until the driver ends the trajectory; then the result.

        Raises:
            _Refused: the driver refused the trajectory and ``may_retry``.
        """
        cfg = self.config
        handle = run.handle
        period = 1.0 / cfg.feedback_rate
        published = time.monotonic()
        duration = motion.plan.duration
        end_ns = tracker.stamp_ns + int(round((duration + cfg.finish_timeout) * 1e9))

        def wake() -> bool:
            return tracker.done or handle.is_cancel_requested or self._shutting_down.is_set()

        next_feedback = time.monotonic()
        while True:
            with self._status_cond:
                self._status_cond.wait_for(
                    wake, timeout=max(next_feedback - time.monotonic(), 0.0)
                )
            result.trajectory_seq = tracker.seq
            if tracker.done:
                break
            if handle.is_cancel_requested:
                return self._cancel(run, tracker, result)
            if self._shutting_down.is_set():
                halt = self._call_halt()
                self._fill_final(result, motion)
                raise GoalError(
                    ErrorCode.HALTED, f"the server is shutting down: motion halted ({halt})"
                )
            if tracker.reports == 0 and time.monotonic() - published > cfg.driver_timeout:
                halt = self._call_halt()
                raise GoalError(
                    ErrorCode.TIMED_OUT,
                    f"the driver did not report on the trajectory within {cfg.driver_timeout:g}"
                    f" s (driver_timeout) of publishing it on {cfg.trajectory_topic}; "
                    f"halted ({halt})",
                )
            if self.get_clock().now().nanoseconds > end_ns:
                halt = self._call_halt()
                self._fill_final(result, motion)
                raise GoalError(
                    ErrorCode.TIMED_OUT,
                    f"trajectory {tracker.seq} did not finish within {cfg.finish_timeout:g} s "
                    f"(finish_timeout) of its planned end; halted ({halt})",
                )
            if time.monotonic() >= next_feedback:
                handle.publish_feedback(self._feedback(run, motion, tracker))
                next_feedback = time.monotonic() + period
        return self._ended(run, motion, tracker, result, may_retry)

    def _feedback(self, run: _GoalRun, motion: _Motion, tracker: TrajectoryTracker) -> Any:
        plan = motion.plan
        fb = run.action_type.Feedback()
        now = self.get_clock().now()
        elapsed = tracker.elapsed(now.nanoseconds)
        fb.state = int(FeedbackState.MOVING if elapsed >= 0.0 else FeedbackState.STARTING)
        fb.progress, fb.time_left = progress(elapsed, plan.duration)
        t = min(max(elapsed, 0.0), plan.duration)
        q_des, qd_des = plan.sample(t)
        fb.desired.header.stamp = now.to_msg()
        fb.desired.name = list(self._joint_names)
        fb.desired.position = [float(v) for v in q_des]
        fb.desired.velocity = [float(v) for v in qd_des]
        fb.path_deviation = -1.0
        latest = self._joint_states.latest()
        if latest is not None:
            fb.measured = latest.msg
            if latest.q is not None:
                try:
                    if motion.path is None:
                        motion.path = ToolPath.of_plan(plan, self.robot.forward_many)
                    where = motion.path.locate(self.robot.forward(latest.q)[:3, 3], t)
                    fb.path_deviation = where.deviation
                    fb.path_lag, fb.path_lag_distance = where.lag, where.lag_distance
                except KinematicsError:
                    pass
        fb.trajectory_seq = tracker.seq
        return fb

    def _fill_final(self, result: Any, motion: _Motion) -> Optional[FinalErrors]:
        """The measured end (latest joint_states) into the result; the errors."""
        latest = self._joint_states.latest()
        if latest is None or latest.q is None:
            return None
        return self._fill_errors(result, latest.q, motion)

    def _fill_errors(self, result: Any, q: np.ndarray, motion: _Motion) -> FinalErrors:
        errors = final_errors(self.robot.forward, q, motion.goal_q, motion.goal_T)
        result.final_joint_state.header.stamp = self.get_clock().now().to_msg()
        result.final_joint_state.name = list(self._joint_names)
        result.final_joint_state.position = [float(v) for v in q]
        result.joint_error = [float(v) for v in errors.joint_error]
        result.tool_position_error = errors.tool_position_error
        result.tool_orientation_error = errors.tool_orientation_error
        return errors

    def _settle(self, result: Any, motion: _Motion) -> str:
        """After FINISHED: measured joints received from now on, until inside the tolerances."""
        cfg = self.config
        deadline = time.monotonic() + cfg.settle_timeout
        count = self._joint_states.count
        while True:
            measured = self._joint_states.wait_after(
                count, cfg.joint_states_timeout, cfg.joint_states_topic
            )
            count = measured.count
            assert measured.q is not None
            errors = self._fill_errors(result, measured.q, motion)
            outside = errors.violations(self._tolerances, self._joint_names)
            if not outside or time.monotonic() >= deadline:
                return outside

    def _ended(
        self,
        run: _GoalRun,
        motion: _Motion,
        tracker: TrajectoryTracker,
        result: Any,
        may_retry: bool = False,
    ) -> str:
        """The result of a trajectory the driver ended (``tracker.outcome`` set).

        Raises:
            _Refused: REJECTED (nothing of it was sent) for a reason a later start cures
                (:func:`~.server_tracking.later_start_can_cure`), while the driver is active
                and not in fault, and ``may_retry``.
        """
        with self._status_cond:
            faulted = self._monitor.faulted
        end = verdict(
            tracker,
            preempted_by=run.preempted_by,
            faulted=faulted,
            may_retry=may_retry,
            point_times=motion.plan.times,
        )
        if end.retry:
            raise _Refused(end.message)
        if end.code is not None:
            self._fill_final(result, motion)
            raise GoalError(end.code, end.message)
        outside = self._settle(result, motion)
        if outside:
            raise GoalError(
                ErrorCode.GOAL_TOLERANCE_VIOLATED,
                f"trajectory {tracker.seq} finished outside the goal tolerances: {outside}",
            )
        result.error_code, result.message = int(ErrorCode.SUCCESS), ""
        return "succeed"

    def _cancel(self, run: _GoalRun, tracker: TrajectoryTracker, result: Any) -> str:
        """Halt the drives for a canceled goal; wait until the driver ended its trajectory."""
        halted = [self._call_halt()]
        started_at_halt = tracker.started
        deadline = time.monotonic() + self.config.driver_timeout
        while not tracker.done and time.monotonic() < deadline:
            with self._status_cond:
                self._status_cond.wait_for(lambda: tracker.done or tracker.started, 0.05)
            if tracker.started and not started_at_halt and not tracker.done:
                # it was still queued in the driver at the first halt and started since
                halted.append(self._call_halt())
                started_at_halt = True
        result.trajectory_seq = tracker.seq
        latest = self._joint_states.latest()
        if latest is not None and latest.q is not None:
            result.final_joint_state.name = list(self._joint_names)
            result.final_joint_state.position = [float(v) for v in latest.q]
        driver = tracker.final.describe() if tracker.final is not None else "no final status"
        result.error_code = int(ErrorCode.PREEMPTED)
        result.message = f"canceled: {'; '.join(halted)}; driver {driver}"
        return "canceled"


def _full_name(info: Any) -> str:
    """The full name of the node of a graph endpoint (``TopicEndpointInfo``)."""
    ns = info.node_namespace.rstrip("/")
    return f"{ns}/{info.node_name}"


# ---------------------------------------------------------------------------------- main
def _install_signals(stop: threading.Event) -> None:
    """SIGINT and SIGTERM set ``stop`` (rclpy's handlers would end the context at once)."""

    def on_signal(signum: int, frame: Optional[FrameType]) -> None:
        stop.set()

    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, on_signal)


def main(args: Optional[List[str]] = None) -> int:
    """The ``trajectory_server`` executable: serve until SIGINT or SIGTERM.

    Args:
        args: command line (default ``sys.argv``), with the ``--ros-args`` of the node.

    Returns:
        0 after a shutdown, :data:`EXIT_BAD_PARAMETERS` when the command line or a parameter
        was refused (one line on stderr names it).
    """
    argv = list(sys.argv if args is None else args)
    stop = threading.Event()
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # rcl refuses the command line (e.g. a malformed -p rule)
        text = " ".join(str(exc).split()).split(", at /")[0]
        print(f"trajectory_server: error: {text}", file=sys.stderr)
        return EXIT_BAD_PARAMETERS
    if threading.current_thread() is threading.main_thread():
        _install_signals(stop)
    try:
        node = TrajectoryServer(argv=argv)
    except ParameterError as exc:
        print(f"trajectory_server: error: {exc.summary}", file=sys.stderr)
        rclpy.try_shutdown()
        return EXIT_BAD_PARAMETERS
    executor = PoolExecutor(num_threads=EXECUTOR_THREADS, context=node.context)
    executor.add_node(node)
    try:
        while not stop.is_set() and node.context.ok():
            executor.spin_once(timeout_sec=0.1)
        node.get_logger().info("shutting down")
        node.shut_down()
        deadline = time.monotonic() + SHUTDOWN_WAIT
        while node.busy() and time.monotonic() < deadline and node.context.ok():
            executor.spin_once(timeout_sec=0.05)
        flush = time.monotonic() + 0.2  # let the last results reach their clients
        while time.monotonic() < flush and node.context.ok():
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        executor.shutdown(timeout_sec=0)
        drain(executor, timeout=2.0)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

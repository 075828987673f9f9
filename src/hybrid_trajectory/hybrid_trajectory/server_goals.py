"""What the trajectory_server computes about a goal, in plain Python (no rclpy, no messages).

The node hands the fields of a goal (MoveLinear, MoveJoints) or a plan_linear request to these
functions and turns the :class:`~hybrid_trajectory.errors.GoalError` they raise into the
result's error code; keeping the rules here makes every one of them unit-testable without ROS:

* :class:`ErrorCode`: the codes of the actions' results and of ``PlanLinear``'s response (a
  test checks that the generated interfaces define the same names and values);
* the goal checks (:func:`check_linear_goal`, :func:`check_joint_goal`, :func:`start_joints`
  and the ``resolve_*`` helpers): non-finite values, zero or non-unit quaternions, frames,
  scalings, periods, time laws, tool-roll modes, joint names;
* :func:`planning_error_code`: a planner exception to its code;
* :func:`linear_plan_arguments`: the arguments of ``plan_linear`` for a checked goal and a
  start state (relative goals, tool-roll modes);
* :func:`final_errors` and :class:`Tolerances`: the measured end of a motion against its goal;
* :func:`progress`: feedback's progress and time left; :class:`ToolPath`: where a measured
  tool0 is on the planned path (feedback's path deviation and lag); :class:`StampSequencer`:
  a unique, increasing ``header.stamp`` per published trajectory.
"""

from __future__ import annotations

import enum
import math
import threading
from dataclasses import dataclass
from typing import Any, Dict, Optional, Sequence, Tuple, Union

import numpy as np

from hybrid_kinematics.errors import FrameError, InvalidJointsError, InvalidPoseError
from hybrid_kinematics.request_checks import (
    BASE_FRAME,
    check_frame,
    parse_named_joints,
    pose_to_matrix,
)

from .errors import (
    BranchJumpError,
    GoalError,
    InvalidRequestError,
    LimitExceededError,
    PlanningError,
    SingularPathError,
    UnreachablePathError,
)
from .server_parameters import ServerConfig, whole_milliseconds

__all__ = [
    "ErrorCode",
    "FeedbackState",
    "ToolRollMode",
    "LinearGoal",
    "JointGoal",
    "Tolerances",
    "FinalErrors",
    "StampSequencer",
    "MIN_PERIOD_MS",
    "MAX_PERIOD_MS",
    "resolve_scaling",
    "resolve_period",
    "resolve_max_deviation",
    "resolve_time_law",
    "check_linear_goal",
    "check_joint_goal",
    "start_joints",
    "linear_plan_arguments",
    "planning_error_code",
    "rotation_angle",
    "final_errors",
    "progress",
    "PathPosition",
    "ToolPath",
    "PATH_STEP",
    "split_stamp",
    "code_name",
    "ERROR_CODES",
]

#: The PVT step range of the EPOS2 (whole milliseconds).
MIN_PERIOD_MS = 1
MAX_PERIOD_MS = 255


class ErrorCode(enum.IntEnum):
    """Result codes: moveit_msgs/MoveItErrorCodes where one fits; project codes are <= -100.

    The values of the ``*_CODE`` constants in ``hybrid_interfaces/action/MoveLinear``,
    ``MoveJoints`` (all of them) and ``srv/PlanLinear`` (those planning can give).
    """

    SUCCESS = 1
    FAILURE = 99999
    PLANNING_FAILED = -1
    CONTROL_FAILED = -4
    TIMED_OUT = -6
    PREEMPTED = -7
    INVALID_GOAL_CONSTRAINTS = -16
    INVALID_ROBOT_STATE = -17
    FRAME_TRANSFORM_FAILURE = -21
    NO_IK_SOLUTION = -31
    JOINT_LIMITS_VIOLATED = -103
    SINGULARITY = -104
    BRANCH_JUMP = -105
    INVALID_TIME_LAW = -106
    INVALID_SCALING = -107
    INVALID_PERIOD = -108
    INVALID_TOOL_ROLL_MODE = -109
    INVALID_JOINT_NAMES = -110
    NO_JOINT_STATES = -111
    GOAL_TOLERANCE_VIOLATED = -112
    DRIVER_NOT_ACTIVE = -113
    DRIVER_FAULT = -114
    DRIVER_REJECTED = -115
    HALTED = -116
    DRIVER_CONFLICT = -117


class FeedbackState(enum.IntEnum):
    """The ``state`` of MoveLinear and MoveJoints feedback (their ``STATE_*`` values)."""

    PLANNING = 1
    STARTING = 2
    MOVING = 3


class ToolRollMode(enum.IntEnum):
    """The ``tool_roll_mode`` values of MoveLinear and PlanLinear."""

    HOLD = 0
    VALUE = 1
    AUTO = 2


# ---------------------------------------------------------------------------------- scalars
def resolve_scaling(value: float, default: float, name: str) -> float:
    """A velocity or acceleration scaling: 0 means ``default``, otherwise in (0, 1].

    Raises:
        GoalError: INVALID_SCALING for a non-finite value or one outside (0, 1].
    """
    v = float(value)
    if v == 0.0:
        return float(default)
    if not math.isfinite(v) or not 0.0 < v <= 1.0:
        raise GoalError(
            ErrorCode.INVALID_SCALING, f"{name} = {v}: must be in (0, 1] (0 = the default)"
        )
    return v


def resolve_period(value: float, default: float) -> float:
    """The PVT knot spacing (s): 0 means ``default``; else whole ms in 1..255 ms.

    Raises:
        GoalError: INVALID_PERIOD for anything else (non-finite, negative, not whole ms,
            outside 1..255 ms).
    """
    v = float(value)
    if v == 0.0:
        v = float(default)
    ms = whole_milliseconds(v)
    if ms is None or not MIN_PERIOD_MS <= ms <= MAX_PERIOD_MS:
        raise GoalError(
            ErrorCode.INVALID_PERIOD,
            f"period = {v} s: must be a whole number of milliseconds in "
            f"{MIN_PERIOD_MS}..{MAX_PERIOD_MS} ms (0 = the default)",
        )
    return ms / 1000.0


def resolve_max_deviation(value: float) -> Optional[float]:
    """The knot tolerance (m): 0 = off (``None``), otherwise a positive finite distance.

    Raises:
        GoalError: INVALID_GOAL_CONSTRAINTS for a negative or non-finite value.
    """
    v = float(value)
    if not math.isfinite(v) or v < 0.0:
        raise GoalError(
            ErrorCode.INVALID_GOAL_CONSTRAINTS,
            f"max_deviation = {v} m: must be finite and >= 0 (0 = fixed period)",
        )
    return v if v > 0.0 else None


def resolve_time_law(name: str, allowed: Sequence[str], default: str) -> str:
    """The time law: empty means ``default``, otherwise one of ``allowed``.

    Raises:
        GoalError: INVALID_TIME_LAW for any other name.
    """
    law = str(name).strip()
    if not law:
        return default
    if law not in allowed:
        raise GoalError(
            ErrorCode.INVALID_TIME_LAW,
            f"time_law {name!r} is not one of {', '.join(allowed)} (empty = {default})",
        )
    return law


def _timing_fields(
    config: ServerConfig,
    velocity_scaling: float,
    acceleration_scaling: float,
    time_law: str,
    time_laws: Sequence[str],
    default_law: str,
    period: float,
    max_deviation: float,
) -> Dict[str, Any]:
    """The scalings, time law, period and knot tolerance of a goal, defaults applied.

    Checked in the order max_deviation, scalings, time law, period (the first bad one raises).

    Raises:
        GoalError: a value outside its range (named), as the ``resolve_*`` functions do.
    """
    max_dev = resolve_max_deviation(max_deviation)
    return {
        "velocity_scaling": resolve_scaling(
            velocity_scaling, config.default_velocity_scaling, "velocity_scaling"
        ),
        "acceleration_scaling": resolve_scaling(
            acceleration_scaling, config.default_acceleration_scaling, "acceleration_scaling"
        ),
        "time_law": resolve_time_law(time_law, time_laws, default_law),
        "period": resolve_period(period, config.default_period),
        "max_deviation": max_dev,
    }


def _check_tool_roll_mode(mode: int, value: float) -> ToolRollMode:
    try:
        resolved = ToolRollMode(int(mode))
    except ValueError:
        raise GoalError(
            ErrorCode.INVALID_TOOL_ROLL_MODE,
            f"tool_roll_mode {mode} is not one of 0 (HOLD), 1 (VALUE), 2 (AUTO)",
        ) from None
    if resolved is ToolRollMode.VALUE and not math.isfinite(float(value)):
        raise GoalError(ErrorCode.INVALID_GOAL_CONSTRAINTS, f"tool_roll = {value}: must be finite")
    return resolved


# ---------------------------------------------------------------------------------- goals
@dataclass(frozen=True)
class LinearGoal:
    """A checked MoveLinear goal (or plan_linear request); defaults already applied.

    Attributes:
        target: 4x4 pose of tool0 in base_link, or the offset from the start pose when
            ``relative``.
        relative: the target is an offset (position added, rotation applied in base_link).
        tool_roll_mode: what the tool roll does along the line.
        tool_roll: the goal tool roll for :attr:`ToolRollMode.VALUE` (rad).
        velocity_scaling, acceleration_scaling: in (0, 1].
        time_law: one of the planner's linear laws.
        period: PVT knot spacing (s), whole ms.
        max_deviation: knot tolerance (m), or ``None`` for the fixed period.
    """

    target: np.ndarray
    relative: bool
    tool_roll_mode: ToolRollMode
    tool_roll: float
    velocity_scaling: float
    acceleration_scaling: float
    time_law: str
    period: float
    max_deviation: Optional[float]


@dataclass(frozen=True)
class JointGoal:
    """A checked MoveJoints goal; defaults already applied.

    Attributes:
        positions: (7,) goal joints in the robot's joint order (m, rad).
        velocity_scaling, acceleration_scaling: in (0, 1].
        time_law: one of the planner's joint laws.
        period: PVT knot spacing (s), whole ms.
        max_deviation: knot tolerance (m), or ``None`` for the fixed period.
    """

    positions: np.ndarray
    velocity_scaling: float
    acceleration_scaling: float
    time_law: str
    period: float
    max_deviation: Optional[float]


def check_linear_goal(
    frame_id: str,
    position: Sequence[float],
    orientation: Sequence[float],
    relative: bool,
    tool_roll_mode: int,
    tool_roll: float,
    velocity_scaling: float,
    acceleration_scaling: float,
    time_law: str,
    period: float,
    max_deviation: float,
    config: ServerConfig,
    time_laws: Sequence[str],
) -> LinearGoal:
    """Check the fields of a MoveLinear goal and apply the server's defaults.

    Args:
        frame_id: ``target.header.frame_id``.
        position: ``target.pose.position`` (x, y, z), m.
        orientation: ``target.pose.orientation`` (x, y, z, w).
        relative: the goal's ``relative``.
        tool_roll_mode: one of :class:`ToolRollMode`.
        tool_roll: rad, used with :attr:`ToolRollMode.VALUE`.
        velocity_scaling: (0, 1], 0 = default.
        acceleration_scaling: (0, 1], 0 = default.
        time_law: empty = default.
        period: s, 0 = default.
        max_deviation: m, 0 = off.
        config: the server's parameters (the defaults).
        time_laws: the planner's linear time laws.

    Returns:
        The checked goal.

    Raises:
        GoalError: FRAME_TRANSFORM_FAILURE; INVALID_GOAL_CONSTRAINTS (non-finite pose, zero
            or non-unit quaternion); INVALID_TOOL_ROLL_MODE; INVALID_GOAL_CONSTRAINTS
            (non-finite tool_roll with VALUE, bad max_deviation); INVALID_SCALING;
            INVALID_TIME_LAW; INVALID_PERIOD; checked in that order.
    """
    try:
        check_frame(str(frame_id), BASE_FRAME)
    except FrameError as exc:
        raise GoalError(ErrorCode.FRAME_TRANSFORM_FAILURE, f"target: {exc}") from None
    try:
        target = pose_to_matrix(position, orientation)
    except InvalidPoseError as exc:
        raise GoalError(ErrorCode.INVALID_GOAL_CONSTRAINTS, f"target: {exc}") from None
    mode = _check_tool_roll_mode(tool_roll_mode, tool_roll)
    timing = _timing_fields(
        config,
        velocity_scaling,
        acceleration_scaling,
        time_law,
        time_laws,
        config.default_linear_time_law,
        period,
        max_deviation,
    )
    return LinearGoal(
        target=target,
        relative=bool(relative),
        tool_roll_mode=mode,
        tool_roll=float(tool_roll),
        **timing,
    )


def check_joint_goal(
    names: Sequence[str],
    positions: Sequence[float],
    joint_names: Sequence[str],
    velocity_scaling: float,
    acceleration_scaling: float,
    time_law: str,
    period: float,
    max_deviation: float,
    config: ServerConfig,
    time_laws: Sequence[str],
) -> JointGoal:
    """Check the fields of a MoveJoints goal and apply the server's defaults.

    Args:
        names: the goal's ``joint_names``: every robot joint once, any order.
        positions: the goal's ``positions``, same order (m, rad).
        joint_names: the robot's joint order.
        velocity_scaling: (0, 1], 0 = default.
        acceleration_scaling: (0, 1], 0 = default.
        time_law: empty = default.
        period: s, 0 = default.
        max_deviation: m, 0 = off.
        config: the server's parameters (the defaults).
        time_laws: the planner's joint time laws.

    Returns:
        The checked goal, positions in the robot's joint order.

    Raises:
        GoalError: INVALID_JOINT_NAMES (lengths differ; unknown, duplicate or missing names),
            INVALID_GOAL_CONSTRAINTS (non-finite positions or max_deviation),
            INVALID_SCALING, INVALID_TIME_LAW, INVALID_PERIOD; checked in that order.
    """
    names = [str(n) for n in names]
    values = [float(v) for v in positions]
    if len(names) != len(values):
        raise GoalError(
            ErrorCode.INVALID_JOINT_NAMES,
            f"goal: {len(names)} joint_names but {len(values)} positions",
        )
    bad = [f"{n}={v}" for n, v in zip(names, values) if not math.isfinite(v)]
    try:
        q = parse_named_joints(names, [0.0] * len(names), joint_names, what="goal")
    except InvalidJointsError as exc:
        raise GoalError(ErrorCode.INVALID_JOINT_NAMES, str(exc)) from None
    if bad:
        raise GoalError(
            ErrorCode.INVALID_GOAL_CONSTRAINTS, "goal: non-finite positions " + ", ".join(bad)
        )
    assert q is not None
    index = {n: i for i, n in enumerate(names)}
    goal = np.array([values[index[n]] for n in joint_names])
    timing = _timing_fields(
        config,
        velocity_scaling,
        acceleration_scaling,
        time_law,
        time_laws,
        config.default_joint_time_law,
        period,
        max_deviation,
    )
    return JointGoal(
        positions=goal,
        **timing,
    )


def start_joints(
    names: Sequence[str],
    positions: Sequence[float],
    joint_names: Sequence[str],
    what: str = "joint_states",
    ignore_unknown: bool = True,
) -> np.ndarray:
    """The start joints in the robot's order from a JointState's names and positions.

    Args:
        names: the message's ``name``.
        positions: its ``position``.
        joint_names: the robot's joint order.
        what: the source's name in the message (``"joint_states"``, ``"start_state"``).
        ignore_unknown: accept names that are not robot joints (a joint_states topic may
            carry others).

    Raises:
        GoalError: INVALID_ROBOT_STATE: lengths differ, robot joints missing or repeated,
            non-finite positions (unknown names too, unless ``ignore_unknown``).
    """
    try:
        q = parse_named_joints(
            names, positions, joint_names, what=what, ignore_unknown=ignore_unknown
        )
    except InvalidJointsError as exc:
        raise GoalError(ErrorCode.INVALID_ROBOT_STATE, str(exc)) from None
    assert q is not None
    return q


def linear_plan_arguments(
    goal: LinearGoal, start_q: np.ndarray, start_T: np.ndarray
) -> Tuple[np.ndarray, Union[float, Tuple[float, float], str]]:
    """The goal pose and the ``tool_roll`` argument of ``plan_linear`` for a start state.

    Args:
        goal: the checked goal.
        start_q: (7,) start joints (the tool roll is the last).
        start_T: 4x4 tool0 pose of ``start_q``.

    Returns:
        ``(goal_T, tool_roll)``: the absolute goal pose (a relative target applied to
        ``start_T``: position added, rotation applied in base_link), and the start tool roll
        (HOLD), the pair (start roll, goal roll) (VALUE), or ``"auto"`` (AUTO).
    """
    if goal.relative:
        goal_T = np.eye(4)
        goal_T[:3, :3] = goal.target[:3, :3] @ start_T[:3, :3]
        goal_T[:3, 3] = start_T[:3, 3] + goal.target[:3, 3]
    else:
        goal_T = np.array(goal.target, dtype=float)
    roll: Union[float, Tuple[float, float], str]
    if goal.tool_roll_mode is ToolRollMode.HOLD:
        roll = float(start_q[-1])
    elif goal.tool_roll_mode is ToolRollMode.VALUE:
        roll = (float(start_q[-1]), float(goal.tool_roll))
    else:
        roll = "auto"
    return goal_T, roll


# ---------------------------------------------------------------------------------- planning
#: Planner exceptions to codes, most specific first.
_PLANNING_CODES: Tuple[Tuple[type, ErrorCode], ...] = (
    (UnreachablePathError, ErrorCode.NO_IK_SOLUTION),
    (LimitExceededError, ErrorCode.JOINT_LIMITS_VIOLATED),
    (SingularPathError, ErrorCode.SINGULARITY),
    (BranchJumpError, ErrorCode.BRANCH_JUMP),
    (InvalidRequestError, ErrorCode.INVALID_GOAL_CONSTRAINTS),
)


def planning_error_code(exc: PlanningError) -> ErrorCode:
    """The result code of a planner exception (PLANNING_FAILED for any other kind)."""
    for kind, code in _PLANNING_CODES:
        if isinstance(exc, kind):
            return code
    return ErrorCode.PLANNING_FAILED


# ---------------------------------------------------------------------------------- the end
def rotation_angle(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Angle (rad, 0..pi) of the rotation between two rotation matrices."""
    c = (float(np.trace(np.asarray(R_a).T @ np.asarray(R_b))) - 1.0) / 2.0
    return math.acos(min(1.0, max(-1.0, c)))


@dataclass(frozen=True)
class Tolerances:
    """Goal tolerances of the measured end of a motion.

    Attributes:
        position: m, tool0 position.
        orientation: rad, tool0 orientation.
        joints: (7,) per joint (m for the legs, rad for the revolute joints).
    """

    position: float
    orientation: float
    joints: np.ndarray

    @classmethod
    def from_config(cls, config: ServerConfig, prismatic: Sequence[bool]) -> Tolerances:
        """The server's tolerances for joints that are prismatic (True) or revolute."""
        return cls(
            config.goal_position_tolerance,
            config.goal_orientation_tolerance,
            np.array(
                [
                    config.goal_joint_tolerance_linear
                    if p
                    else config.goal_joint_tolerance_angular
                    for p in prismatic
                ]
            ),
        )


@dataclass(frozen=True)
class FinalErrors:
    """The measured end of a motion against its goal.

    Attributes:
        joint_error: (7,) measured minus goal joints (m, rad).
        tool_position_error: m; -1 when the forward kinematics failed.
        tool_orientation_error: rad; -1 when the forward kinematics failed.
    """

    joint_error: np.ndarray
    tool_position_error: float
    tool_orientation_error: float

    def violations(self, tolerances: Tolerances, joint_names: Sequence[str]) -> str:
        """What is outside ``tolerances``, in words ("" when everything is inside)."""
        out = []
        for name, err, tol in zip(joint_names, self.joint_error, tolerances.joints):
            if not abs(err) <= tol:
                out.append(f"{name} off by {err:+.6g} (tolerance {tol:g})")
        if self.tool_position_error < 0.0:
            out.append("tool0 pose unknown (forward kinematics failed)")
        else:
            if not self.tool_position_error <= tolerances.position:
                out.append(
                    f"tool0 position off by {self.tool_position_error:.6g} m "
                    f"(tolerance {tolerances.position:g} m)"
                )
            if not self.tool_orientation_error <= tolerances.orientation:
                out.append(
                    f"tool0 orientation off by {self.tool_orientation_error:.6g} rad "
                    f"(tolerance {tolerances.orientation:g} rad)"
                )
        return "; ".join(out)


def final_errors(
    forward: Any, measured_q: np.ndarray, goal_q: np.ndarray, goal_T: np.ndarray
) -> FinalErrors:
    """Errors of the measured joints against the goal joints and the goal pose.

    Args:
        forward: the forward kinematics, ``forward(q) -> 4x4`` (``robot.forward``); a
            ``ValueError`` it raises makes the tool errors -1.
        measured_q: (7,) measured joints.
        goal_q: (7,) goal joints (the plan's last knot).
        goal_T: 4x4 goal pose of tool0.
    """
    joint_error = np.asarray(measured_q, dtype=float) - np.asarray(goal_q, dtype=float)
    try:
        T = forward(measured_q)
    except ValueError:
        return FinalErrors(joint_error, -1.0, -1.0)
    return FinalErrors(
        joint_error,
        float(np.linalg.norm(T[:3, 3] - goal_T[:3, 3])),
        rotation_angle(T[:3, :3], goal_T[:3, :3]),
    )


def progress(elapsed: float, duration: float) -> Tuple[float, float]:
    """Feedback's ``(progress, time_left)`` at ``elapsed`` s after the motion's start time.

    Before the start (``elapsed`` < 0) progress is 0 and the time left includes the wait.
    """
    if duration <= 0.0:
        return (1.0 if elapsed >= 0.0 else 0.0), max(-elapsed, 0.0)
    return min(max(elapsed / duration, 0.0), 1.0), max(duration - elapsed, 0.0)


#: s. Time step of the samples of tool0's planned path (:class:`ToolPath`), as the planner's
#: validation samples it; longer for a motion that would need more than :data:`PATH_SAMPLES`.
PATH_STEP = 0.002
#: Most samples of a :class:`ToolPath`.
PATH_SAMPLES = 20000


@dataclass(frozen=True)
class PathPosition:
    """Where a measured tool0 position is on the planned path.

    Attributes:
        deviation: m, its distance from the path.
        lag: s, the plan's time now minus the time of the path point closest to it (negative:
            ahead of the plan).
        lag_distance: m, the path's length from that closest point to the planned position
            now (negative: ahead).
    """

    deviation: float
    lag: float
    lag_distance: float


class ToolPath:
    """tool0's planned path, sampled in time, and where a measured position is on it.

    The path is the polyline through tool0's planned positions at ``times`` (straight between
    samples: at the :data:`PATH_STEP` of the planner's validation a chord is within a few
    nanometres of the path on the paper's line). A measured position is projected on every
    segment; the nearest point gives the distance from the path, and its time and path length
    the lag behind the plan.

    Args:
        times: (M,) increasing sample times from the motion's start, s.
        points: (M, 3) tool0's planned positions at those times, m (rows that are not finite,
            e.g. a forward kinematics that did not converge, are left out).

    Raises:
        ValueError: shapes that differ, or no finite sample.
    """

    def __init__(self, times: Any, points: Any) -> None:
        t = np.asarray(times, dtype=float)
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        if t.shape != (p.shape[0],):
            raise ValueError(f"times {t.shape} and points {p.shape} differ")
        finite = np.isfinite(t) & np.all(np.isfinite(p), axis=1)
        if not finite.any():
            raise ValueError("no finite sample of the path")
        self.times, self.points = t[finite], p[finite]
        self._segments = np.diff(self.points, axis=0)
        self._length2 = np.einsum("ij,ij->i", self._segments, self._segments)
        self.arc = np.concatenate(([0.0], np.cumsum(np.sqrt(self._length2))))

    @classmethod
    def of_plan(cls, plan: Any, forward_many: Any) -> ToolPath:
        """The path of a :class:`~hybrid_trajectory.plan.Plan`.

        tool0 of the drives' interpolation of its knots (``plan.sample``) through
        ``forward_many`` (``(M, 7)`` joints to ``(M, 4, 4)`` poses, ``robot.forward_many``).
        """
        duration = float(plan.duration)
        n = max(1, min(int(math.ceil(duration / PATH_STEP)), PATH_SAMPLES))
        times = np.linspace(0.0, duration, n + 1)
        q, _ = plan.sample(times)
        return cls(times, np.asarray(forward_many(q))[:, :3, 3])

    def locate(self, position: Any, at: float) -> PathPosition:
        """Where ``position`` (m) is, against the planned position at time ``at`` (s)."""
        p = np.asarray(position, dtype=float)
        t = min(max(float(at), float(self.times[0])), float(self.times[-1]))
        along = float(np.interp(t, self.times, self.arc))
        if self._segments.shape[0] == 0:
            return PathPosition(
                float(np.linalg.norm(p - self.points[0])), t - self.times[0], along
            )
        offset = p - self.points[:-1]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.einsum("ij,ij->i", offset, self._segments) / self._length2
        u = np.clip(np.nan_to_num(u, nan=0.0), 0.0, 1.0)
        nearest = self.points[:-1] + u[:, None] * self._segments
        distance = np.linalg.norm(p - nearest, axis=1)
        i = int(np.argmin(distance))
        t_near = self.times[i] + u[i] * (self.times[i + 1] - self.times[i])
        s_near = self.arc[i] + u[i] * (self.arc[i + 1] - self.arc[i])
        return PathPosition(float(distance[i]), float(t - t_near), float(along - s_near))


class StampSequencer:
    """Unique, strictly increasing ``header.stamp`` values (ns) for published trajectories.

    The driver echoes a trajectory's stamp in every MotionStatus about it; the server knows
    its trajectory by that stamp, so two trajectories must never share one (e.g. two goals
    within the clock's resolution).
    """

    def __init__(self) -> None:
        self._last = 0
        self._lock = threading.Lock()

    def next(self, wanted_ns: int) -> int:
        """``wanted_ns``, or 1 ns after the previous stamp if that is not earlier."""
        with self._lock:
            stamp = max(int(wanted_ns), self._last + 1)
            self._last = stamp
            return stamp


def split_stamp(ns: int) -> Tuple[int, int]:
    """``(sec, nanosec)`` of a time in ns (a builtin_interfaces/Time's fields)."""
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return sec, nanosec


def code_name(code: int) -> str:
    """The name of a result code (the number for an unknown one)."""
    try:
        return ErrorCode(code).name
    except ValueError:
        return str(code)


#: {name: value} of every code (for the interface consistency test and the docs).
ERROR_CODES: Dict[str, int] = {c.name: int(c.value) for c in ErrorCode}

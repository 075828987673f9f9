"""Which of the driver's motion statuses are about the server's trajectory (no rclpy).

The states are those of hybrid_interfaces/MotionStatus (:class:`MotionState` takes its values
from the message's constants; the message module needs no rclpy).

The EPOS2 driver numbers every trajectory it receives (``MotionStatus.trajectory_seq``) and
echoes its ``header.stamp`` (``trajectory_stamp``) in every status about it; ``active_seq``
names the trajectory the drives execute. The server stamps each trajectory it publishes with a
unique time (:class:`~hybrid_trajectory.server_goals.StampSequencer`), so a
:class:`TrajectoryTracker` learns the driver's number from the first status with that stamp and
then ends on a final state of that number (FINISHED, FAULT, HALTED, REPLACED, REJECTED), or
when a newer trajectory took over (a status with a higher number whose ``active_seq`` is not
this one: MotionStatus.msg's rule). A FAULT of any trajectory ends it too: a fault halts every
drive. :class:`DriverMonitor` keeps the latest status and whether the drives are in fault.

:func:`verdict` turns how a trajectory ended into the goal's result code (or "judge the end by
the tolerances", or "publish it once more"). The statuses are read through :class:`StatusView`
(plain values), so the rules are unit-tested without ROS messages. :func:`driver_conflict`
says, from the ROS graph's endpoints of the driver's topics, whether a second driver (or a bag
replaying statuses) shares them.
"""

from __future__ import annotations

import enum
import re
from dataclasses import dataclass
from typing import Any, Optional, Sequence, Tuple

from hybrid_interfaces.msg import MotionStatus  # type: ignore[import-untyped]

from .server_goals import ErrorCode

__all__ = [
    "MotionState",
    "Outcome",
    "StatusView",
    "TrajectoryTracker",
    "DriverMonitor",
    "Verdict",
    "verdict",
    "STATE_TYPES",
    "driver_conflict",
    "MAX_SKIPPED",
    "CURABLE_REFUSALS",
    "later_start_can_cure",
]


class MotionState(enum.IntEnum):
    """``hybrid_interfaces/MotionStatus.state`` values, as the message defines them.

    The values are the message's constants (MotionStatus.msg, the one definition the driver
    and the server share), not copies; the enum adds names for logs and a closed set.
    """

    IDLE = MotionStatus.IDLE
    MOVING = MotionStatus.MOVING
    FINISHED = MotionStatus.FINISHED
    FAULT = MotionStatus.FAULT
    REJECTED = MotionStatus.REJECTED
    HALTED = MotionStatus.HALTED
    REPLACED = MotionStatus.REPLACED


class Outcome(enum.Enum):
    """How a tracked trajectory ended."""

    FINISHED = "finished"
    FAULT = "fault"
    HALTED = "halted"
    REPLACED = "replaced"
    REJECTED = "rejected"
    SUPERSEDED = "superseded"


_FINAL = {
    MotionState.FINISHED: Outcome.FINISHED,
    MotionState.FAULT: Outcome.FAULT,
    MotionState.HALTED: Outcome.HALTED,
    MotionState.REPLACED: Outcome.REPLACED,
    MotionState.REJECTED: Outcome.REJECTED,
}


@dataclass(frozen=True)
class StatusView:
    """The fields of a MotionStatus the server reads.

    Attributes:
        state: a :class:`MotionState` value.
        reason: the driver's reason text.
        trajectory_seq: the driver's number of the trajectory the status is about (0: none).
        stamp_ns: that trajectory's ``header.stamp`` in ns (0: none).
        active_seq: the trajectory the drives execute (0: none).
        node_id: the drive concerned (0: none or several).
        joint: its joint ("" for none).
        start_late: s the drives started after the trajectory's stamp asked (0: on time or
            not started).
    """

    state: int
    reason: str = ""
    trajectory_seq: int = 0
    stamp_ns: int = 0
    active_seq: int = 0
    node_id: int = 0
    joint: str = ""
    start_late: float = 0.0

    @classmethod
    def of(cls, msg: Any) -> StatusView:
        """The view of a ``hybrid_interfaces/MotionStatus`` message (or any look-alike)."""
        stamp = msg.trajectory_stamp
        return cls(
            int(msg.state),
            str(msg.reason),
            int(msg.trajectory_seq),
            int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec),
            int(msg.active_seq),
            int(msg.node_id),
            str(msg.joint),
            float(getattr(msg, "start_late", 0.0)),
        )

    def describe(self) -> str:
        """The state's name, the trajectory and the reason, in words."""
        try:
            name = MotionState(self.state).name
        except ValueError:
            name = f"state {self.state}"
        about = f" (trajectory {self.trajectory_seq})" if self.trajectory_seq else ""
        return f"{name}{about}" + (f": {self.reason}" if self.reason else "")


class TrajectoryTracker:
    """Follows the driver's statuses about one published trajectory.

    Args:
        stamp_ns: the trajectory's ``header.stamp`` (ns), unique per trajectory.

    Attributes:
        stamp_ns: as given.
        seq: the driver's number of the trajectory, 0 until a status names it.
        started: a MOVING status named it.
        outcome: how it ended, ``None`` while it has not.
        final: the status that ended it.
        reports: how many statuses named it.
        start_late: s the drives started after its stamp asked (the driver's latest word).
    """

    def __init__(self, stamp_ns: int) -> None:
        self.stamp_ns = int(stamp_ns)
        self.seq = 0
        self.started = False
        self.outcome: Optional[Outcome] = None
        self.final: Optional[StatusView] = None
        self.reports = 0
        self.start_late = 0.0

    @property
    def done(self) -> bool:
        """The trajectory ended (an :attr:`outcome` is set)."""
        return self.outcome is not None

    def elapsed(self, now_ns: int) -> float:
        """The trajectory's time at ``now_ns`` (the server's clock), s.

        Counted from its stamp, less the time the drives started late (:attr:`start_late`).
        """
        return (int(now_ns) - self.stamp_ns) * 1e-9 - self.start_late

    def _about_this(self, status: StatusView) -> bool:
        if self.seq:
            return status.trajectory_seq == self.seq
        return status.stamp_ns == self.stamp_ns and status.trajectory_seq != 0

    def update(self, status: StatusView) -> bool:
        """Take one status; True when it is about this trajectory or ends it."""
        if self.outcome is not None:
            return False
        if self._about_this(status):
            self.seq = status.trajectory_seq
            self.reports += 1
            if status.state == MotionState.MOVING:
                self.started = True
                self.start_late = max(self.start_late, status.start_late)
            elif status.state in _FINAL:
                self.outcome, self.final = _FINAL[MotionState(status.state)], status
            return True
        if status.state == MotionState.FAULT:  # a fault halts every drive, whatever it names
            self.outcome, self.final = Outcome.FAULT, status
            return True
        if (
            self.seq
            and status.trajectory_seq > self.seq
            and status.active_seq != self.seq
            and status.state != MotionState.IDLE
        ):
            self.outcome, self.final = Outcome.SUPERSEDED, status
            return True
        return False


class DriverMonitor:
    """The driver's latest motion status and its fault, from every status received.

    Attributes:
        latest: the latest status, ``None`` before the first one.
        fault_reason: the reason of the last FAULT, until an IDLE (``~/recover``, cleanup)
            clears it; empty when the drives are not in fault.
        count: statuses received.
    """

    def __init__(self) -> None:
        self.latest: Optional[StatusView] = None
        self.fault_reason = ""
        self.count = 0

    def update(self, status: StatusView) -> None:
        """Take one status."""
        self.latest = status
        self.count += 1
        if status.state == MotionState.FAULT:
            self.fault_reason = status.reason or "drive fault"
        elif status.state == MotionState.IDLE:
            self.fault_reason = ""

    @property
    def faulted(self) -> bool:
        """The drives are in fault (``~/recover`` needed)."""
        return bool(self.fault_reason)


#: s. A refusal about the start of the driver's curve is put down to a late start only for a
#: point due this soon after the trajectory's start: the driver's largest set-up allowance
#: (1 s, docs/driver.md §8.1) plus 0.5 s for the trajectory's way to the driver.
MAX_SKIPPED = 1.5
#: Texts of the driver's refusals (REJECTED reasons) that a later start cures whatever the
#: points (see :func:`later_start_can_cure`).
CURABLE_REFUSALS = ("ends in the past", "into the running motion in time")
_START_SEGMENT = "segment the start ("
_AT_START = re.compile(r"segment point (\d+) -> |point (\d+): first position")


def later_start_can_cure(reason: str, point_times: Optional[Any] = None) -> bool:
    """The driver refused a trajectory for ``reason``: would a later start cure it?

    The driver starts the drives at the receive time plus its set-up allowance (docs/driver.md
    §8.1) and skips the points due before then. When the allowance is longer than the stamp's
    lead, that gives these refusals, which a trajectory stamped further ahead does not meet:

    * ``ends in the past``: every point was due before the drives could start;
    * ``into the running motion in time``: no splice point of the running motion was free;
    * ``segment the start (...) -> point k``: the segment from the drives' start state to the
      first point still ahead is too steep (the points before it were skipped);
    * ``segment point k -> point k+1`` or ``point k: first position ... cannot jump`` with
      k > 0: point k fell on the start (a late start by about k knots), and the first segment
      from there is too steep or point k is off the drives' position. Point k must be due
      within :data:`MAX_SKIPPED` of the start (``point_times``: the trajectory's
      ``time_from_start`` of every point; ``None``: any k).

    Every other refusal (count or joint limits, velocities, the number of points, joint names,
    axes not referenced, homing, a halt) is the same however late the trajectory starts.
    """
    if any(text in reason for text in CURABLE_REFUSALS) or _START_SEGMENT in reason:
        return True
    match = _AT_START.search(reason)
    if match is None:
        return False
    k = int(match.group(1) or match.group(2))
    if k <= 0:
        return False
    return point_times is None or (k < len(point_times) and point_times[k] <= MAX_SKIPPED)


@dataclass(frozen=True)
class Verdict:
    """What a goal's result is, once the driver ended its trajectory.

    Attributes:
        code: the result code; ``None`` for FINISHED (the goal tolerances decide).
        message: the result's message ("" for FINISHED).
        retry: the driver refused the trajectory before sending any of it, for a reason a
            later start can cure (:func:`later_start_can_cure`): publish it once more,
            stamped further ahead.
    """

    code: Optional[ErrorCode]
    message: str = ""
    retry: bool = False


def verdict(
    tracker: TrajectoryTracker,
    *,
    preempted_by: str = "",
    faulted: bool = False,
    may_retry: bool = False,
    point_times: Optional[Any] = None,
) -> Verdict:
    """The result of an ended trajectory (``tracker.done``).

    Args:
        tracker: the trajectory's tracker.
        preempted_by: the id of the goal that preempted this one, "" if none did.
        faulted: the drives are in fault now (the driver monitor's view).
        may_retry: a refusal may still be answered by publishing the trajectory again.
        point_times: the trajectory's ``time_from_start`` of every point (for
            :func:`later_start_can_cure`).

    Returns:
        PREEMPTED when preempted (whatever the driver said); FINISHED: no code; FAULT:
        DRIVER_FAULT; HALTED: HALTED; REPLACED or superseded by a trajectory not from this
        goal: PREEMPTED; REJECTED: DRIVER_FAULT while in fault, DRIVER_NOT_ACTIVE when the
        driver says it is not active, a retry when ``may_retry``, nothing was sent and a later
        start can cure the reason (:func:`later_start_can_cure`), else DRIVER_REJECTED.
        Messages carry the driver's reason.
    """
    final = tracker.final
    reason = final.reason if final is not None else ""
    what = final.describe() if final is not None else "no status"
    outcome = tracker.outcome
    if preempted_by:
        return Verdict(ErrorCode.PREEMPTED, f"preempted by goal {preempted_by}: driver {what}")
    if outcome is Outcome.FINISHED:
        return Verdict(None)
    if outcome is Outcome.FAULT:
        return Verdict(ErrorCode.DRIVER_FAULT, f"driver fault: {reason or what}")
    if outcome is Outcome.HALTED:
        return Verdict(ErrorCode.HALTED, f"motion halted: {reason or what}")
    if outcome in (Outcome.REPLACED, Outcome.SUPERSEDED):
        return Verdict(
            ErrorCode.PREEMPTED,
            f"trajectory {tracker.seq} was replaced by one not from this goal: {what}",
        )
    refused = f"the driver refused the trajectory: {reason or what}"
    if faulted:
        return Verdict(ErrorCode.DRIVER_FAULT, refused)
    if "not active" in reason:
        return Verdict(ErrorCode.DRIVER_NOT_ACTIVE, refused)
    if may_retry and not tracker.started and later_start_can_cure(reason, point_times):
        return Verdict(ErrorCode.DRIVER_REJECTED, refused, retry=True)
    return Verdict(ErrorCode.DRIVER_REJECTED, refused)


#: Message types a driver publishes (its motion status, its joint states): a subscriber of the
#: trajectory topic whose node publishes one of them is a driver; one that publishes neither
#: (a bag recorder, ``ros2 topic echo``, a plot) only observes.
STATE_TYPES = ("hybrid_interfaces/msg/MotionStatus", "sensor_msgs/msg/JointState")


def driver_conflict(
    trajectory_topic: str,
    subscribers: Sequence[Tuple[str, bool]],
    status_topic: str,
    status_publishers: Sequence[str],
) -> str:
    """Why the driver's topics are shared ("" when they are not).

    Args:
        trajectory_topic: the driver's trajectory topic (resolved name).
        subscribers: its subscriptions on the graph: the node's full name and whether that
            node publishes one of :data:`STATE_TYPES` (a driver).
        status_topic: the driver's motion status topic (resolved name).
        status_publishers: the full names of the nodes that publish it.

    Returns:
        One line naming the topic and the nodes when more than one driver subscribes to the
        trajectory topic, or more than one node publishes the statuses (a second driver, or a
        bag replaying them): a trajectory would then move every robot that listens, and
        statuses of another robot would be read as this one's.
    """
    problems = []
    drivers = sorted(name for name, is_driver in subscribers if is_driver)
    if len(drivers) > 1:
        problems.append(
            f"{len(drivers)} drivers subscribe to {trajectory_topic} ({', '.join(drivers)})"
        )
    if len(status_publishers) > 1:
        publishers = ", ".join(sorted(status_publishers))
        problems.append(f"{len(status_publishers)} nodes publish {status_topic} ({publishers})")
    if not problems:
        return ""
    return (
        f"{'; '.join(problems)}: a second stack or a bag replay on this ROS domain? Give each "
        "robot its own namespace or ROS_DOMAIN_ID; nothing was moved"
    )

"""The replay's timing, pure: when each message and each ``/clock`` tick is due.

A bag's messages carry their receive times (bag time, ns). A replay at rate ``R`` that starts
``start_offset`` s into the bag publishes a message recorded at bag time ``t`` at
``(t - t0) / R`` s after the replay began, where ``t0 = bag start + start_offset``; with
``--clock HZ`` it also publishes ``/clock`` every ``1 / HZ`` s of wall time, carrying the bag
time reached, ``t0 + R * elapsed`` (so nodes with ``use_sim_time`` see the bag's time run at
``R`` times real time), from the replay's start to its last message.

:func:`plan_replay` makes the :class:`ReplayPlan`; :meth:`ReplayPlan.events` is the single
time-ordered list the player works through.

What is safe to replay into a graph that may hold a running stack is :func:`select_topics`:
without ``--topics``, a command topic (a trajectory for a driver: old trajectories would move
the live robot) and a topic that someone on the graph publishes already (``/joint_states``
of a running driver: two sources of one state) are left out, and said so; a topic named in
``--topics`` is replayed whatever it is. :func:`zero_header_stamp` is the ``--restamp``
rewrite: ``header.stamp`` set to zero in the serialized bytes (ROS's "now" for a
trajectory), everything else unchanged.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field
from typing import (
    AbstractSet,
    Dict,
    Iterable,
    Iterator,
    List,
    Mapping,
    Optional,
    Sequence,
    Tuple,
    Union,
    cast,
)

from ..errors import ReplayOptionError

__all__ = [
    "COMMAND_TYPES",
    "DEFAULT_CLOCK_HZ",
    "TopicSelection",
    "select_topics",
    "ReplayOptions",
    "ScheduledMessage",
    "ClockTick",
    "ReplayPlan",
    "plan_replay",
    "clock_ticks",
    "zero_header_stamp",
]

#: ``--clock`` without a rate: ticks per second of wall time (ros2 bag play's default).
DEFAULT_CLOCK_HZ = 100.0
#: Message types that command a driver: replayed only when named in ``--topics``.
COMMAND_TYPES = frozenset(
    {
        "trajectory_msgs/msg/JointTrajectory",
        "trajectory_msgs/msg/MultiDOFJointTrajectory",
    }
)


@dataclass(frozen=True)
class TopicSelection:
    """The topics a replay publishes, and the ones it leaves out with the reason.

    Attributes:
        replayed: topics to publish, sorted.
        commands: command topics left out (:data:`COMMAND_TYPES`), sorted.
        live: topics left out because others publish them: topic -> those nodes, sorted.
    """

    replayed: Tuple[str, ...]
    commands: Tuple[str, ...] = ()
    live: Mapping[str, Tuple[str, ...]] = field(default_factory=dict)

    def skipped_line(self) -> str:
        """One line saying what was left out and how to replay it anyway ("" for nothing)."""
        parts = []
        if self.commands:
            parts.append(f"{', '.join(self.commands)} (command topic: old motions)")
        if self.live:
            nodes = sorted({n for ns in self.live.values() for n in ns})
            shown = ", ".join(nodes[:3]) + (f" +{len(nodes) - 3} more" if len(nodes) > 3 else "")
            parts.append(f"{', '.join(sorted(self.live))} (published live by {shown})")
        if not parts:
            return ""
        return f"not replaying {'; '.join(parts)}: name a topic in --topics to replay it anyway"


def select_topics(
    bag_topics: Mapping[str, str],
    named: Optional[Sequence[str]],
    live_publishers: Mapping[str, AbstractSet[str]],
) -> TopicSelection:
    """What a replay publishes (see the module's docstring).

    Args:
        bag_topics: the bag's topics and their types (``sensor_msgs/msg/JointState``).
        named: the ``--topics`` given (each replayed, asked by name); None for none.
        live_publishers: topic -> nodes publishing it on the graph now (the player not
            among them).
    """
    if named is not None:
        return TopicSelection(tuple(sorted(set(named))))
    replayed, commands = [], []
    live: Dict[str, Tuple[str, ...]] = {}
    for topic, msgtype in sorted(bag_topics.items()):
        if msgtype in COMMAND_TYPES:
            commands.append(topic)
        elif live_publishers.get(topic):
            live[topic] = tuple(sorted(live_publishers[topic]))
        else:
            replayed.append(topic)
    return TopicSelection(tuple(replayed), tuple(commands), live)


@dataclass(frozen=True)
class ReplayOptions:
    """What to replay and how fast.

    Attributes:
        rate: playback speed factor (2.0: twice as fast); > 0.
        topics: only these topics; None for every topic of the bag.
        start_offset: s into the bag (from its first message) where the replay starts; >= 0.
        clock_hz: ``/clock`` ticks per second of wall time; None for no ``/clock``.
    """

    rate: float = 1.0
    topics: Optional[Tuple[str, ...]] = None
    start_offset: float = 0.0
    clock_hz: Optional[float] = None

    def check(self, bag_topics: Iterable[str]) -> None:
        """Refuse options that cannot be honoured for a bag with ``bag_topics``.

        Raises:
            ReplayOptionError: a rate, offset or clock rate not finite and positive (offset:
                not negative), or a topic the bag does not have.
        """
        if not (math.isfinite(self.rate) and self.rate > 0.0):
            raise ReplayOptionError(f"--rate {self.rate}: must be a positive number")
        if not (math.isfinite(self.start_offset) and self.start_offset >= 0.0):
            raise ReplayOptionError(
                f"--start-offset {self.start_offset}: must be a number of seconds >= 0"
            )
        if self.clock_hz is not None and not (
            math.isfinite(self.clock_hz) and self.clock_hz > 0.0
        ):
            raise ReplayOptionError(f"--clock {self.clock_hz}: must be a positive rate in Hz")
        if self.topics is not None:
            known = set(bag_topics)
            missing = [t for t in self.topics if t not in known]
            if missing:
                raise ReplayOptionError(
                    f"topic(s) {', '.join(missing)} not in the bag (it has "
                    f"{', '.join(sorted(known)) or 'no topics'})"
                )


@dataclass(frozen=True, order=True)
class ScheduledMessage:
    """A message of the bag, when it is due.

    Attributes:
        due: s after the replay's start (wall time).
        index: position in the bag's time order (keeps equal times in bag order).
        stamp_ns: its bag time.
        topic: its topic.
    """

    due: float
    index: int
    stamp_ns: int = field(compare=False)
    topic: str = field(compare=False)


@dataclass(frozen=True, order=True)
class ClockTick:
    """A ``/clock`` message, when it is due.

    Attributes:
        due: s after the replay's start (wall time).
        stamp_ns: the bag time it carries.
    """

    due: float
    stamp_ns: int


Event = Union[ScheduledMessage, ClockTick]


@dataclass(frozen=True)
class ReplayPlan:
    """The replay's schedule.

    Attributes:
        options: as given.
        start_ns: bag time at the replay's start (bag start + offset).
        messages: the selected messages from ``start_ns`` on, in due order.
        clock: the ``/clock`` ticks (empty without ``clock_hz``).
    """

    options: ReplayOptions
    start_ns: int
    messages: List[ScheduledMessage]
    clock: List[ClockTick]

    @property
    def duration(self) -> float:
        """Wall time from the start to the last message (s); 0 without messages."""
        return self.messages[-1].due if self.messages else 0.0

    def events(self) -> Iterator[Event]:
        """Messages and clock ticks merged in due order (a tick first at equal times).

        A tick at the same time as a message goes first, so that a node with use_sim_time
        has the message's time when the message arrives.
        """
        keyed_ticks = ((t.due, 0, i, t) for i, t in enumerate(self.clock))
        keyed_msgs = ((m.due, 1, m.index, m) for m in self.messages)
        merged = heapq.merge(keyed_ticks, keyed_msgs, key=lambda k: k[:3])
        for _, _, _, event in merged:
            yield cast(Event, event)


def plan_replay(
    stamps: Sequence[Tuple[int, str]], bag_start_ns: int, options: ReplayOptions
) -> ReplayPlan:
    """The schedule of a replay.

    Args:
        stamps: ``(bag time ns, topic)`` of every message of the bag, in time order.
        bag_start_ns: time of the bag's first message (what ``start_offset`` counts from).
        options: what to replay, checked against the bag's topics.

    Raises:
        ReplayOptionError: see :meth:`ReplayOptions.check`; or stamps not in time order.
    """
    options.check({topic for _, topic in stamps})
    start_ns = int(bag_start_ns) + int(round(options.start_offset * 1e9))
    wanted = None if options.topics is None else set(options.topics)
    messages: List[ScheduledMessage] = []
    previous = None
    for index, (stamp, topic) in enumerate(stamps):
        if previous is not None and stamp < previous:
            raise ReplayOptionError(
                f"bag messages out of time order at message {index} ({stamp} < {previous} ns)"
            )
        previous = stamp
        if stamp < start_ns or (wanted is not None and topic not in wanted):
            continue
        due = (stamp - start_ns) * 1e-9 / options.rate
        messages.append(ScheduledMessage(due=due, index=index, stamp_ns=int(stamp), topic=topic))
    clock: List[ClockTick] = []
    if options.clock_hz is not None:
        end_ns = max((m.stamp_ns for m in messages), default=start_ns)
        clock = list(clock_ticks(start_ns, end_ns, options.clock_hz, options.rate))
    return ReplayPlan(options=options, start_ns=start_ns, messages=messages, clock=clock)


def clock_ticks(start_ns: int, end_ns: int, hz: float, rate: float) -> Iterator[ClockTick]:
    """``/clock`` ticks every ``1 / hz`` s of wall time from bag time ``start_ns``.

    Tick ``k`` is due at ``k / hz`` s and carries ``start_ns + k * rate / hz`` s of bag time;
    the last tick is the first one at or after ``end_ns`` (the clock reaches the last
    message's time). The stamps strictly increase.
    """
    if not (hz > 0.0 and rate > 0.0):
        raise ReplayOptionError(f"clock rate {hz} Hz and replay rate {rate} must be positive")
    step_ns = rate / hz * 1e9
    k = 0
    while True:
        stamp = start_ns + int(round(k * step_ns))
        yield ClockTick(due=k / hz, stamp_ns=stamp)
        if stamp >= end_ns:
            return
        k += 1


def zero_header_stamp(data: bytes) -> bytes:
    """The serialized message with its leading ``std_msgs/Header`` stamp set to zero.

    For CDR messages whose first field is a ``std_msgs/msg/Header`` (a JointTrajectory, a
    JointState, ...): bytes 4..11 (after the 4-byte encapsulation header) are the stamp's
    ``int32 sec`` and ``uint32 nanosec``; zero reads the same in either byte order.

    Raises:
        ReplayOptionError: too short to hold a header, or not CDR encapsulated.
    """
    if len(data) < 12:
        raise ReplayOptionError(f"a {len(data)}-byte message cannot hold a header stamp")
    if data[0] != 0 or data[1] not in (0, 1):
        raise ReplayOptionError(
            f"not a CDR message (encapsulation {data[:2].hex()}), cannot restamp it"
        )
    return data[:4] + bytes(8) + data[12:]

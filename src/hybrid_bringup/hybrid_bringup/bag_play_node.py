"""``bag_play DIR [--rate R] [--topics T ...] [--clock [HZ]] [--start-offset S] ...``.

The thin ROS shell of :mod:`.bags.replay`: a node ``bag_play`` creates one publisher per
replayed topic, with the QoS its publishers offered when it was recorded (the bag's
``offered_qos_profiles``; reliable, volatile, depth 10 where there are none), and publishes
each message's stored bytes unchanged at its recorded time scaled by ``1 / R``. With
``--clock`` it publishes ``/clock`` (rosgraph_msgs/Clock) at HZ (default 100) from the
bag's time, so that nodes with ``use_sim_time`` follow the bag. ``--restamp TOPIC ...`` sets
``header.stamp`` to zero in those topics' messages (ROS's "now" for a trajectory: a
replayed trajectory's recorded stamp lies in the past). ``--delay S`` waits before the
first message (for the subscribers to match), ``--wait-for-subscribers`` waits until each
replayed topic has a subscriber. Exits 0 when done; SIGINT/SIGTERM stop it cleanly (exit 0).

Into a running stack it is safe by default (:func:`.bags.replay.select_topics`): without
``--topics`` it first looks at the graph for the discovery wait, then leaves out the command
topics (trajectories: they would move the live robot) and every topic someone publishes
already (a live driver's ``/joint_states``: two sources), in one line; ``--topics`` replays
what it names. ``--clock`` is refused (exit 2) while another node publishes ``/clock``.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import threading
import time
from typing import Any, Dict, List, Optional, Sequence

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args
from rosgraph_msgs.msg import Clock  # type: ignore[import-untyped]

from hybrid_bringup.bringup.graph import GraphSnapshot
from hybrid_bringup.bringup.readiness import DISCOVERY_WAIT, graph_snapshot
from hybrid_bringup.bringup.signals import install_stop_handlers
from hybrid_description.ros_parameters import warn_undeclared_parameters

from .bag_record_node import message_class, rclpy_qos
from .bags.reader import BagMessage, BagReader, BagTopic
from .bags.replay import (
    DEFAULT_CLOCK_HZ,
    ClockTick,
    ReplayOptions,
    ReplayPlan,
    plan_replay,
    select_topics,
    zero_header_stamp,
)
from .bags.writer import TopicQos
from .errors import BagError, ReplayOptionError

#: QoS of a replayed topic whose recording has no offered profile.
DEFAULT_QOS = TopicQos(reliability="reliable", durability="volatile", depth=10)


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    """The command line without its ROS arguments."""
    parser = argparse.ArgumentParser(
        prog="bag_play", description="Replay a rosbag2 bag's messages with their recorded timing."
    )
    parser.add_argument("bag", help="the bag's folder")
    parser.add_argument("-r", "--rate", type=float, default=1.0, help="speed factor (2: twice)")
    parser.add_argument(
        "--topics",
        nargs="+",
        metavar="TOPIC",
        help="only these topics, also command topics and topics published live (default: "
        "every topic but those)",
    )
    parser.add_argument(
        "--clock",
        nargs="?",
        type=float,
        const=DEFAULT_CLOCK_HZ,
        default=None,
        metavar="HZ",
        help=f"publish /clock from the bag's time at HZ (default {DEFAULT_CLOCK_HZ:g})",
    )
    parser.add_argument(
        "--start-offset", type=float, default=0.0, metavar="S", help="start S s into the bag"
    )
    parser.add_argument(
        "--restamp",
        nargs="+",
        default=[],
        metavar="TOPIC",
        help="set header.stamp to zero (now) in these topics' messages",
    )
    parser.add_argument(
        "-d", "--delay", type=float, default=0.0, metavar="S", help="wait S s before playing"
    )
    parser.add_argument(
        "--wait-for-subscribers",
        type=float,
        default=0.0,
        metavar="TIMEOUT",
        help="wait up to TIMEOUT s until every replayed topic has a subscriber",
    )
    args = parser.parse_args(list(argv))
    for name in ("delay", "wait_for_subscribers"):
        value = getattr(args, name)
        if not (math.isfinite(value) and value >= 0.0):
            parser.error(f"--{name.replace('_', '-')} {value}: must be a number of seconds >= 0")
    return args


class BagPlayer(Node):
    """Publishers of the replayed topics (and /clock) and the loop that publishes them.

    The node starts without publishers (:meth:`live_publishers` looks at the graph first);
    :meth:`open` creates them.
    """

    def __init__(self) -> None:
        super().__init__("bag_play")
        self._outputs: Dict[str, Any] = {}
        self._clock_pub: Optional[Any] = None

    def live_publishers(self, wait: float, stop: threading.Event) -> Dict[str, frozenset]:
        """Topic -> the other nodes publishing it, as seen over ``wait`` s (or until stop)."""
        seen = GraphSnapshot()
        end = time.monotonic() + wait
        while True:
            seen = seen.merged(graph_snapshot(self))
            if time.monotonic() >= end or stop.wait(0.1):
                break
        own = self.get_fully_qualified_name()
        return {t: n - {own} for t, n in seen.publishers.items() if n - {own}}

    def open(self, topics: Sequence[BagTopic], clock: bool) -> None:
        """The publishers of ``topics`` (the recorded QoS) and, with ``clock``, of /clock."""
        for topic in topics:
            qos = topic.qos[0] if topic.qos else DEFAULT_QOS
            self._outputs[topic.name] = self.create_publisher(
                message_class(topic.msgtype), topic.name, rclpy_qos(qos)
            )
        if clock:
            self._clock_pub = self.create_publisher(
                Clock, "/clock", QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
            )

    def unmatched(self) -> List[str]:
        """Replayed topics without a subscriber yet."""
        return [t for t, p in self._outputs.items() if p.get_subscription_count() == 0]

    def publish(self, topic: str, data: bytes) -> None:
        """Publish one serialized message."""
        self._outputs[topic].publish(data)

    def tick(self, tick: ClockTick) -> None:
        """Publish one /clock message."""
        assert self._clock_pub is not None
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(tick.stamp_ns, 1_000_000_000)
        self._clock_pub.publish(msg)


def play(
    messages: Sequence[BagMessage],
    plan: ReplayPlan,
    player: BagPlayer,
    restamp: Sequence[str],
    stop: threading.Event,
) -> int:
    """Publish the plan's events on time; returns the messages published.

    Args:
        messages: every message of the bag, in time order (the plan's indices).
        plan: the schedule.
        player: the publishers.
        restamp: topics whose ``header.stamp`` is set to zero.
        stop: set to stop early.
    """
    restamped = set(restamp)
    start = time.monotonic()
    published = 0
    for event in plan.events():
        if isinstance(event, ClockTick):
            if not _sleep_until(start + event.due, stop):
                break
            player.tick(event)
            continue
        message = messages[event.index]
        data = zero_header_stamp(message.data) if message.topic in restamped else message.data
        if not _sleep_until(start + event.due, stop):
            break
        player.publish(message.topic, data)
        published += 1
    return published


def _sleep_until(when: float, stop: threading.Event) -> bool:
    """Sleep until the monotonic time ``when``; False if stopped meanwhile."""
    while True:
        left = when - time.monotonic()
        if stop.is_set():
            return False
        if left <= 0.0:
            return True
        # wake up early and spin the last 2 ms, for a sub-millisecond schedule
        if left > 0.002:
            stop.wait(left - 0.002)
        else:
            time.sleep(0.0002)


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of ``bag_play``; exits 0 when done or stopped, 2 on bad input."""
    full = sys.argv if argv is None else ["bag_play", *argv]
    args = parse_args(remove_ros_args(full)[1:])
    try:
        bag = BagReader(args.bag)
        topics = bag.topics()
        options = ReplayOptions(
            rate=args.rate,
            topics=None if args.topics is None else tuple(args.topics),
            start_offset=args.start_offset,
            clock_hz=args.clock,
        )
        options.check(topics)
        unknown = [t for t in args.restamp if t not in topics]
        if unknown:
            raise BagError(f"--restamp: topic(s) {', '.join(unknown)} not in the bag")
        messages = list(bag.messages())
    except BagError as exc:
        print(f"bag_play: error: {exc}", file=sys.stderr)
        sys.exit(2)

    stop = install_stop_handlers("bag_play", announce=False)
    rclpy.init(args=full, signal_handler_options=SignalHandlerOptions.NO)
    code = 0
    player: Optional[BagPlayer] = None
    try:
        player = BagPlayer()
        warn_undeclared_parameters(player, full)
        live: Dict[str, frozenset] = {}
        if args.topics is None or args.clock is not None:
            live = player.live_publishers(DISCOVERY_WAIT, stop)
        if args.clock is not None and live.get("/clock"):
            raise _Refused(
                f"--clock: /clock is published by {', '.join(sorted(live['/clock']))} "
                "already (two clocks would fight)"
            )
        selection = select_topics(
            {name: t.msgtype for name, t in topics.items()}, args.topics, live
        )
        if selection.skipped_line():
            print(f"bag_play: {selection.skipped_line()}", flush=True)
        if not selection.replayed:
            raise _Refused("nothing to replay: every topic of the bag was left out (above)")
        options = dataclasses.replace(options, topics=selection.replayed)
        plan = plan_replay([(m.stamp_ns, m.topic) for m in messages], bag.start_ns, options)
        if not plan.messages:
            length = (max(m.stamp_ns for m in messages) - bag.start_ns) * 1e-9
            raise _Refused(
                f"--start-offset {args.start_offset:g}: nothing to replay, the bag's last "
                f"message is {length:.3f} s after its first"
            )
        replayed = sorted({m.topic for m in plan.messages})
        player.open([topics[t] for t in replayed], args.clock is not None)
        if args.wait_for_subscribers > 0.0:
            end = time.monotonic() + args.wait_for_subscribers
            while player.unmatched() and time.monotonic() < end and not stop.is_set():
                stop.wait(0.05)
            if player.unmatched():
                print(
                    f"bag_play: no subscriber of {', '.join(player.unmatched())} after "
                    f"{args.wait_for_subscribers:g} s; playing anyway",
                    flush=True,
                )
        if args.delay > 0.0:
            stop.wait(args.delay)
        print(
            f"bag_play: playing {args.bag}: {len(plan.messages)} messages on "
            f"{len(replayed)} topics, {plan.duration:.3f} s at rate {args.rate:g}"
            + (f", /clock at {args.clock:g} Hz" if args.clock is not None else ""),
            flush=True,
        )
        published = play(messages, plan, player, args.restamp, stop)
        print(
            f"bag_play: {'stopped' if stop.is_set() else 'done'}: {published} messages published",
            flush=True,
        )
    except (_Refused, ReplayOptionError) as exc:
        print(f"bag_play: error: {exc}", file=sys.stderr)
        code = 2
    except BagError as exc:
        print(f"bag_play: error: {exc}", file=sys.stderr)
        code = 1
    finally:
        if player is not None:
            player.destroy_node()
        bag.close()
        if rclpy.ok():
            rclpy.shutdown()
    return code


class _Refused(Exception):
    """A replay that would do nothing or harm: one line, exit 2."""


if __name__ == "__main__":
    sys.exit(main())

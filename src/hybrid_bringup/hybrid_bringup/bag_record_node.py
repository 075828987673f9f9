"""``bag_record -o DIR [--all] [TOPIC ...]``: record topics to a rosbag2 bag (MCAP, v9).

The thin ROS shell of :mod:`.bags.writer`: a node ``bag_record`` looks at the ROS graph
every 0.1 s, subscribes (serialized, ``raw=True``) to each selected topic as soon as a
publisher of it appears (later ones too), with the QoS that matches its publishers
(:func:`~.bags.recording.subscription_qos`: a latched, transient-local publisher's kept
message reaches the recorder even if it was published before the recorder started), and
writes every message's bytes as received, stamped with the node's clock at reception
(``use_sim_time`` honoured). Prints one line when recording starts and one per topic
subscribed; on SIGINT or SIGTERM it closes the bag (``metadata.yaml`` written) and exits 0.
An output folder that exists is refused (exit 2), as ``ros2 bag record`` does.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import Any, Dict, List, Optional, Sequence

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args

from hybrid_bringup.bringup.signals import install_stop_handlers
from hybrid_description.ros_parameters import warn_undeclared_parameters

from .bags.recording import normalize_topic, selected, subscription_qos
from .bags.writer import BagWriter, TopicQos
from .errors import BagError, BagExistsError

#: Seconds between two looks at the ROS graph for new topics.
DISCOVERY_PERIOD = 0.1


def message_class(msgtype: str) -> Any:
    """The Python class of ``pkg/msg/Name`` (imported from the installed package).

    Raises:
        BagError: the package or the type cannot be imported.
    """
    try:
        package, kind, name = msgtype.split("/")
        return getattr(importlib.import_module(f"{package}.{kind}"), name)
    except (ValueError, ImportError, AttributeError) as exc:
        raise BagError(f"message type {msgtype} cannot be imported: {exc}") from None


def offered_qos(profile: QoSProfile) -> TopicQos:
    """The rclpy QoS a publisher offers, as the bag stores it."""
    return TopicQos(
        reliability="best_effort"
        if profile.reliability == ReliabilityPolicy.BEST_EFFORT
        else "reliable",
        durability="transient_local"
        if profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
        else "volatile",
        history="keep_all" if profile.history == HistoryPolicy.KEEP_ALL else "keep_last",
        depth=int(profile.depth),
    )


def rclpy_qos(qos: TopicQos) -> QoSProfile:
    """The rclpy QoSProfile of a :class:`TopicQos`."""
    return QoSProfile(
        depth=max(int(qos.depth), 1),
        history=HistoryPolicy.KEEP_ALL if qos.history == "keep_all" else HistoryPolicy.KEEP_LAST,
        reliability=ReliabilityPolicy.BEST_EFFORT
        if qos.reliability == "best_effort"
        else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL
        if qos.durability == "transient_local"
        else DurabilityPolicy.VOLATILE,
    )


class BagRecorder(Node):
    """Subscribes to the selected topics as they appear and writes them to ``writer``.

    Args:
        writer: the open bag.
        topics: absolute topic names to record.
        record_all: record every (non-hidden) topic of the graph too.
    """

    def __init__(self, writer: BagWriter, topics: Sequence[str], record_all: bool) -> None:
        super().__init__("bag_record")
        self.writer = writer
        self.requested = list(topics)
        self.record_all = record_all
        self._recorded: Dict[str, Any] = {}
        self._failed: Dict[str, str] = {}
        # Steady time: with use_sim_time and no /clock yet (a bag_play --clock still waiting
        # for its subscribers) a ROS-time timer would never fire and nothing be subscribed.
        self.create_timer(
            DISCOVERY_PERIOD, self.discover, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )

    def discover(self) -> None:
        """Subscribe to every selected topic that has a publisher and no subscription yet."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self._recorded or topic in self._failed:
                continue
            if not selected(topic, self.requested, self.record_all):
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue  # a subscriber only: wait for a publisher (its QoS, its type)
            msgtype = publishers[0].topic_type
            offered = [offered_qos(p.qos_profile) for p in publishers if p.topic_type == msgtype]
            if len(set(types)) > 1:
                self.get_logger().warning(
                    f"{topic} has several types {sorted(types)}; recording {msgtype}"
                )
            try:
                self._subscribe(topic, msgtype, offered)
            except BagError as exc:
                self._failed[topic] = str(exc)
                print(f"bag_record: not recording {topic}: {exc}", file=sys.stderr, flush=True)

    def _subscribe(self, topic: str, msgtype: str, offered: List[TopicQos]) -> None:
        cls = message_class(msgtype)
        self.writer.add_topic(topic, msgtype, offered)
        qos = subscription_qos(offered)

        def record(data: bytes, topic: str = topic) -> None:
            self.writer.write(topic, data, self.get_clock().now().nanoseconds)

        self._recorded[topic] = self.create_subscription(
            cls, topic, record, rclpy_qos(qos), raw=True
        )
        print(
            f"bag_record: subscribed to {topic} [{msgtype}] ({qos.reliability}, {qos.durability})",
            flush=True,
        )

    def missing(self) -> List[str]:
        """Requested topics not subscribed (yet)."""
        return [t for t in self.requested if t not in self._recorded]


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    """The command line without its ROS arguments (``--ros-args ...``)."""
    parser = argparse.ArgumentParser(
        prog="bag_record",
        description="Record ROS 2 topics to a rosbag2 bag (MCAP storage, metadata version 9).",
    )
    parser.add_argument("-o", "--output", required=True, help="bag folder to create (new)")
    parser.add_argument("-a", "--all", action="store_true", help="record every visible topic")
    parser.add_argument("topics", nargs="*", metavar="TOPIC", help="topics to record")
    args = parser.parse_args(list(argv))
    if not args.topics and not args.all:
        parser.error("give the topics to record, or --all")
    try:
        args.topics = [normalize_topic(t) for t in args.topics]
    except BagError as exc:
        parser.error(str(exc))
    return args


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of ``bag_record``; exits 0 after a clean close, 2 on bad input."""
    full = sys.argv if argv is None else ["bag_record", *argv]
    args = parse_args(remove_ros_args(full)[1:])
    try:
        writer = BagWriter(args.output)
    except BagExistsError as exc:
        print(f"bag_record: error: {exc}", file=sys.stderr)
        sys.exit(2)
    except BagError as exc:
        print(f"bag_record: error: {exc}", file=sys.stderr)
        sys.exit(2)

    stop = install_stop_handlers("bag_record", announce=False)
    rclpy.init(args=full, signal_handler_options=SignalHandlerOptions.NO)
    node: Optional[BagRecorder] = None
    executor = SingleThreadedExecutor()
    code = 0
    try:
        node = BagRecorder(writer, args.topics, args.all)
        warn_undeclared_parameters(node, full)
        executor.add_node(node)
        what = "every topic" if args.all else ", ".join(args.topics)
        print(f"bag_record: recording to {args.output}: {what}", flush=True)
        node.discover()
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.1)
    except BagError as exc:
        print(f"bag_record: error: {exc}", file=sys.stderr)
        code = 1
    finally:
        executor.shutdown()
        missing = node.missing() if node is not None else []
        if node is not None:
            node.destroy_node()
        try:
            writer.close()
        except BagError as exc:
            print(f"bag_record: error: {exc}", file=sys.stderr)
            code = 1
        if rclpy.ok():
            rclpy.shutdown()
    counts = writer.counts
    print(
        f"bag_record: closed {args.output}: {sum(counts.values())} messages on "
        f"{len(counts)} topics" + (f" (never seen: {', '.join(missing)})" if missing else ""),
        flush=True,
    )
    return code


if __name__ == "__main__":
    sys.exit(main())

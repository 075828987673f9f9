"""What the recorder subscribes to and with which QoS (pure: no rclpy).

* :func:`normalize_topic` makes a requested topic absolute (``joint_states`` ->
  ``/joint_states``), as the recorder's node sits in the root namespace.
* :func:`selected` says whether a topic of the graph is recorded: one of the requested
  topics, or with ``--all`` every topic but the hidden ones (a name part starting with
  ``_``, such as an action's ``_action/feedback``), as ``ros2 bag record --all`` does.
* :func:`subscription_qos` is the QoS that receives everything the publishers offer, as
  rosbag2's recorder adapts it: reliable only if every publisher is reliable (a reliable
  subscription does not match a best-effort publisher), transient local only if every
  publisher is (then the messages a publisher keeps for late joiners, e.g. a latched
  ``motion_status``, are delivered to the recorder too), and a history at least as deep as
  the deepest publisher's.
"""

from __future__ import annotations

import re
from typing import Iterable, Sequence

from ..errors import BagError
from .writer import TopicQos

__all__ = ["MIN_DEPTH", "normalize_topic", "selected", "is_hidden", "subscription_qos"]

#: Smallest history depth of a recording subscription.
MIN_DEPTH = 100


#: An absolute ROS topic name: tokens of letters, digits and ``_``, none starting with a digit.
_NAME = re.compile(r"(/[A-Za-z_][A-Za-z0-9_]*)+")


def normalize_topic(name: str) -> str:
    """The absolute form of a requested topic name.

    Raises:
        BagError: an empty name, or one with characters ROS names do not allow.
    """
    stripped = name.strip()
    if not stripped or stripped == "/":
        raise BagError(f"topic name {name!r} is empty")
    absolute = stripped if stripped.startswith("/") else "/" + stripped
    if not _NAME.fullmatch(absolute):
        raise BagError(
            f"topic name {name!r} is not a valid ROS name (tokens of letters, digits and _, "
            "not starting with a digit, between single /)"
        )
    return absolute


def is_hidden(topic: str) -> bool:
    """True for a hidden topic (a part of its name starts with ``_``)."""
    return any(part.startswith("_") for part in topic.split("/") if part)


def selected(topic: str, requested: Iterable[str], record_all: bool) -> bool:
    """Whether ``topic`` (absolute) is recorded."""
    if topic in set(requested):
        return True
    return record_all and not is_hidden(topic)


def subscription_qos(offered: Sequence[TopicQos]) -> TopicQos:
    """The QoS of a recording subscription to publishers offering ``offered``.

    Without publishers (none known yet): reliable, volatile.
    """
    if not offered:
        return TopicQos(reliability="reliable", durability="volatile", depth=MIN_DEPTH)
    reliable = all(q.reliability == "reliable" for q in offered)
    latched = all(q.durability == "transient_local" for q in offered)
    return TopicQos(
        reliability="reliable" if reliable else "best_effort",
        durability="transient_local" if latched else "volatile",
        history="keep_last",
        depth=max([MIN_DEPTH, *(q.depth for q in offered)]),
    )

"""Another driver on the ROS graph, from the node's graph queries (no rclpy import).

Two stacks started in one ROS domain share their topic names: the second stack's trajectory
server sends its goals to the first one's driver, and both drivers' statuses arrive mixed.
The node looks at the graph periodically (:meth:`~.driver_node.Epos2DriverNode`) and warns
once per other node that

* publishes this driver's ``~/motion_status`` (a second driver of the same name, a bag
  replaying old statuses, ...), or
* subscribes to this driver's ``~/joint_trajectory`` and publishes a motion status of its
  own: another driver, which would move on every trajectory sent to this one (a recorder
  subscribes too, but publishes no motion status).
"""

from __future__ import annotations

from typing import Callable, Dict, Iterable, List

__all__ = ["MOTION_STATUS_TYPE", "full_name", "other_nodes", "other_drivers"]

#: The type of a driver's ``~/motion_status``.
MOTION_STATUS_TYPE = "hybrid_interfaces/msg/MotionStatus"


def full_name(name: str, namespace: str) -> str:
    """``/ns/name`` of a node's name and namespace (``/name`` in the root namespace)."""
    return namespace.rstrip("/") + "/" + name


def other_nodes(endpoint_nodes: Iterable[str], own: str) -> List[str]:
    """The nodes of a topic's endpoints without this one (one entry of ``own`` removed).

    Args:
        endpoint_nodes: the full name of each endpoint's node (a node with two endpoints,
            or two nodes of the same name, appear twice).
        own: this node's full name.
    """
    nodes = list(endpoint_nodes)
    if own in nodes:
        nodes.remove(own)
    return nodes


def other_drivers(
    own: str,
    status_topic: str,
    status_publishers: Iterable[str],
    trajectory_topic: str,
    trajectory_subscribers: Iterable[str],
    publishes_status: Callable[[str], bool],
) -> Dict[str, str]:
    """Every other node that looks like a second driver, with one warning line about it.

    Args:
        own: this driver's full name (``/epos2_driver``).
        status_topic: its motion status topic.
        status_publishers: the full names of that topic's publishers' nodes (this one too).
        trajectory_topic: its trajectory topic.
        trajectory_subscribers: the full names of that topic's subscribers' nodes.
        publishes_status: whether a node publishes a topic of :data:`MOTION_STATUS_TYPE`.

    Returns:
        ``{node: line}``; empty when this driver is alone.
    """
    found: Dict[str, str] = {}
    for node in other_nodes(status_publishers, own):
        if node == own:
            found[node] = f"a second {own} is on the graph (another stack in this ROS domain?)"
        else:
            found.setdefault(node, f"{node} also publishes {status_topic}: statuses mix")
    for node in other_nodes(trajectory_subscribers, own):
        if node in found or not (node == own or publishes_status(node)):
            continue
        found[node] = f"another driver, {node}, takes {trajectory_topic} too"
    return found

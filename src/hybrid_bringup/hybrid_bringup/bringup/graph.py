"""Another stack on the graph: the names a bring-up is about to use, and who has them (no rclpy).

Two stacks in one ROS domain and namespace share every topic: a ``demo`` started beside a
running ``bringup`` sent its goal to the running server, whose robot moved. So ``bringup``
and ``demo`` look at the graph before they start anything (:meth:`.readiness.StackProbe.
observe_graph` gathers a :class:`GraphSnapshot` over a discovery wait) and refuse with one
line when :func:`conflicts` finds one of their names there:

* a node of the stack (``<ns>/epos2_driver``, ``<ns>/ik_server``, ``<ns>/trajectory_server``,
  ``/bag_record`` when recording), or a service served under one of those names (a client that
  waits for the stack to come up is none);
* a publisher of a topic only the stack's driver publishes (``<ns>/joint_states``,
  ``<ns>/epos2_driver/motion_status``): a second driver, a bag replay, someone's own node;
* another bring-up's or demo's probe node in the same namespace (:data:`PROBE_PREFIXES`): a
  stack that is starting right now and has no node up yet.

Subscribers are not conflicts (a recorder, RViz or a plot of ``joint_states`` may run first).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Dict, FrozenSet, List, Mapping, Sequence, Tuple

from .config import BringupConfig

__all__ = [
    "PROBE_PREFIXES",
    "DRIVER_NODE",
    "GraphSnapshot",
    "StackNames",
    "UNKNOWN_NODE",
    "conflicts",
    "join_name",
    "node_fqn",
    "probe_name",
    "stack_names",
]

#: The probe nodes of ``bringup`` and ``demo`` are named ``_<prog>_<pid>``: hidden (``ros2
#: node list`` leaves them out), one per process, so that two never share a name.
PROBE_PREFIXES = ("_bringup_", "_demo_")
#: The driver node's name (both executables of the driver, with and without the simulator).
DRIVER_NODE = "epos2_driver"
#: The node name of each process of :data:`.config.NODE_NAMES`, and of the recorder.
NODE_OF_PROCESS = {
    "driver": DRIVER_NODE,
    "ik_server": "ik_server",
    "trajectory_server": "trajectory_server",
}
#: How a publisher whose node's name is not known yet is named (rmw's ``_NODE_NAME_UNKNOWN_``).
UNKNOWN_NODE = "a node not yet named"
#: The recorder's node (absolute: its topics are absolute, it runs outside the namespace).
RECORDER_NODE = "/bag_record"


def join_name(namespace: str, name: str) -> str:
    """``namespace`` (``""``, ``"/"`` or ``"/robot1"``) and a relative ``name``, absolute."""
    return f"{namespace.rstrip('/')}/{name.lstrip('/')}"


def node_fqn(config: BringupConfig, process: str) -> str:
    """The fully qualified node name of ``process`` (``driver``, ...) under the namespace."""
    return join_name(config.namespace, NODE_OF_PROCESS[process])


def probe_name(prog: str, pid: int = 0) -> str:
    """The probe node's name of ``prog`` (``bringup``, ``demo``) in this process."""
    return f"_{prog}_{pid or os.getpid()}"


@dataclass(frozen=True)
class StackNames:
    """What a bring-up is about to put on the graph, and what only it may publish.

    Attributes:
        namespace: the stack's namespace (``""`` for the root).
        nodes: fully qualified names of its nodes.
        state_topics: topics only its driver publishes (another publisher mixes two robots).
    """

    namespace: str
    nodes: Tuple[str, ...]
    state_topics: Tuple[str, ...]


def stack_names(config: BringupConfig) -> StackNames:
    """The names of ``config``'s stack (the enabled nodes, the recorder when recording)."""
    nodes = [node_fqn(config, p) for p in NODE_OF_PROCESS if config.node(p).enabled]
    if config.record.enabled:
        nodes.append(RECORDER_NODE)
    topics: Tuple[str, ...] = ()
    if config.node("driver").enabled:
        topics = (
            config.topic("joint_states"),
            config.topic(f"{DRIVER_NODE}/motion_status"),
        )
    return StackNames(config.namespace, tuple(nodes), topics)


@dataclass
class GraphSnapshot:
    """What one node saw of the graph (the union of its looks over the discovery wait).

    Attributes:
        nodes: fully qualified node names.
        publishers: topic -> fully qualified names of the nodes publishing it.
        services: names of services that have a server.
    """

    nodes: FrozenSet[str] = frozenset()
    publishers: Mapping[str, FrozenSet[str]] = field(default_factory=dict)
    services: FrozenSet[str] = frozenset()

    def merged(self, newer: "GraphSnapshot") -> "GraphSnapshot":
        """Both snapshots' names together (a node seen once counts).

        A publisher whose node was not yet known (:data:`UNKNOWN_NODE`: its endpoint came
        before its node's name) counts only if it is still unknown in ``newer``.
        """
        publishers: Dict[str, FrozenSet[str]] = {
            topic: nodes - {UNKNOWN_NODE} for topic, nodes in self.publishers.items()
        }
        for topic, nodes in newer.publishers.items():
            publishers[topic] = publishers.get(topic, frozenset()) | nodes
        return GraphSnapshot(
            self.nodes | newer.nodes,
            {t: p for t, p in publishers.items() if p},
            self.services | newer.services,
        )


def conflicts(names: StackNames, graph: GraphSnapshot, own_node: str = "") -> List[str]:
    """What of ``names`` is on ``graph`` already, as short phrases; empty when nothing is.

    A node of the stack is taken when it is on the graph or serves a service under its
    name (the services can be seen before the node's name); the driver's state topics count
    when someone else publishes them; another probe in the namespace is named by its
    program and process id (``bringup pid 4242``).

    Args:
        names: the stack about to start.
        graph: what is on the graph.
        own_node: the fully qualified name of the node that looked (not a conflict).
    """
    found = [
        n
        for n in names.nodes
        if n in graph.nodes or any(s.startswith(n + "/") for s in graph.services)
    ]
    for topic in names.state_topics:
        others = sorted(graph.publishers.get(topic, frozenset()) - set(names.nodes) - {own_node})
        if others:
            found.append(f"{topic} published by {', '.join(_short(others))}")
    prefix = join_name(names.namespace, "")
    for node in sorted(graph.nodes):
        base = node[len(prefix) :]
        if node == own_node or not node.startswith(prefix) or "/" in base:
            continue
        for probe in PROBE_PREFIXES:
            if base.startswith(probe):
                found.append(f"{probe.strip('_')} pid {base[len(probe) :]}")
    return found


def _short(items: Sequence[str], most: int = 3) -> List[str]:
    """At most ``most`` items, then ``+N more``."""
    out = list(items[:most])
    if len(items) > most:
        out.append(f"+{len(items) - most} more")
    return out

"""Waiting until the stack's nodes are up, through DDS (the ROS shell of the bring-up).

:class:`StackProbe` holds an rclpy node (in its own context) with the clients a check needs;
:meth:`StackProbe.wait_until_up` waits for each process of a :class:`~.processes.Supervisor`
in turn, while watching that none of them exits and that no stop was requested:

* driver: ``~/get_state`` answers; with ``autostart`` true, the lifecycle state is
  *active* and ``joint_states`` arrive (the simulated drives are homed by then);
* ik_server: ``~/compute_ik`` and ``~/compute_fk`` are served;
* trajectory_server: the ``~/move_linear`` action server and ``~/plan_linear`` are available;
* recorder: the ``bag_record`` node is in the graph and has subscribed to every recorded
  topic that has a publisher (so the first trajectory is not missed).

Before anything starts, :meth:`StackProbe.check_graph_free` looks at the graph for the
stack's names (:mod:`.graph`) for :data:`DISCOVERY_WAIT` s: a DDS participant that starts
sees the others after 0 to 2.7 s (30 fresh rclpy nodes on this 2-core machine, Fast DDS: the
others' next announcement), so a shorter look can miss a running stack.
"""

from __future__ import annotations

import threading
import time
from typing import Any, Callable, Dict, List, Optional, Sequence

import rclpy
from lifecycle_msgs.srv import GetState  # type: ignore[import-untyped]
from rcl_interfaces.srv import GetParameters  # type: ignore[import-untyped]
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState  # type: ignore[import-untyped]

from hybrid_interfaces.action import MoveLinear  # type: ignore[import-untyped]
from hybrid_interfaces.srv import ComputeFK, ComputeIK, PlanLinear  # type: ignore[import-untyped]

from ..errors import GraphConflictError, Interrupted, StartupTimeoutError
from .graph import UNKNOWN_NODE, GraphSnapshot, StackNames, conflicts, join_name
from .processes import Supervisor

__all__ = ["DISCOVERY_WAIT", "StackProbe", "graph_snapshot"]

#: s, how long a probe looks at the graph before it may say that a name is free.
DISCOVERY_WAIT = 4.0


def graph_snapshot(node: Node, service_prefixes: Sequence[str] = ()) -> GraphSnapshot:
    """What ``node`` sees of the graph now: nodes, each topic's publishers, served services.

    Only services under ``service_prefixes`` (``/epos2_driver/``...) are looked at, and only
    those with a server (the graph lists a service that has only clients too: a user's client
    waiting for the stack is no second stack).
    """
    nodes = frozenset(join_name(ns, name) for name, ns in node.get_node_names_and_namespaces())
    publishers = {
        topic: frozenset(
            UNKNOWN_NODE
            if info.node_name == "_NODE_NAME_UNKNOWN_"
            else join_name(info.node_namespace, info.node_name)
            for info in node.get_publishers_info_by_topic(topic)
        )
        for topic, _ in node.get_topic_names_and_types()
    }
    services = frozenset(
        name
        for name, _ in node.get_service_names_and_types()
        if name.startswith(tuple(service_prefixes)) and node.count_services(name) > 0
    )
    return GraphSnapshot(nodes, {t: p for t, p in publishers.items() if p}, services)


class StackProbe:
    """An rclpy node that checks the stack's interfaces and spins on demand.

    Args:
        node_name: the probe node's name (:func:`.graph.probe_name`: one per process).
        stop: set by the signal handlers: waits raise :class:`Interrupted`.
        args: rclpy's command line (``--ros-args`` of this process), default none.
        namespace: the stack's namespace (the probe's own: another stack's probe there is
            seen by :meth:`check_graph_free`).
    """

    def __init__(
        self,
        node_name: str,
        stop: threading.Event,
        args: Optional[List[str]] = None,
        namespace: str = "",
    ):
        self.context = rclpy.Context()
        # no rclpy signal handlers: the caller's own ones stop the stack in order
        rclpy.init(
            args=args or [], context=self.context, signal_handler_options=SignalHandlerOptions.NO
        )
        self.node: Node = rclpy.create_node(
            node_name, namespace=namespace or "/", context=self.context
        )
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.stop_event = stop
        self.supervisor: Optional[Supervisor] = None
        self.joint_states: List[Any] = []

    def close(self) -> None:
        """Destroy the node and shut its context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def spin_once(self, timeout: float = 0.05) -> None:
        """Spin the node once; raise if a process died or a stop was requested."""
        if self.stop_event.is_set():
            raise Interrupted("interrupted")
        if self.supervisor is not None:
            self.supervisor.check()
        self.executor.spin_once(timeout_sec=timeout)

    def wait_for(self, predicate: Callable[[], bool], timeout: float, what: str) -> None:
        """Spin until ``predicate()`` is true.

        Raises:
            StartupTimeoutError: naming ``what`` after ``timeout`` s.
            ProcessDiedError: a process of the stack exited meanwhile.
            Interrupted: SIGINT or SIGTERM arrived.
        """
        end = time.monotonic() + timeout
        while True:
            self.spin_once(0.05)
            if predicate():
                return
            if time.monotonic() > end:
                raise StartupTimeoutError(f"{what}: not within {timeout:g} s")

    def call(self, client: Any, request: Any, timeout: float, what: str) -> Any:
        """Call a service, resending it (idempotent requests only) until answered.

        A request sent right after ``service_is_ready`` can be lost while DDS has not yet
        matched the reply direction; it is resent every 2 s.
        """
        end = time.monotonic() + timeout
        while True:
            future = client.call_async(request)
            resend = time.monotonic() + 2.0
            while not future.done() and time.monotonic() < min(resend, end):
                self.spin_once(0.05)
            if future.done():
                return future.result()
            client.remove_pending_request(future)
            if time.monotonic() >= end:
                raise StartupTimeoutError(f"{what}: no answer within {timeout:g} s")

    def check_graph_free(self, names: StackNames, wait: float = DISCOVERY_WAIT) -> None:
        """Look at the graph for ``wait`` s; then refuse if a name of ``names`` was there.

        The whole wait also when something is found early: each process of another stack is
        its own DDS participant, discovered on its own, and the message names all it can.

        Raises:
            GraphConflictError: naming what is there already (one line).
            Interrupted: SIGINT or SIGTERM arrived.
        """
        own = self.node.get_fully_qualified_name()
        prefixes = [n + "/" for n in names.nodes]
        seen = GraphSnapshot()
        end = time.monotonic() + wait
        while True:
            seen = seen.merged(graph_snapshot(self.node, prefixes))
            if time.monotonic() >= end:
                break
            self.spin_once(0.1)
        found = conflicts(names, seen, own)
        if found:
            raise GraphConflictError(found, self.node.get_namespace())

    # --- the checks of each process -------------------------------------------------------

    def wait_until_up(self, supervisor: Supervisor) -> Dict[str, float]:
        """Wait until every process of ``supervisor`` is up; seconds each took from its start.

        Raises:
            StartupTimeoutError, ProcessDiedError, Interrupted: see :meth:`wait_for`.
        """
        self.supervisor = supervisor
        config = supervisor.config
        took: Dict[str, float] = {}
        for spec in supervisor.specs:
            child = supervisor.children[spec.name]
            if spec.name == "driver":
                self._driver_up(spec.node_fqn, config.node("driver").startup_timeout)
            elif spec.name == "ik_server":
                self._ik_server_up(spec.node_fqn, config.node("ik_server").startup_timeout)
            elif spec.name == "trajectory_server":
                timeout = config.node("trajectory_server").startup_timeout
                self._trajectory_server_up(spec.node_fqn, timeout)
            elif spec.name == "recorder":
                self.wait_for(
                    lambda: self._has_node("bag_record"),
                    config.record.startup_timeout,
                    "recorder: node bag_record",
                )
            took[spec.name] = time.monotonic() - child.started_at
        if "recorder" in supervisor.children:
            self._recorder_subscribed(config.record_topics, config.record.startup_timeout)
        return took

    def _has_node(self, name: str, namespace: str = "/") -> bool:
        return (name, namespace) in self.node.get_node_names_and_namespaces()

    def _driver_up(self, fqn: str, timeout: float) -> None:
        get = self.node.create_client(GetState, f"{fqn}/get_state")
        params = self.node.create_client(GetParameters, f"{fqn}/get_parameters")
        try:
            self.wait_for(get.service_is_ready, timeout, f"driver: {fqn}/get_state")
            self.wait_for(params.service_is_ready, timeout, f"driver: {fqn}/get_parameters")
            reply = self.call(
                params, GetParameters.Request(names=["autostart"]), timeout, "driver: parameters"
            )
            autostart = bool(reply.values and reply.values[0].bool_value)
            if not autostart:
                self.call(get, GetState.Request(), timeout, f"driver: {fqn}/get_state")
                return
            state = ""

            def active() -> bool:
                nonlocal state
                state = self.call(get, GetState.Request(), timeout, "driver").current_state.label
                return state == "active"

            try:
                self.wait_for(active, timeout, "driver: autostart (lifecycle state active)")
            except StartupTimeoutError:
                raise StartupTimeoutError(
                    f"driver: autostart did not reach active within {timeout:g} s "
                    f"(state {state or 'unknown'})"
                ) from None
            ns = fqn.rsplit("/", 1)[0]
            sub = self.node.create_subscription(
                JointState, f"{ns}/joint_states", self.joint_states.append, 10
            )
            try:
                self.wait_for(lambda: bool(self.joint_states), timeout, "driver: joint_states")
            finally:
                self.node.destroy_subscription(sub)
        finally:
            self.node.destroy_client(get)
            self.node.destroy_client(params)

    def _ik_server_up(self, fqn: str, timeout: float) -> None:
        clients = [
            self.node.create_client(ComputeIK, f"{fqn}/compute_ik"),
            self.node.create_client(ComputeFK, f"{fqn}/compute_fk"),
        ]
        try:
            for client in clients:
                self.wait_for(client.service_is_ready, timeout, f"ik_server: {client.srv_name}")
        finally:
            for client in clients:
                self.node.destroy_client(client)

    def _trajectory_server_up(self, fqn: str, timeout: float) -> None:
        action = ActionClient(self.node, MoveLinear, f"{fqn}/move_linear")
        plan = self.node.create_client(PlanLinear, f"{fqn}/plan_linear")
        try:
            self.wait_for(
                action.server_is_ready, timeout, f"trajectory_server: {fqn}/move_linear action"
            )
            self.wait_for(plan.service_is_ready, timeout, f"trajectory_server: {fqn}/plan_linear")
        finally:
            action.destroy()
            self.node.destroy_client(plan)

    def _recorder_subscribed(self, topics: Any, timeout: float) -> None:
        def subscribed() -> bool:
            for topic in topics:
                if not self.node.get_publishers_info_by_topic(topic):
                    continue  # recorded as soon as a publisher appears
                nodes = {i.node_name for i in self.node.get_subscriptions_info_by_topic(topic)}
                if "bag_record" not in nodes:
                    return False
            return True

        self.wait_for(subscribed, timeout, "recorder: subscriptions to the recorded topics")

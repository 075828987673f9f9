"""ROS 2 managed node ``epos2_driver``: PVT streams to seven EPOS2 drives over CANopen.

A thin shell around :class:`~.driver.Epos2Driver` (the protocol lives in plain modules).

Life cycle (lifecycle_msgs ``~/change_state``, ``~/get_state``):

* configure: open the bus (``can_interface``, ``can_channel``, ``bitrate``) and pace every
  frame the master sends to the bit rate (:mod:`.pacing`, its backlog sized from the
  interface's ``txqueuelen``), check that every drive answers, start SYNC and the master's
  heartbeat, set the drives' heartbeats (producer and consumer), configure the PDOs, read and
  report every drive's commissioning;
* activate (refused when a drive's commissioning does not fit the description or IPM):
  enable every drive in Interpolated Position Mode;
* deactivate: halt; cleanup: halt, wait for standstill, power stages off, release the bus;
* shutdown (also on SIGINT / SIGTERM): the same controlled stop, a final ``~/motion_status``,
  release the bus; the process then exits 0.

A ``~/change_state`` request for a transition the current state does not have is answered
``success = false`` (:mod:`.lifecycle_requests`); the node keeps running.

Services (std_srvs/Trigger, named as in ros2_canopen): ``~/init`` (configure and activate;
with ``home_on_init`` also home the axes not referenced yet, as ros2_canopen's init homes),
``~/home`` (home every axis not referenced externally, all at once; std_srvs/Trigger because
a homing takes no argument here: the method, offsets and positions are parameters, and the
answer is success with one line per axis), ``~/halt`` (stop the motion or a homing, halt the
drives), ``~/recover`` (fault reset, re-enable). ``~/home`` runs in its own callback group,
so that ``~/halt``, ``/joint_states`` and ``/diagnostics`` go on while the axes home.

Reference before motion: a trajectory that would move an axis that is not referenced is
REJECTED, naming the joints (:mod:`.referencing`); ``/joint_states`` is published only once
every axis is referenced (before that the counts are arbitrary, and a planner would start
from a pose that is not the robot's); ``/diagnostics`` shows every axis' reference.

Topics:

* subscribes ``~/joint_trajectory`` (trajectory_msgs/JointTrajectory) with
  joint_trajectory_controller semantics: any point times, a single goal point, a first point
  after t = 0 (the motion starts from the drives' state), ``header.stamp`` as the start time
  (zero = now), velocities optional (derived when absent), a new trajectory replaces the
  running one from where the drives are, an empty one stops the motion
  (:mod:`.trajectory_plan`, :mod:`.resample`); resampled to whole-millisecond PVT knots and
  validated whole before any frame is sent;
* publishes ``joint_states`` (sensor_msgs/JointState, SI, from position actual, at
  ``joint_state_rate``; relative, so ``/robot1/joint_states`` under ``__ns:=/robot1``),
  ``/diagnostics`` (absolute as in ROS; one status per drive and one for the driver, named
  after the node's fully qualified name, :mod:`.diagnostics`) and ``~/motion_status``
  (hybrid_interfaces/MotionStatus, transient local).

Wall time only: the drives run on it, so ``use_sim_time:=true`` is refused at start-up (exit
code 2, one line; :func:`hybrid_description.ros_parameters.refuse_sim_time`) and a later set
of it is refused too. Timers (joint states, diagnostics, autostart, the graph check) run on
the steady clock; message stamps are system time. Python
``logging`` records of the driver modules go to the node's ROS logger (:mod:`.log_bridge`);
under ``--log-level debug`` the frames the master sends are traced (:mod:`.bus_trace`).

A second driver: every :data:`GRAPH_CHECK_PERIOD` s the node looks at the ROS graph and warns
once per other node that publishes its ``~/motion_status``, or takes its
``~/joint_trajectory`` and publishes a motion status (another driver, e.g. of a second stack
in the same ROS domain), :mod:`.graph_check`.

``~/motion_status`` carries the driver's :class:`~.motion.MotionStatus`: once configured the
driver makes every status, REJECTED included (:meth:`~.driver.Epos2Driver.reject`); the node
makes one itself only while it has no driver (before configure, after cleanup): IDLE, and
REJECTED for a trajectory by the same :func:`~.motion.rejected_status` as the driver.

Parameters: :data:`~.parameters.DRIVER_PARAMETERS` and the robot description keys
``joint_names``, ``actuators.*`` and ``limits.*`` (pass ``--params-file robot.yaml``), which
scale device units to SI.
"""

from __future__ import annotations

import math
import signal
import sys
import threading
import time
import traceback
from types import FrameType
from typing import Any, Callable, Dict, List, Optional, Sequence, Set

import can
import canopen
import rclpy
import rclpy.executors
import rclpy.logging
import rclpy.signals
from diagnostic_msgs.msg import (  # type: ignore[import-untyped]
    DiagnosticArray,
    DiagnosticStatus,
    KeyValue,
)
from lifecycle_msgs.msg import State as LifecycleState  # type: ignore[import-untyped]
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from rclpy.logging import LoggingSeverity
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState  # type: ignore[import-untyped]
from std_srvs.srv import Trigger  # type: ignore[import-untyped]
from trajectory_msgs.msg import JointTrajectory  # type: ignore[import-untyped]

from hybrid_description import ParameterError, RobotDescription, description_from_parameters
from hybrid_description.ros_executor import PoolExecutor, drain
from hybrid_description.ros_parameters import (
    declare_checked_parameters,
    declare_description_parameters,
    refuse_sim_time,
)
from hybrid_interfaces.msg import MotionStatus as MotionStatusMsg  # type: ignore[import-untyped]

from . import log_bridge
from .bus import connect_network
from .bus_trace import FrameTracer, names_from_od
from .diagnostics import DiagnosticEntry, bus_values, drive_entry, driver_entry, since_recover
from .driver import AxisConfig, DriverConfig, DriverState, Epos2Driver
from .errors import (
    BusUnavailableError,
    ConfigError,
    Epos2Error,
    TrajectoryRejected,
)
from .graph_check import MOTION_STATUS_TYPE, full_name, other_drivers
from .lifecycle_requests import resolve_transition
from .motion import (
    MotionState,
    MotionStatus,
    TrajectoryIdentity,
    next_trajectory_seq,
    rejected_status,
)
from .pacing import BusPacer
from .parameters import DRIVER_PARAMETERS
from .protocol.commissioning import parse_accepted_factory_values, parse_overrides
from .protocol.od import build_epos2_od
from .referencing import NOT_CONFIGURED, joint_homings, parse_referenced_externally
from .trajectory_cdr import trajectory_stamp_from_cdr
from .units import axis_scalings

__all__ = ["Epos2DriverNode", "StopRequest", "install_stop_signals", "init", "spin", "main"]

NODE_NAME = "epos2_driver"
#: s between two looks at the graph for a second driver (:mod:`.graph_check`).
GRAPH_CHECK_PERIOD = 2.0

_STATE_LABELS = {
    LifecycleState.PRIMARY_STATE_UNCONFIGURED: "unconfigured",
    LifecycleState.PRIMARY_STATE_INACTIVE: "inactive",
    LifecycleState.PRIMARY_STATE_ACTIVE: "active",
    LifecycleState.PRIMARY_STATE_FINALIZED: "finalized",
}


def _state_label(state_id: int) -> str:
    """Name of a lifecycle primary state ("transitioning" for the transition states)."""
    return _STATE_LABELS.get(state_id, "transitioning")


def _diagnostic_status(entry: DiagnosticEntry) -> DiagnosticStatus:
    """The message of one :class:`~.diagnostics.DiagnosticEntry`."""
    d = DiagnosticStatus()
    d.name, d.hardware_id, d.message = entry.name, entry.hardware_id, entry.message
    d.level = bytes([entry.level])
    d.values = [KeyValue(key=k, value=v) for k, v in entry.values]
    return d


def _steady_clock() -> Clock:
    """The clock of the node's timers: steady (the system clock can jump)."""
    return Clock(clock_type=ClockType.STEADY_TIME)


class Epos2DriverNode(LifecycleNode):
    """The managed node; see the module docstring.

    Args:
        parameter_defaults: defaults that replace those of
            :data:`~.parameters.DRIVER_PARAMETERS` (a parameter file or ``-p`` still wins),
            e.g. the simulated drives' start pose as ``home_position``.
        argv: the process's command line, for the type check of ``-p`` and parameter-file
            values (default ``sys.argv``).
        unset_homing_method: the homing method of every joint when ``homing_method`` is 0
            (none, the default), e.g. 35 for simulated drives that power up at home; ``None``
            (a robot): such joints are not homed, ``~/home`` refuses them.
        **kwargs: passed to :class:`rclpy.lifecycle.LifecycleNode` (``context``,
            ``parameter_overrides``, ...).

    Attributes:
        driver: the device driver while configured, else ``None``.
        network: the canopen network while configured, else ``None``.

    Raises:
        KeyError: ``parameter_defaults`` names a parameter the node does not have.
        ParameterError: a parameter out of its range or of another type (a DescriptionError
            for the robot description's keys), one line per key.
    """

    def __init__(
        self,
        parameter_defaults: Optional[Dict[str, Any]] = None,
        argv: Optional[Sequence[str]] = None,
        unset_homing_method: Optional[int] = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self._unset_homing_method = unset_homing_method
        refuse_sim_time(self)  # the drives run on wall time (a ParameterError: exit 2)
        defaults = dict(parameter_defaults or {})
        unknown = set(defaults) - {p.name for p in DRIVER_PARAMETERS}
        if unknown:
            raise KeyError(f"parameter_defaults: no such driver parameters {sorted(unknown)}")
        # Python logging (driver, master, simulator, canopen) through this node's ROS logger.
        self._log_handler: Optional[log_bridge.RosLogHandler] = log_bridge.install(
            self.get_logger()
        )
        # Every bad value at once, each naming its key (a ParameterError, which main() turns
        # into one line and exit code 2), also a -p or parameter-file value of another type.
        declare_checked_parameters(
            self, [(p.spec, defaults.get(p.name, p.default)) for p in DRIVER_PARAMETERS], argv
        )
        # The robot description, read the way ik_server reads it: every key of robot.yaml as a
        # read-only parameter. A bad one fails configure with the DescriptionError's text.
        self._description_values = declare_description_parameters(self, argv=argv)
        # Serialises lifecycle transitions (services, autostart, the shutdown on a signal).
        self._transition_lock = threading.RLock()
        self._shutdown_reason = ""
        # Per node id: EMCYs of the driver's history acknowledged by the last ~/recover.
        self._emcy_acknowledged: Dict[int, int] = {}
        self._tracer: Optional[FrameTracer] = None
        self.driver: Optional[Epos2Driver] = None
        self.network: Optional[canopen.Network] = None
        self._can_logger: Optional[can.Listener] = None
        self._config: Optional[DriverConfig] = None
        latched = QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self._status_pub = self.create_publisher(MotionStatusMsg, "~/motion_status", latched)
        # joint_states is relative (two robots under /robot1 and /robot2 do not mix);
        # /diagnostics is absolute, as every ROS diagnostics publisher and the aggregator.
        self._joint_pub = self.create_publisher(JointState, "joint_states", 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        # raw: the callback gets the serialized message and the driver's planner thread reads
        # it (trajectory_cdr), so a large trajectory never stalls the executor.
        self._trajectory_sub = self.create_subscription(
            JointTrajectory, "~/joint_trajectory", self._on_trajectory, 10, raw=True
        )
        # ~/init and ~/home in a group of their own: ~/halt, joint states and diagnostics go
        # on while the axes home
        homing_group = MutuallyExclusiveCallbackGroup()
        self.create_service(Trigger, "~/init", self._on_init, callback_group=homing_group)
        self.create_service(Trigger, "~/home", self._on_home, callback_group=homing_group)
        self.create_service(Trigger, "~/halt", self._on_halt)
        self.create_service(Trigger, "~/recover", self._on_recover)
        # rclpy triggers a transition the current state does not have unchecked (RCLError,
        # the process dies): check the request first (lifecycle_requests).
        self._lifecycle_change_state = self._service_change_state.callback
        self._service_change_state.callback = self._on_change_state
        # The hardware loops run on steady time (a jump of the system clock does not stop them).
        self._joint_timer = self.create_timer(
            1.0 / self._p("joint_state_rate"), self._publish_joint_states, clock=_steady_clock()
        )
        self._diag_timer = self.create_timer(
            1.0 / self._p("diagnostics_rate"), self._publish_diagnostics, clock=_steady_clock()
        )
        self._last_error = ""
        self._publish_status(MotionStatus(MotionState.IDLE, "unconfigured"))
        self._autostart_timer = (
            self.create_timer(0.01, self._autostart_once, clock=_steady_clock())
            if self._p("autostart")
            else None
        )
        # a second driver on these topics (another stack in this ROS domain): warned once each
        self._graph_warned: Set[str] = set()
        self._graph_timer = self.create_timer(
            GRAPH_CHECK_PERIOD, self._check_graph, clock=_steady_clock()
        )

    # ------------------------------------------------------------------ helpers
    def _p(self, name: str) -> Any:
        return self.get_parameter(name).value

    def _autostart_once(self) -> None:
        if self._autostart_timer is not None:
            self._autostart_timer.cancel()
            self.destroy_timer(self._autostart_timer)
            self._autostart_timer = None
        result = self._init()
        if not result.success:
            self.get_logger().error(f"autostart failed: {result.message}")

    def _check_graph(self) -> None:
        """Warn once per other node that looks like a second driver (:mod:`.graph_check`)."""

        def publishes_status(node: str) -> bool:
            namespace, _, name = node.rpartition("/")
            try:
                topics = self.get_publisher_names_and_types_by_node(name, namespace or "/")
            except Exception:  # the node left meanwhile
                return False
            return any(MOTION_STATUS_TYPE in types for _, types in topics)

        status_topic = self._status_pub.topic_name
        trajectory_topic = self._trajectory_sub.topic_name
        try:
            found = other_drivers(
                self.get_fully_qualified_name(),
                status_topic,
                [
                    full_name(e.node_name, e.node_namespace)
                    for e in self.get_publishers_info_by_topic(status_topic)
                ],
                trajectory_topic,
                [
                    full_name(e.node_name, e.node_namespace)
                    for e in self.get_subscriptions_info_by_topic(trajectory_topic)
                ],
                publishes_status,
            )
        except Exception:  # the context is shutting down
            return
        for node, line in found.items():
            if node not in self._graph_warned:
                self._graph_warned.add(node)
                self.get_logger().warning(line)

    def _lifecycle_id(self) -> int:
        return self._state_machine.current_state[0]

    def description(self) -> RobotDescription:
        """The robot description built from this node's parameters.

        Raises:
            DescriptionError: naming every bad key.
        """
        return description_from_parameters(
            self._description_values, source=f"{self.get_name()} parameters"
        )

    def build_config(self) -> DriverConfig:
        """The driver configuration from this node's parameters and robot description.

        Raises:
            DescriptionError: a bad robot description key.
            ConfigError: a driver parameter that does not fit (e.g. the node id count).
        """
        description = self.description()
        names = list(description.joint_names)
        node_ids = list(self._p("node_ids"))
        if len(node_ids) != len(names):
            raise ConfigError(
                "node_ids", f"node_ids has {len(node_ids)} entries but joint_names {len(names)}"
            )
        methods = [int(v) for v in self._p("homing_method")]
        if methods == [NOT_CONFIGURED] and self._unset_homing_method is not None:
            methods = [self._unset_homing_method]
        homings = joint_homings(
            names,
            methods,
            [float(v) for v in self._p("home_position")],
            [float(v) for v in self._p("home_offset")],
            float(self._p("homing_speed_scaling")),
            float(self._p("homing_acceleration_scaling")),
        )
        axes = [
            AxisConfig(name, int(node_id), scaling, limits, homing)
            for name, node_id, scaling, limits, homing in zip(
                names, node_ids, axis_scalings(description), description.joint_limits, homings
            )
        ]
        return DriverConfig(
            tuple(axes),
            heartbeat_period=self._p("heartbeat_period"),
            heartbeat_timeout=self._p("heartbeat_timeout"),
            status_timeout=self._p("status_timeout"),
            pvt_period=self._p("pvt_period"),
            sdo_timeout=self._p("sdo_timeout"),
            sync_period=self._p("sync_period"),
            coordinated_halt=bool(self._p("coordinated_halt")),
            master_node_id=int(self._p("master_node_id")),
            master_heartbeat_period=self._p("master_heartbeat_period"),
            master_heartbeat_timeout=self._p("master_heartbeat_timeout"),
            bitrate=int(self._p("bitrate")),
            bus_load_limit=self._p("bus_load_limit"),
            overrides=parse_overrides(self._p("commissioning_overrides"), node_ids),
            accept_factory_values=parse_accepted_factory_values(self._p("accept_factory_values")),
            referenced_externally=parse_referenced_externally(
                self._p("referenced_externally"), names
            ),
            homing_timeout=float(self._p("homing_timeout")),
        )

    def _publish_status(self, status: MotionStatus) -> None:
        msg = MotionStatusMsg()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.state = int(status.state)
        msg.reason = status.reason
        msg.node_id = int(status.node_id)
        msg.joint = status.joint
        msg.points_total = int(status.points_total)
        msg.points_sent = int(status.points_sent)
        msg.trajectory_seq = int(status.seq)
        msg.trajectory_stamp.sec = int(status.stamp[0])
        msg.trajectory_stamp.nanosec = int(status.stamp[1])
        msg.active_seq = int(status.active_seq)
        msg.resampling_error = [float(e) for e in status.resampling_error]
        msg.start_late = float(status.start_late)
        try:
            self._status_pub.publish(msg)
        except Exception:  # context shutting down
            pass
        # FAULT and REJECTED are logged once, by the driver (through the log bridge).

    def release_bus(self) -> None:
        """Clean the driver up and disconnect the bus (and the CAN log), if configured."""
        if self.driver is not None:
            try:
                self.driver.cleanup()
            except Exception as exc:
                self.get_logger().warning(f"driver cleanup: {exc}")
            self.driver = None
        if self.network is not None:
            try:
                self.network.disconnect()
            except Exception as exc:
                self.get_logger().warning(f"bus disconnect: {exc}")
            self.network = None
        if self._can_logger is not None:
            self._can_logger.stop()
            self._can_logger = None
        self._tracer = None
        self._emcy_acknowledged = {}

    def _failed(
        self, text: str, cleanup: Optional[Callable[[], None]] = None
    ) -> TransitionCallbackReturn:
        """Record and log ``configure failed: text``; the FAILURE transition result."""
        self._last_error = f"configure failed: {text}"
        self.get_logger().error(self._last_error)
        if cleanup is not None:
            cleanup()
        return TransitionCallbackReturn.FAILURE

    def _stop_drives(self, reason: str) -> None:
        """Controlled stop (halt, standstill, power off) of the drives, if configured."""
        if self.driver is None:
            return
        try:
            self.driver.stop_and_disable(reason, float(self._p("shutdown_timeout")))
        except Exception as exc:  # the bus may be gone: the release still runs
            self.get_logger().error(f"controlled stop ({reason}) failed: {exc}")

    def _on_change_state(self, request: Any, response: Any) -> Any:
        """``~/change_state``: refuse what the current state does not have, else transition."""
        driver = self.driver
        if driver is not None and driver.homing_in_progress:
            # never wait for a homing here: this thread also serves ~/halt
            self.get_logger().warning(
                "change_state refused: the axes are homing (~/home); ~/halt stops the homing"
            )
            response.success = False
            return response
        with self._transition_lock:
            state_id, label = self._state_machine.current_state
            available = [(t[0], t[1]) for t in self._state_machine.available_transitions]
            choice = resolve_transition(
                request.transition.id, request.transition.label, label, available
            )
            if not choice.accepted:
                self.get_logger().warning(f"change_state refused: {choice.reason}")
                response.success = False
                return response
            self.get_logger().debug(
                f"change_state: {choice.label} ({choice.transition_id}) from {label}"
            )
            request.transition.id, request.transition.label = choice.transition_id, ""
            try:
                return self._lifecycle_change_state(request, response)
            except Exception as exc:  # never let a request end the process
                self.get_logger().error(f"change_state {choice.label} failed: {exc}")
                response.success = False
                return response

    def shut_down(self, reason: str) -> None:
        """Stop the drives in a controlled way and run the lifecycle shutdown transition.

        What SIGINT / SIGTERM do (:func:`spin`): halt, wait (at most ``shutdown_timeout``) for
        standstill, power stages off, a final ``~/motion_status``, shutdown transition,
        release of the bus. Waits for a transition in progress first.

        Args:
            reason: why, e.g. ``SIGINT``; the final status reads ``node shutting down
                (SIGINT): ...``.
        """
        driver = self.driver
        if driver is not None and driver.homing_in_progress:
            driver.halt(f"node shutting down ({reason}) while homing")  # ends ~/home first
        with self._transition_lock:
            self._shutdown_reason = f"node shutting down ({reason})"
            self.get_logger().info(f"{self._shutdown_reason}: stopping the drives")
            try:
                self.trigger_shutdown()  # on_shutdown: the controlled stop, release
            except Exception as exc:  # e.g. already finalized
                self.get_logger().debug(f"shutdown transition not run: {exc}")
            self._stop_drives(self._shutdown_reason)
            self.release_bus()
            try:  # let the final status reach the subscribers before the process ends
                self._status_pub.wait_for_all_acked(Duration(seconds=1.0))
            except Exception:
                pass

    def destroy_node(self) -> None:
        """Release the bus, remove the logging bridge, destroy the node."""
        self.release_bus()
        if self._log_handler is not None:
            log_bridge.uninstall(self._log_handler)
            self._log_handler = None
        super().destroy_node()

    # ------------------------------------------------------------------ life cycle
    def on_configure(self, state) -> TransitionCallbackReturn:
        """Open the bus, configure every drive (see the module docstring)."""
        self.get_logger().debug(f"on_configure (from {state.label})")
        try:
            self._config = self.build_config()
        except (Epos2Error, ValueError) as exc:  # ConfigError, DescriptionError
            return self._failed(f"bad parameters: {exc}")
        interface, channel = self._p("can_interface"), self._p("can_channel")
        log_path = self._p("can_log")
        kwargs: Dict[str, Any] = {}
        if interface == "socketcan":
            pass  # the bit rate of a SocketCAN link is set with `ip link`, not here
        elif interface != "virtual":
            kwargs["bitrate"] = int(self._p("bitrate"))
        if log_path:
            kwargs["receive_own_messages"] = True  # so that the log holds the frames sent too
        try:
            network = connect_network(interface, channel, notifier_cycle=0.05, **kwargs)
        except (BusUnavailableError, ValueError) as exc:
            return self._failed(str(exc))
        network.pacer = BusPacer.for_bus(
            network.bus,
            interface=interface,
            channel=str(channel),
            bitrate=self._config.bitrate,
            synchronous_frames=len(self._config.axes),
            background=self._config.bus_budget.background_fraction,
            send_timeout=self._p("can_send_timeout"),
        )
        self.network = network
        if self.get_logger().is_enabled_for(LoggingSeverity.DEBUG):
            self._trace_bus(network)
        if log_path:
            try:
                self._can_logger = can.Logger(log_path)
            except (OSError, ValueError) as exc:  # ValueError: a suffix python-can cannot write
                return self._failed(
                    f"cannot open can_log {log_path!r}: {exc}", cleanup=self.release_bus
                )
            assert network.notifier is not None  # connected
            network.notifier.add_listener(self._can_logger)
        self.driver = Epos2Driver(
            network,
            self._config,
            on_status=self._publish_status,
            bus_name=f"{interface}:{channel}",
        )
        try:
            self.driver.configure()
        except Exception as exc:
            self.driver = None
            return self._failed(str(exc), cleanup=self.release_bus)
        self._last_error = ""
        self.get_logger().info(
            f"configured {len(self._config.axes)} drives on {interface}:{channel} "
            f"(node ids {[a.node_id for a in self._config.axes]})"
        )
        return TransitionCallbackReturn.SUCCESS

    def _trace_bus(self, network: Any) -> None:
        """Log every frame the master sends at debug level (:mod:`.bus_trace`)."""
        tracer = self._tracer = FrameTracer(names_from_od(build_epos2_od(1)))
        bus_logger = self.get_logger().get_child("bus")

        def observe(can_id: int, data: bytes) -> None:
            for line in tracer.frame(can_id, data, time.monotonic()):
                bus_logger.debug(line)

        network.send_observer = observe

    def on_activate(self, state) -> TransitionCallbackReturn:
        """Enable every drive in Interpolated Position Mode."""
        self.get_logger().debug(f"on_activate (from {state.label})")
        try:
            assert self.driver is not None
            self.driver.activate()
        except Exception as exc:
            self._last_error = f"activate failed: {exc}"
            self.get_logger().error(self._last_error)
            return TransitionCallbackReturn.FAILURE
        self.get_logger().info("drives enabled in Interpolated Position Mode")
        return super().on_activate(state)

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        """Halt the drives."""
        self.get_logger().debug(f"on_deactivate (from {state.label})")
        if self.driver is not None:
            self.driver.deactivate()
        return super().on_deactivate(state)

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        """Controlled stop (standstill, then power stages off), release the bus."""
        self.get_logger().debug(f"on_cleanup (from {state.label})")
        self._stop_drives("cleanup")
        self.release_bus()
        self._publish_status(MotionStatus(MotionState.IDLE, "unconfigured"))
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        """Controlled stop (halt, standstill, power stages off), final status, release."""
        self.get_logger().debug(f"on_shutdown (from {state.label})")
        reason = self._shutdown_reason or "lifecycle shutdown"
        if self.driver is not None:
            self._stop_drives(reason)  # the driver publishes the final status
        else:
            self._publish_status(MotionStatus(MotionState.IDLE, f"{reason}: no drives configured"))
        self.release_bus()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state) -> TransitionCallbackReturn:
        """Release the bus.

        The driver's release stops powered drives first (never a moving axis powered off),
        and keeps a drive's heartbeat watch until its power-off is read back.
        """
        self.get_logger().debug(f"on_error (from {state.label})")
        self.release_bus()
        return TransitionCallbackReturn.SUCCESS

    # ------------------------------------------------------------------ services
    def _init(self) -> Trigger.Response:
        with self._transition_lock:
            return self._init_locked()

    def _init_locked(self) -> Trigger.Response:
        res = Trigger.Response()
        state = self._lifecycle_id()
        if state == LifecycleState.PRIMARY_STATE_UNCONFIGURED:
            self.trigger_configure()
            state = self._lifecycle_id()
            if state != LifecycleState.PRIMARY_STATE_INACTIVE:
                res.success, res.message = False, self._last_error or "configure failed"
                return res
        if state == LifecycleState.PRIMARY_STATE_INACTIVE:
            self.trigger_activate()
            state = self._lifecycle_id()
        if state == LifecycleState.PRIMARY_STATE_ACTIVE:
            res.success, res.message = True, "drives configured and enabled"
            if self._p("home_on_init") and self.driver is not None:
                try:
                    report = self.driver.home(only_unreferenced=True)
                except Epos2Error as exc:
                    res.success, res.message = False, f"drives enabled; homing failed: {exc}"
                    self.get_logger().error(res.message)
                    return res
                res.success = report.ok
                res.message = f"drives configured and enabled; {report.summary()}"
                if not report.ok:
                    self.get_logger().error(f"init: {res.message}")
        else:
            res.success, res.message = (
                False,
                self._last_error or f"cannot init from lifecycle state {state}",
            )
        return res

    def _on_init(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        try:
            return self._init()
        except Exception as exc:
            response.success, response.message = False, f"init failed: {exc}"
            return response

    def _on_home(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """``~/home``: home every axis not referenced externally (:meth:`Epos2Driver.home`)."""
        with self._transition_lock:  # no lifecycle transition in the middle of a homing
            driver = self.driver
            state = self._lifecycle_id()
            if driver is None or state != LifecycleState.PRIMARY_STATE_ACTIVE:
                response.success = False
                response.message = (
                    f"homing refused: the node is {_state_label(state)}, not active; "
                    "call ~/init first"
                )
                return response
            try:
                report = driver.home()
            except Epos2Error as exc:
                response.success, response.message = False, str(exc)
                self.get_logger().error(f"~/home: {exc}")
                return response
            response.success, response.message = report.ok, report.summary()
            if not report.ok:
                self.get_logger().error(f"~/home: {report.summary()}")
            return response

    def _on_halt(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        if self.driver is None:
            response.success, response.message = False, "not configured: no drives to halt"
            return response
        try:
            self.driver.halt("halt requested (~/halt)")
            response.success, response.message = True, "motion stopped, drives halted"
        except Exception as exc:
            response.success, response.message = False, f"halt failed: {exc}"
        return response

    def _on_recover(
        self, request: Trigger.Request, response: Trigger.Response
    ) -> Trigger.Response:
        if self.driver is None:
            response.success, response.message = False, "not configured: call ~/init"
            return response
        try:
            self.driver.recover()
            # What was recovered from is cleared on /diagnostics too: the EMCYs so far.
            self._emcy_acknowledged = {
                r.node_id: len(r.emcy_history) for r in self.driver.reports()
            }
            active = self.driver.lifecycle_state is DriverState.ACTIVE
            response.success = True
            response.message = (
                "drives recovered to operation enabled"
                if active
                else "drives recovered (node inactive)"
            )
        except Exception as exc:
            response.success, response.message = False, f"recover failed: {exc}"
            self.get_logger().error(response.message)
        return response

    # ------------------------------------------------------------------ trajectory input
    def _on_trajectory(self, msg: Any) -> None:
        # Only cheap work here, so that the executor keeps publishing: the driver's planner
        # thread reads, resamples and validates the trajectory (Epos2Driver.submit_*). The
        # subscription hands over the serialized message (raw): rclpy's conversion of a large
        # message to Python objects holds the GIL (1.7 s for 60,000 points), which would stop
        # every thread of the node. A typed message (a direct call, e.g. from a test) is taken
        # too.
        received_at = time.monotonic()
        seq = next_trajectory_seq()
        serialized = isinstance(msg, (bytes, bytearray, memoryview))
        if serialized:
            data = bytes(msg)
            try:
                stamp = trajectory_stamp_from_cdr(data)
            except TrajectoryRejected:
                stamp = (0, 0)
        else:
            stamp = (int(msg.header.stamp.sec), int(msg.header.stamp.nanosec))
        state = self._lifecycle_id()
        driver = self.driver
        if state != LifecycleState.PRIMARY_STATE_ACTIVE or driver is None:
            reason = f"trajectory refused: the node is {_state_label(state)}, not active"
            if driver is not None:
                driver.reject(reason, TrajectoryIdentity(seq, stamp))
            else:  # no driver, no motion status of its own: the node publishes the same status
                self._publish_status(rejected_status(reason, TrajectoryIdentity(seq, stamp)))
            return
        start_delay = None  # a zero stamp: start now
        if stamp != (0, 0):
            now_ns = self.get_clock().now().nanoseconds
            start_delay = (stamp[0] * 1_000_000_000 + stamp[1] - now_ns) * 1e-9
        if serialized:
            driver.submit_serialized(
                data, start_delay=start_delay, seq=seq, received_at=received_at
            )
        else:
            driver.submit_message(
                msg.joint_names,
                msg.points,
                stamp=stamp,
                start_delay=start_delay,
                seq=seq,
                received_at=received_at,
            )

    # ------------------------------------------------------------------ outputs
    def _publish_joint_states(self) -> None:
        tracer = self._tracer
        if tracer is not None:  # the last burst of a stream once it ended, held controlwords
            for line in tracer.flush(time.monotonic()):
                self.get_logger().get_child("bus").debug(line)
        if self.driver is None or self._config is None or not self.driver.all_referenced:
            return  # an unreferenced count is no joint position
        positions = self.driver.positions()
        if not all(math.isfinite(v) for v in positions):
            return
        msg = JointState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.name = list(self._config.joint_names)
        msg.position = [float(v) for v in positions]
        self._joint_pub.publish(msg)

    def _publish_diagnostics(self) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        prefix = self.get_fully_qualified_name()
        driver = self.driver
        status = driver.motion_status if driver is not None else None
        arr.status.append(
            _diagnostic_status(
                driver_entry(
                    prefix,
                    f"{self._p('can_interface')}:{self._p('can_channel')}",
                    _state_label(self._lifecycle_id()),
                    self._last_error,
                    status,
                    unreferenced=driver.unreferenced_joints() if driver is not None else None,
                    homing=driver.homing_in_progress if driver is not None else False,
                    bus=bus_values(getattr(self.network, "pacer", None)),
                    can_state=driver.can_state.value if driver is not None else "",
                )
            )
        )
        if driver is not None:
            for r in driver.reports():
                report = since_recover(r, self._emcy_acknowledged.get(r.node_id, 0))
                arr.status.append(_diagnostic_status(drive_entry(report, prefix, status)))
        try:
            self._diag_pub.publish(arr)
        except Exception:  # context shutting down
            pass


class StopRequest:
    """Set once by SIGINT / SIGTERM (or an error): :func:`spin` then stops the drives and ends.

    Attributes:
        reason: what asked for the stop (``SIGINT``, ``SIGTERM`` ...), empty until then.
    """

    def __init__(self) -> None:
        self.reason = ""
        self._event = threading.Event()

    def request(self, reason: str) -> bool:
        """Ask for the stop; False when it was asked for already (the first reason stays)."""
        if self._event.is_set():
            return False
        self.reason = reason
        self._event.set()
        return True

    def is_set(self) -> bool:
        """True once a stop was asked for."""
        return self._event.is_set()


_stop_signals: Optional[StopRequest] = None


def install_stop_signals() -> StopRequest:
    """SIGINT and SIGTERM ask for a controlled stop (:func:`spin`); idempotent.

    Installed by :func:`init`, right after ``rclpy.init``, so that a signal during start-up
    is a stop too (and not a ``KeyboardInterrupt`` traceback). rclpy's own handlers (a plain
    ``rclpy.init``) would shut the context down at once, before the final status can be
    published: they are removed first. Signals can only be handled in the main thread;
    elsewhere nothing is installed (the returned request is then set by nobody).

    Returns:
        The request the handlers set.
    """
    global _stop_signals
    if _stop_signals is not None:
        return _stop_signals
    stop = StopRequest()
    if threading.current_thread() is not threading.main_thread():
        return stop
    if rclpy.signals.get_current_signal_handlers_options() != SignalHandlerOptions.NO:
        rclpy.signals.uninstall_signal_handlers()
    logger = rclpy.logging.get_logger(NODE_NAME)

    def on_signal(signum: int, frame: Optional[FrameType]) -> None:
        name = signal.Signals(signum).name
        if not stop.request(name):
            logger.warning(f"{name}: already stopping the drives (bounded by shutdown_timeout)")

    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, on_signal)
    _stop_signals = stop
    return stop


def spin(node: Epos2DriverNode, on_exit: Optional[Callable[[], None]] = None) -> int:
    """Spin ``node`` on a two-thread executor until SIGINT, SIGTERM or a context shutdown.

    Then :meth:`Epos2DriverNode.shut_down`: the drives are halted, stopped (bounded wait) and
    disabled, a final ``~/motion_status`` goes out, the lifecycle shutdown transition runs and
    the bus is released. A callback that raises also ends here, after the same stop.

    Args:
        node: the driver node.
        on_exit: called after the node is destroyed (e.g. to stop simulated drives).

    Returns:
        The exit status: 0, or 1 when a callback raised.
    """
    executor = PoolExecutor(num_threads=2, context=node.context)
    executor.add_node(node)
    stop = install_stop_signals()
    status = 0
    try:
        while not stop.is_set() and node.context.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        stop.request("SIGINT")
    except Exception as exc:
        node.get_logger().fatal(
            f"a callback raised {exc!r}; stopping the drives\n{traceback.format_exc()}"
        )
        stop.request(f"error: {exc}")
        status = 1
    finally:
        executor.shutdown(timeout_sec=0)
        drain(executor, timeout=5.0)
        try:
            node.shut_down(stop.reason or "context shut down")
        finally:
            node.destroy_node()
            if on_exit is not None:
                on_exit()
            rclpy.try_shutdown()
    return status


def init(args: Optional[List[str]] = None) -> None:
    """``rclpy.init`` with this package's SIGINT / SIGTERM handlers instead of rclpy's."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    install_stop_signals()


#: Exit status when a parameter is refused at start-up (as ik_server's and trajectory_server's).
EXIT_BAD_PARAMETERS = 2


def build_node(name: str, factory: Callable[[], Epos2DriverNode]) -> Optional[Epos2DriverNode]:
    """The node ``factory()`` builds, or ``None`` when it refuses a parameter.

    A :class:`~hybrid_description.errors.ParameterError` becomes one line on stderr,
    ``<name>: error: ...``, naming each refused parameter.
    """
    try:
        return factory()
    except ParameterError as exc:
        print(f"{name}: error: {exc.summary}", file=sys.stderr)
        rclpy.try_shutdown()
        return None


def main(args: Optional[List[str]] = None) -> int:
    """Entry point of the ``epos2_driver`` executable.

    Returns:
        The exit status: 0; 1 when a callback raised; :data:`EXIT_BAD_PARAMETERS` when a
        parameter was refused (one line on stderr names it).
    """
    init(args)
    node = build_node("epos2_driver", lambda: Epos2DriverNode(argv=args))
    return EXIT_BAD_PARAMETERS if node is None else spin(node)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""Device driver of a group of EPOS2 drives: configure, enable, stream, supervise, recover.

This is the layer between the CANopen master pieces (:mod:`.master`) and the ROS node
(:mod:`.driver_node`), with no ROS import. It owns one :class:`~.master.Epos2Axis` per joint
and enforces the rules a user relies on:

* a trajectory is taken as joint_trajectory_controller takes it (any point times, a single
  goal, no velocities, ``header.stamp``), resampled onto whole-ms PVT knots and validated whole
  (:mod:`.trajectory_plan`) before the first frame goes on the bus; a new one replaces a
  running one from a splice point with continuity, an empty one stops it smoothly
  (:meth:`Epos2Driver.submit`); messages are read and planned in a planner thread
  (:meth:`Epos2Driver.submit_message`, :meth:`Epos2Driver.submit_serialized`);
* while a trajectory streams, every drive's FIFO is kept between its warning levels by
  :meth:`IpmStreamer.run <.master.IpmStreamer.run>`, all axes in lockstep;
* a drive that stops answering (heartbeat lost, or no status TPDO: the status TPDO is
  synchronous, sent on every SYNC the master produces, so an idle healthy drive keeps
  reporting), an EMCY, a buffer underflow or a driver that cannot keep up stops the motion:
  every reachable drive is halted, no further point is sent, and
  :attr:`Epos2Driver.motion_status` says which drive and why;
* the drives watch the master: :class:`~.master.BusProducers` sends SYNC and the master's
  heartbeat, and every drive's consumer heartbeat 0x1016 is set to it at configure, so a
  host that dies stops the drives (their fault reaction);
* the drives' commissioning is theirs: limits, ramps, encoder and units are read at
  configure (:mod:`.protocol.commissioning`) and reported, never written (unless
  ``overrides`` says so explicitly); activation is refused when they do not fit the robot
  description or the firmware is too old for IPM, and every trajectory is checked against
  the drives' own limits before it streams (:mod:`.drive_limits`);
* :meth:`Epos2Driver.recover` brings the drives back to Operation enabled in IPM;
* reference before motion (:mod:`.referencing`): the driver knows which axes are referenced
  (homed by :meth:`Epos2Driver.home`, reported so by the drive's statusword bit 15 at
  configure or recover, or named in ``referenced_externally``) and refuses a trajectory
  that would move any other axis (:class:`~.errors.AxesNotReferenced`, REJECTED with the
  joints and what to do); a drive that shows bit 15 clear again (reset) loses its
  reference; homing is refused while a trajectory runs, and trajectories while it homes.

The driver owns the motion status (:class:`~.motion.MotionStatus`): every status, REJECTED
included (:meth:`Epos2Driver.reject`), is made here and handed to the ``on_status`` listener.
Each names the trajectory it is about (:class:`~.motion.TrajectoryIdentity`: a number per
trajectory received, and its ``header.stamp``) and the one the drives execute (``active_seq``).

States of the driver (:class:`DriverState`) follow the ROS 2 managed-node life cycle:
``unconfigured`` -> :meth:`~Epos2Driver.configure` -> ``inactive`` ->
:meth:`~Epos2Driver.activate` -> ``active``; :meth:`~Epos2Driver.deactivate` and
:meth:`~Epos2Driver.cleanup` go back.
"""

from __future__ import annotations

import enum
import logging
import math
import queue
import threading
import time
from dataclasses import dataclass, field, replace
from typing import Callable, Dict, List, Optional, Sequence, Tuple, Union

import canopen
import numpy as np
from numpy.typing import ArrayLike

from hybrid_description import JointLimit

from .bus_admission import bus_budget, check_bus_config, check_bus_load
from .can_controller import (
    ControllerBusOff,
    ControllerState,
    ControllerStateWatch,
    state_action,
)
from .controlled_stop import (
    POWERED_STATES,
    final_stop_status,
    power_off,
    quick_stop,
    wait_for_standstill,
    wait_until_unpowered,
)
from .drive_limits import DriveLimits, check_drive_limits
from .errors import (
    AxesNotReferenced,
    CommissioningMismatch,
    ConfigError,
    DriveFault,
    DriveLeftOperation,
    DriveLost,
    DriverStateError,
    DrivesNotResponding,
    DriveTimeout,
    Epos2Error,
    FlowControlError,
    HomingError,
    HomingTimeout,
    SdoError,
    StateTransitionError,
    TrajectoryRejected,
    TransmitQueueFull,
)
from .master import (
    HOMING_START_GRACE,
    STREAM_IPM_PARAMETERS,
    BusProducers,
    DriveStatus,
    Epos2Axis,
    IpmStreamer,
    SplicePoint,
    homing_failure,
)
from .motion import (
    MotionState,
    MotionStatus,
    TrajectoryIdentity,
    next_trajectory_seq,
    rejected_status,
)
from .parameters import PARAMETER_DEFAULTS, loop_period
from .protocol.bus_load import BusBudget, bitrate_text
from .protocol.cia402 import Controlword, State402
from .protocol.commands import NmtCommand, SdoWrite
from .protocol.commissioning import (
    CommissioningOverride,
    DriveCommissioning,
    commissioning_problems,
    safety_problems,
)
from .protocol.emcy_codes import BufferStatusBit
from .protocol.homing import HomingSetup, HomingStatus, is_referenced
from .protocol.ipm import (
    MODE_INTERPOLATED_POSITION,
    IpmParameters,
    controlword_write,
    mode_writes,
)
from .protocol.od import (
    DEVICE_TYPE,
    POSITION_ACTUAL_VALUE,
    PROFILE_DECELERATION,
    ObjectAddress,
)
from .referencing import (
    AxisReference,
    HomingOutcome,
    HomingReport,
    JointHoming,
    unreferenced_moves,
)
from .stop_ramps import (
    StopRamps,
    coordinated_decelerations,
    fault_reaction_deceleration,
    fault_reaction_time,
)
from .trajectory_cdr import trajectory_from_cdr, trajectory_stamp_from_cdr
from .trajectory_check import EncodedTrajectory, TrajectoryCheckOptions
from .trajectory_message import TrajectoryArrays, trajectory_arrays
from .trajectory_plan import (
    PlannedTrajectory,
    ResampleTolerance,
    StartState,
    plan_stop,
    plan_trajectory,
)
from .units import AxisScaling

__all__ = [
    "DriverState",
    "AxisConfig",
    "DriverConfig",
    "DriveReport",
    "Epos2Driver",
]

logger = logging.getLogger(__name__)


def _queue_full_halt(node_ids: Sequence[int]) -> str:
    """The reason part for halts a full transmit queue refused."""
    return (
        f"drive(s) {list(node_ids)}: the CAN transmit queue stayed full (ENOBUFS), the halt "
        "was not sent (the drives stop on their own: FIFO underflow, consumer heartbeat)"
    )


#: Seconds after a coordinated halt's stop time before each drive gets its 0x6084 back.
RESTORE_DECELERATION_DELAY = 0.1
#: Times :meth:`Epos2Driver.submit` tries to splice before it gives up.
SPLICE_ATTEMPTS = 3
#: Least time (s) between a splice reservation and the reserved record (besides three times
#: the planning time expected for the trajectory's size).
SPLICE_MIN_LEAD = 0.1
#: Planning time per point assumed before any was measured, s (measured: about 7 us).
PLAN_RATE_START = 2e-5
#: Least planning time per point assumed, s.
PLAN_RATE_FLOOR = 5e-6
#: Most fixed planning time assumed (whatever a small trajectory took), s.
PLAN_SMALL_CAP = 0.2


class _Retry:
    """Returned by a start or splice attempt that a concurrent change made stale."""


_RETRY = _Retry()
_Outcome = Union[PlannedTrajectory, None, _Retry]


def _powered(axis: Epos2Axis) -> bool:
    """The drive's power stage is on, by an SDO read of its statusword (False: no answer)."""
    try:
        return axis.state() in POWERED_STATES
    except Epos2Error:
        return False


#: Longest wait (s) for standstill, and then for a quick stop, when the drives are released
#: while powered (``cleanup`` without a controlled stop before, e.g. from ``on_error``).
RELEASE_STOP_TIMEOUT = 2.0
#: How long (s) a drive may show Fault in its status TPDO before its EMCY is read; after it, a
#: Fault with no EMCY (a lost frame) is a fault of its own.
FAULT_EMCY_GRACE = 0.05


class DriverState(enum.StrEnum):
    """Life-cycle state of :class:`Epos2Driver` (the managed-node primary states)."""

    UNCONFIGURED = "unconfigured"
    INACTIVE = "inactive"
    ACTIVE = "active"


@dataclass
class _Motion:
    """The trajectory the drives execute: its plan, and where its records start in the stream."""

    ident: TrajectoryIdentity
    plan: PlannedTrajectory
    base: int
    total: int
    finish_reason: str = ""
    start_late: float = 0.0  # s after the time its stamp asked for (streams from rest)

    @property
    def errors(self) -> Tuple[float, ...]:
        return tuple(float(e) for e in self.plan.resampling_error)


@dataclass
class _PlannerJob:
    seq: int
    stamp: Tuple[int, int]
    start_delay: Optional[float]
    received_at: float
    read: Callable[[], TrajectoryArrays]


@dataclass(frozen=True)
class AxisConfig:
    """One joint and its drive: name, CANopen node id, unit scaling, limits, homing.

    Attributes:
        joint: the joint name.
        node_id: CANopen node id of its drive, 1..127.
        scaling: joint values <-> drive units.
        limits: the joint's position, velocity and acceleration limits.
        homing: how the joint is homed (:meth:`Epos2Driver.home`); ``None``: it cannot be
            homed by the driver (it must then be referenced otherwise).

    Raises:
        ConfigError: a node id outside 1..127, scaling / limits of another joint, a homing
            whose home position lies outside the joint's limits or does not fit the drive.
    """

    joint: str
    node_id: int
    scaling: AxisScaling
    limits: JointLimit
    homing: Optional[JointHoming] = None

    @property
    def homing_setup(self) -> Optional[HomingSetup]:
        """The drive's homing set-up (device units), ``None`` without :attr:`homing`."""
        return self.homing.setup(self.scaling, self.limits) if self.homing is not None else None

    def __post_init__(self) -> None:
        if not 1 <= self.node_id <= 127:
            raise ConfigError(
                "node_ids", f"node id of {self.joint} must be 1..127, got {self.node_id}"
            )
        if self.scaling.name != self.joint or self.limits.name != self.joint:
            raise ConfigError(
                "joint_names",
                f"scaling/limits of {self.joint} are for {self.scaling.name}/{self.limits.name}",
            )
        self.homing_setup  # noqa: B018 - checks the home position against the limits


@dataclass(frozen=True)
class DriverConfig:
    """Settings of :class:`Epos2Driver`.

    The defaults of the timing fields are those of :data:`~.parameters.DRIVER_PARAMETERS`.

    Attributes:
        axes: the joints in the order of every array the driver takes or returns.
        heartbeat_period: producer heartbeat time written to every drive (0x1017), s.
        heartbeat_timeout: a drive whose last heartbeat is older than this is lost, s.
        status_timeout: a drive whose last status TPDO (one per SYNC) is older than this is
            lost, s; detects a silent drive well before its neighbours' FIFOs run dry.
        sync_period: period of the SYNC the master produces, s; every drive sends its status
            TPDO on each.
        coordinated_halt: halts and fault stops bring every axis to rest at the same time
            (:mod:`.stop_ramps`); false: each drive stops with its own 0x6084.
        master_node_id: the master's node id: its heartbeat is 0x700 + this.
        master_heartbeat_period: period of the master's heartbeat, s.
        master_heartbeat_timeout: the drives' consumer heartbeat time (0x1016:01), s: a
            drive that hears no master heartbeat for longer stops (fault reaction).
        bitrate: the bus's bit rate, bit/s: trajectories are admitted against it.
        bus_load_limit: the share of the bit rate a trajectory's worst-case traffic may take
            (:mod:`.bus_admission`); more is rejected before the first frame.
        overrides: explicit writes of commissioning objects at configure
            (``commissioning_overrides``; none by default).
        accept_factory_values: safety objects (:data:`~.protocol.commissioning.SAFETY_OBJECTS`)
            whose factory values do not refuse activation (``accept_factory_values``).
        pvt_period: nominal PVT point spacing of the streams, s; sets :attr:`loop_period`.
        sdo_timeout: SDO response timeout, s.
        enable_timeout: time allowed for the CiA 402 walk to Operation enabled, s.
        ipm: the FIFO warning levels written before each motion (the only IPM parameters
            the driver writes).
        check: validation options of incoming trajectories (joint acceleration limits
            checked on the interpolating cubics by default).
        resample_tolerance: the largest resampling error accepted (:mod:`.trajectory_plan`).
        stream_horizon: records are sent no more than this far (s) ahead of the drives
            (at least :data:`~.master.MIN_AHEAD_RECORDS`): a new trajectory takes over no
            later than that after it was planned.
        end_record_lead: the end record goes out this long (s) before the last point, so
            that a new trajectory can be spliced until then.
        start_latency: a trajectory with a ``header.stamp`` counts its time from this long
            (s) after it was planned: the drives' set-up before a motion takes about 0.1 s.
        referenced_externally: joints whose drives are referenced by other means (absolute
            encoder, homed by another tool): their counts are taken as they are.
        homing_timeout: longest homing (:meth:`Epos2Driver.home`), s; a drive not homed by
            then is halted and reported.
        homing_poll: statusword polling period while homing, s.

    Raises:
        ConfigError: duplicate node ids or joints, a heartbeat timeout not above the period,
            a PVT period that is not positive, a status timeout shorter than two SYNC
            periods, a master node id that is a drive's, a bus whose SYNC, status TPDOs and
            heartbeats alone exceed ``bus_load_limit``, ``referenced_externally`` naming
            another joint, a homing timeout that is not positive.
    """

    axes: Tuple[AxisConfig, ...]
    heartbeat_period: float = PARAMETER_DEFAULTS["heartbeat_period"]
    heartbeat_timeout: float = PARAMETER_DEFAULTS["heartbeat_timeout"]
    status_timeout: float = PARAMETER_DEFAULTS["status_timeout"]
    pvt_period: float = PARAMETER_DEFAULTS["pvt_period"]
    sdo_timeout: float = PARAMETER_DEFAULTS["sdo_timeout"]
    sync_period: float = PARAMETER_DEFAULTS["sync_period"]
    coordinated_halt: bool = PARAMETER_DEFAULTS["coordinated_halt"]
    master_node_id: int = PARAMETER_DEFAULTS["master_node_id"]
    master_heartbeat_period: float = PARAMETER_DEFAULTS["master_heartbeat_period"]
    master_heartbeat_timeout: float = PARAMETER_DEFAULTS["master_heartbeat_timeout"]
    bitrate: int = PARAMETER_DEFAULTS["bitrate"]
    bus_load_limit: float = PARAMETER_DEFAULTS["bus_load_limit"]
    overrides: Tuple[CommissioningOverride, ...] = ()
    accept_factory_values: Tuple[ObjectAddress, ...] = ()
    enable_timeout: float = 1.0
    ipm: IpmParameters = STREAM_IPM_PARAMETERS
    check: TrajectoryCheckOptions = field(
        default_factory=lambda: TrajectoryCheckOptions(check_acceleration_limits=True)
    )
    resample_tolerance: ResampleTolerance = ResampleTolerance()
    stream_horizon: float = 1.0
    end_record_lead: float = 0.2
    start_latency: float = 0.3
    referenced_externally: Tuple[str, ...] = ()
    homing_timeout: float = PARAMETER_DEFAULTS["homing_timeout"]
    homing_poll: float = 0.01

    def __post_init__(self) -> None:
        ids = [a.node_id for a in self.axes]
        if len(set(ids)) != len(ids):
            raise ConfigError("node_ids", f"node ids must be distinct, got {ids}")
        names = [a.joint for a in self.axes]
        if len(set(names)) != len(names):
            raise ConfigError("joint_names", f"joint names must be distinct, got {names}")
        if not self.heartbeat_period > 0 or not self.heartbeat_timeout > self.heartbeat_period:
            raise ConfigError(
                "heartbeat_timeout",
                f"heartbeat_timeout ({self.heartbeat_timeout} s) must exceed heartbeat_period "
                f"({self.heartbeat_period} s) > 0",
            )
        if not self.pvt_period > 0:
            raise ConfigError("pvt_period", f"pvt_period must be > 0 s, got {self.pvt_period}")
        if not self.sync_period > 0 or self.status_timeout < 2 * self.sync_period:
            raise ConfigError(
                "status_timeout",
                f"status_timeout ({self.status_timeout} s) must be at least two SYNC periods "
                f"(sync_period {self.sync_period} s > 0): the status TPDO comes once per SYNC",
            )
        if self.master_node_id in ids or not 1 <= self.master_node_id <= 127:
            raise ConfigError(
                "master_node_id",
                f"master_node_id {self.master_node_id} must be 1..127 and not a drive's "
                f"(node ids {ids})",
            )
        if not 0 < self.master_heartbeat_period < self.master_heartbeat_timeout:
            raise ConfigError(
                "master_heartbeat_timeout",
                f"master_heartbeat_timeout ({self.master_heartbeat_timeout} s) must exceed "
                f"master_heartbeat_period ({self.master_heartbeat_period} s) > 0",
            )
        check_bus_config(self)
        unknown = [j for j in self.referenced_externally if j not in names]
        if unknown:
            raise ConfigError(
                "referenced_externally",
                f"referenced_externally names {unknown}, not joints of {names}",
            )
        if not self.homing_timeout > 0 or not self.homing_poll > 0:
            raise ConfigError(
                "homing_timeout",
                f"homing_timeout ({self.homing_timeout} s) and the homing poll period "
                f"({self.homing_poll} s) must be > 0",
            )

    @property
    def joint_names(self) -> Tuple[str, ...]:
        """The joint names, in axis order."""
        return tuple(a.joint for a in self.axes)

    @property
    def loop_period(self) -> float:
        """Period of the streaming and supervision loops, s: :func:`~.parameters.loop_period`."""
        return loop_period(self.pvt_period)

    @property
    def bus_budget(self) -> BusBudget:
        """The bus traffic and admission rule of this configuration (:mod:`.bus_admission`)."""
        return bus_budget(self)

    @property
    def consumer_heartbeat_ms(self) -> int:
        """:attr:`master_heartbeat_timeout` in ms, for 0x1016."""
        return int(round(self.master_heartbeat_timeout * 1000))


@dataclass(frozen=True)
class DriveReport:
    """Diagnostics of one drive (what /diagnostics publishes).

    Attributes:
        joint: the joint name.
        node_id: CANopen node id.
        state: CiA 402 state from the latest status TPDO, ``None`` before the first.
        statusword: 0x6041 from the latest status TPDO.
        buffer_status: 0x20C4:01 from the latest status TPDO.
        fill: the FIFO fill band the warning bits imply (``< 16``, ``16..60``, ``> 60``,
            ``unknown``).
        position: joint position (m, rad) from position actual.
        heartbeat_age: seconds since the last heartbeat.
        lost: the drive stopped answering.
        last_emcy: the latest EMCY fault.
        emcy_history: every EMCY fault since configuration.
        commissioning: the drive's commissioning as read at configure (``None`` before).
        problems: why its commissioning does not fit (activation is refused), empty if fine.
        referenced: its position is referenced (homed, reported by the drive, or external).
        reference: how it was referenced, or why it is not.
        homing: the outcome of its last homing, empty if none; ``homing_failed`` says
            whether it failed.
        homing_failed: its last homing failed (it is not referenced).
    """

    joint: str
    node_id: int
    state: Optional[State402]
    statusword: Optional[int]
    buffer_status: Optional[int]
    fill: str
    position: Optional[float]
    heartbeat_age: Optional[float]
    lost: bool
    last_emcy: Optional[DriveFault]
    emcy_history: Tuple[DriveFault, ...]
    commissioning: Optional[DriveCommissioning] = None
    problems: Tuple[str, ...] = ()
    referenced: bool = False
    reference: str = ""
    homing: str = ""
    homing_failed: bool = False


#: Why an axis is not referenced before anything is known (before configure).
_NOT_READ = AxisReference(False, "not configured: the drive's reference is not known yet")
#: A status TPDO counts against a reference only if it was received this long (s) after the
#: reference became known (one made before may still show the state before the homing).
_REFERENCE_SETTLE = 0.05


def _fill_text(buffer_status: Optional[int], params: IpmParameters) -> str:
    """The FIFO fill band that the warning bits of 0x20C4:01 imply."""
    if buffer_status is None:
        return "unknown"
    if buffer_status & BufferStatusBit.UNDERFLOW_WARNING:
        return f"< {params.underflow_warning}"
    if buffer_status & BufferStatusBit.OVERFLOW_WARNING:
        return f"> {params.overflow_warning}"
    return f"{params.underflow_warning}..{params.overflow_warning}"


def _strip_who(text: str, cfg: AxisConfig) -> str:
    """``text`` without a leading ``drive N (joint): `` / ``node N: `` (the outcome names it)."""
    for prefix in (f"drive {cfg.node_id} ({cfg.joint}): ", f"node {cfg.node_id}: "):
        if text.startswith(prefix):
            return text[len(prefix) :]
    return text


class Epos2Driver:
    """A group of EPOS2 drives on one canopen network, streaming PVT in IPM.

    Args:
        network: a connected ``canopen.Network`` (its bus: SocketCAN, or python-can's
            ``virtual`` bus for simulation).
        config: joints, node ids, scaling, limits and timing.
        on_status: called with every new :class:`~.motion.MotionStatus` (from driver threads;
            must not block).
        bus_name: how messages name the interface (``interface:channel``); default the
            bus's ``channel_info``.

    Attributes:
        network: as given.
        config: as given.
        bus_name: as given.
        trajectories_done: trajectories streamed to the end.
    """

    def __init__(
        self,
        network: canopen.Network,
        config: DriverConfig,
        on_status: Optional[Callable[[MotionStatus], None]] = None,
        *,
        bus_name: str = "",
    ) -> None:
        self.network = network
        self.config = config
        bus = getattr(network, "bus", None)
        self.bus_name = bus_name or str(getattr(bus, "channel_info", "") or "the CAN bus")
        # the master's CAN controller state (error frames, or bus.state where reported)
        self._can_watch: Optional[ControllerStateWatch] = None
        self._can_state = ControllerState.ACTIVE
        notifier = getattr(network, "notifier", None)
        if bus is not None and notifier is not None:
            self._can_watch = ControllerStateWatch(bus)
            notifier.add_listener(self._can_watch)
        self._on_status = on_status
        self._lock = threading.RLock()
        self._axes: List[Epos2Axis] = []
        self._state = DriverState.UNCONFIGURED
        self._status = MotionStatus(MotionState.IDLE)
        self._lost: Dict[int, str] = {}
        #: the decelerations and stop time of the last coordinated halt (``None``: none yet)
        self.last_stop: Optional[StopRamps] = None
        self._history: Dict[int, List[DriveFault]] = {a.node_id: [] for a in config.axes}
        self._seen_faults: Dict[int, int] = {a.node_id: 0 for a in config.axes}
        self._initial_counts: List[Optional[int]] = [None] * len(config.axes)
        self._commissioning: List[Optional[DriveCommissioning]] = [None] * len(config.axes)
        self._problems: Dict[int, List[str]] = {}
        self._producers: Optional[BusProducers] = None
        self._stream_thread: Optional[threading.Thread] = None
        self._stream_stop = threading.Event()
        self._monitor_thread: Optional[threading.Thread] = None
        self._monitor_stop = threading.Event()
        self._streamer: Optional[IpmStreamer] = None
        self._active: Optional[_Motion] = None
        self._fault_reason = ""
        self._plan_rate = PLAN_RATE_START
        self._plan_small = 0.02
        self._prepare_time = 0.0
        self._halts = 0
        self._planner: Optional[threading.Thread] = None
        self._jobs: "queue.Queue[_PlannerJob]" = queue.Queue()
        self.trajectories_done = 0
        self._references: Dict[int, AxisReference] = {}
        self._homing_active = False
        self._homing_stop = threading.Event()
        self._homing_results: Dict[int, Tuple[bool, str]] = {}
        # CiA 402 state supervision from the status TPDO (``_check_health``): reports received
        # after these times are checked; ``None``: not now (the driver itself changes states).
        self._watch_fault_since: Optional[float] = None  # Fault state: from configure on
        self._watch_enabled_since: Optional[float] = None  # Operation enabled: while active
        self._fault_seen: Dict[int, float] = {}  # when a drive first showed Fault, no EMCY yet

    # ------------------------------------------------------------------ properties
    @property
    def lifecycle_state(self) -> DriverState:
        """The driver's life-cycle state."""
        return self._state

    @property
    def can_state(self) -> ControllerState:
        """The master's CAN controller state, as the supervision last read it."""
        return self._can_state

    @property
    def motion_status(self) -> MotionStatus:
        """The latest motion status."""
        with self._lock:
            return self._status

    @property
    def axes(self) -> Tuple[Epos2Axis, ...]:
        """The drives (empty while unconfigured), in joint order."""
        return tuple(self._axes)

    @property
    def producers(self) -> Optional[BusProducers]:
        """SYNC and master heartbeat while configured (``None`` otherwise)."""
        return self._producers

    @property
    def commissioning(self) -> Tuple[Optional[DriveCommissioning], ...]:
        """Every drive's commissioning as read at configure (or recover), joint order."""
        with self._lock:
            return tuple(self._commissioning)

    @property
    def references(self) -> Tuple[AxisReference, ...]:
        """What the driver knows of every axis' reference, in joint order."""
        with self._lock:
            return tuple(self._references.get(a.node_id, _NOT_READ) for a in self.config.axes)

    @property
    def all_referenced(self) -> bool:
        """True when every axis is referenced (its counts mean joint positions)."""
        return all(r.referenced for r in self.references)

    def unreferenced_joints(self) -> List[str]:
        """The joints that are not referenced, in joint order."""
        return [a.joint for a, r in zip(self.config.axes, self.references) if not r.referenced]

    @property
    def homing_in_progress(self) -> bool:
        """True while :meth:`home` runs."""
        with self._lock:
            return self._homing_active

    def drive_limits(self) -> Optional[List[DriveLimits]]:
        """Every drive's own limits (:mod:`.drive_limits`), ``None`` before configure."""
        with self._lock:
            read = list(self._commissioning)
        if any(c is None for c in read):
            return None
        return [
            DriveLimits.of(a.joint, a.node_id, c)
            for a, c in zip(self.config.axes, read)
            if c is not None
        ]

    def _set_status(self, status: MotionStatus) -> None:
        with self._lock:
            motion = self._active
            thread = self._stream_thread
            if motion is not None and (thread is None or not thread.is_alive()):
                self._active = motion = None  # the stream ended without a final status
            if motion is not None:
                # a status made elsewhere (e.g. a controlled stop) about the running motion
                if status.seq == 0 and status.state in (MotionState.HALTED, MotionState.FAULT):
                    status = replace(status, seq=motion.ident.seq, stamp=motion.ident.stamp)
                    self._active = motion = None
                elif status.active_seq == 0:
                    status = replace(status, active_seq=motion.ident.seq)
            self._status = status
        if status.state in (MotionState.FAULT, MotionState.REJECTED):
            logger.error("motion %s: %s", status.state.name, status.reason)
        elif status.state is MotionState.FINISHED and status.seq:
            reason = f": {status.reason}" if status.reason else ""
            logger.info("trajectory %d finished%s", status.seq, reason)
        if self._on_status is not None:
            try:
                self._on_status(status)
            except Exception:  # a listener must not break the driver
                logger.exception("motion status listener failed")

    def reject(self, reason: str, ident: Optional[TrajectoryIdentity] = None) -> None:
        """Make the motion status REJECTED with ``reason`` (:func:`~.motion.rejected_status`).

        The status names the trajectory (``ident``) and, in ``active_seq``, the one the drives
        go on executing, if any; the reason then says so too.

        Args:
            reason: why the trajectory is refused (:func:`~.motion.rejected_status`).
            ident: the trajectory refused (none: seq 0).
        """
        with self._lock:
            motion = self._active
            running = motion.ident.seq if motion is not None else 0
            self._set_status(rejected_status(reason, ident or TrajectoryIdentity(0), running))

    def _joint_of(self, node_id: int) -> str:
        for a in self.config.axes:
            if a.node_id == node_id:
                return a.joint
        return ""

    def _prepare_ipm(self) -> None:
        """Every drive to IPM, ready for a motion (:meth:`Epos2Axis.prepare_ipm`).

        Every drive is first put in mode 7 and its 0x6061 read back, so that a drive that
        does not show mode 7 stops the activation before any power stage is switched on.
        """
        self._watch_enabled_since = None
        for axis in self._axes:
            axis.run(mode_writes())
            axis.check_mode(MODE_INTERPOLATED_POSITION)
        for axis in self._axes:
            axis.prepare_ipm(self.config.ipm, self.config.enable_timeout)
        self._watch_enabled_since = time.monotonic()

    # ------------------------------------------------------------------ life cycle
    def configure(self) -> None:
        """Check the drives answer; SYNC, heartbeats, PDOs, NMT start; read the commissioning.

        In order: every drive must answer an SDO read of 0x1000; the master starts SYNC and
        its heartbeat (:class:`~.master.BusProducers`); every drive gets its producer
        heartbeat 0x1017, its consumer heartbeat 0x1016 (watching the master) and the PDO
        layout, then NMT start; the explicit overrides are written; every drive's
        commissioning is read, logged and checked against the description (a mismatch lets
        configure succeed, so that diagnostics show it, but refuses activate); supervision
        starts.

        Raises:
            DrivesNotResponding: naming every drive that did not answer.
            DriverStateError: not unconfigured.
            SdoError: a drive refused a write or read.
        """
        with self._lock:
            if self._state is not DriverState.UNCONFIGURED:
                raise DriverStateError(f"configure: driver is {self._state}, not unconfigured")
            axes = [
                Epos2Axis(self.network, a.node_id, sdo_timeout=self.config.sdo_timeout)
                for a in self.config.axes
            ]
        producers = BusProducers(
            self.network,
            self.config.master_node_id,
            self.config.sync_period,
            self.config.master_heartbeat_period,
            stall_timeout=self.config.master_heartbeat_timeout / 2.0,
        )
        try:
            self._check_answering(axes)
            for i, axis in enumerate(axes):
                self._initial_counts[i] = int(axis.read(POSITION_ACTUAL_VALUE))
                axis.clear_faults()
            producers.start()
            self._start_communication(axes)
            self._read_commissioning(axes)
            self._read_references(axes)
        except Exception:
            producers.stop()
            for axis in axes:
                axis.close()
            raise
        self._producers = producers
        with self._lock:
            self._axes = axes
            self._lost.clear()
            self._fault_reason = ""
            self._state = DriverState.INACTIVE
            self._seen_faults = {a.node_id: 0 for a in self.config.axes}
            self._watch_fault_since = time.monotonic()
        self._monitor_stop.clear()
        self._monitor_thread = threading.Thread(
            target=self._monitor, name="epos2-monitor", daemon=True
        )
        self._monitor_thread.start()
        self._log_bus()
        self._set_status(MotionStatus(MotionState.IDLE))

    def _log_bus(self) -> None:
        """Say how the bus is paced and what it admits (commissioning aid)."""
        budget = self.config.bus_budget
        shortest = budget.shortest_period_ms()
        logger.info(
            "CAN bus %s: %.1f %% background load; trajectories admitted up to %.0f %% (%s)",
            bitrate_text(budget.bitrate),
            100.0 * budget.background_fraction,
            100.0 * budget.limit,
            f"segments of {shortest} ms or more" if shortest is not None else "none fits",
        )
        pacer = getattr(self.network, "pacer", None)
        if pacer is None:
            logger.warning(
                "the CAN network does not pace its frames (no BusPacer): a prefill burst can "
                "overflow a SocketCAN transmit queue (ENOBUFS)"
            )
        else:
            logger.debug("CAN bus: %s", pacer.describe())
            advice = pacer.tx_queue_advice()
            if advice:
                logger.warning("CAN bus: %s", advice)

    def _check_answering(self, axes: Sequence[Epos2Axis]) -> None:
        """SDO-read the device type of every drive; raise naming every drive that is silent."""
        failures: List[Tuple[int, str, str]] = []
        for cfg, axis in zip(self.config.axes, axes):
            try:
                axis.read(DEVICE_TYPE)  # does it answer at all?
            except SdoError as exc:
                failures.append(
                    (cfg.node_id, cfg.joint, f"no answer to an SDO read of 0x1000 ({exc})")
                )
        if failures:
            raise DrivesNotResponding(failures)

    def _start_communication(self, axes: Sequence[Epos2Axis]) -> None:
        """Heartbeats (producer and consumer) and PDO layout, NMT start, a heartbeat from each."""
        for axis in axes:
            axis.set_heartbeat(int(round(self.config.heartbeat_period * 1000)))
            axis.set_consumer_heartbeat(
                self.config.master_node_id, self.config.consumer_heartbeat_ms
            )
            axis.configure_pdos()
        started = time.monotonic()
        for axis in axes:
            axis.nmt(NmtCommand.START)
        deadline = started + max(3 * self.config.heartbeat_period, 0.5)
        for cfg, axis in zip(self.config.axes, axes):
            # a heartbeat received after the NMT start (older ones predate a possible reboot)
            while True:
                age = axis.heartbeat_age()
                if age is not None and time.monotonic() - age >= started:
                    break
                if time.monotonic() > deadline:
                    raise DrivesNotResponding(
                        [(cfg.node_id, cfg.joint, "no heartbeat after NMT start")]
                    )
                time.sleep(0.005)

    def _read_commissioning(self, axes: Sequence[Epos2Axis]) -> None:
        """Write the explicit overrides, read every drive's commissioning, log and check it."""
        found: List[Optional[DriveCommissioning]] = []
        problems: Dict[int, List[str]] = {}
        for cfg, axis in zip(self.config.axes, axes):
            for override in self.config.overrides:
                if override.applies_to(cfg.node_id):
                    before = axis.read(override.address)
                    axis.apply_override(override)
                    logger.warning(
                        "drive %d (%s): commissioning override %s = %d (the drive had %d; "
                        "not saved on the drive)",
                        cfg.node_id,
                        cfg.joint,
                        override.address,
                        override.value,
                        before,
                    )
            c = axis.read_commissioning()
            found.append(c)
            logger.debug("drive %d (%s): %s", cfg.node_id, cfg.joint, c.summary())
            why = commissioning_problems(c, cfg.scaling.counts_per_rev)
            why += safety_problems(c, self.config.accept_factory_values)
            if why:
                problems[cfg.node_id] = why
                for text in why:
                    logger.error("drive %d (%s): %s", cfg.node_id, cfg.joint, text)
        with self._lock:
            self._commissioning = found
            self._problems = problems
        firmware = sorted({f"0x{c.firmware_version:04X}" for c in found if c is not None})
        logger.info(
            "commissioning of %d drives read (firmware %s): %s",
            len(found),
            ", ".join(firmware),
            f"{sum(map(len, problems.values()))} problems (above)" if problems else "fits",
        )

    def _read_references(self, axes: Sequence[Epos2Axis]) -> None:
        """Which axes are referenced: ``referenced_externally``, else the drive's bit 15.

        A drive that shows statusword bit 15 (position referenced to home) has been homed
        since its power-up and not reset: it stays referenced (also through a cleanup and
        configure). One that shows it clear is not, whatever the driver knew before (it was
        reset, e.g. by a power loss).
        """
        now = time.monotonic()
        found: Dict[int, AxisReference] = {}
        for cfg, axis in zip(self.config.axes, axes):
            if cfg.joint in self.config.referenced_externally:
                found[cfg.node_id] = AxisReference(
                    True,
                    "referenced externally (parameter referenced_externally): the count is "
                    "taken as it is",
                    external=True,
                    since=now,
                )
                continue
            statusword = axis.statusword()
            with self._lock:
                before = self._references.get(cfg.node_id)
            if is_referenced(statusword):
                kept = before is not None and before.referenced and not before.external
                how = (
                    before.how
                    if kept and before is not None
                    else "the drive reports its position referenced (statusword "
                    f"0x{statusword:04X}, bit 15): homed earlier and not reset since"
                )
                found[cfg.node_id] = AxisReference(True, how, since=now)
            else:
                lost = before is not None and before.referenced and not before.external
                if lost:
                    why = (
                        f"the drive lost its reference (statusword 0x{statusword:04X}, bit 15 "
                        "clear: reset or power loss): home it (~/home)"
                    )
                    logger.warning("drive %d (%s): %s", cfg.node_id, cfg.joint, why)
                elif before is not None and not before.referenced and not before.external:
                    why = before.how  # e.g. lost earlier, or its homing failed
                else:
                    why = (
                        f"not referenced since the drive's power-up (statusword "
                        f"0x{statusword:04X}, bit 15 clear): home it (~/home), or name it in "
                        "referenced_externally"
                    )
                found[cfg.node_id] = AxisReference(False, why, since=now)
        with self._lock:
            self._references = found
        missing = [a.joint for a in self.config.axes if not found[a.node_id].referenced]
        if missing:
            logger.info("not referenced yet: %s (home them: ~/home)", ", ".join(missing))

    def commissioning_mismatch(self) -> Optional[CommissioningMismatch]:
        """The reasons activation is refused, or ``None`` when the commissioning fits."""
        with self._lock:
            problems = [
                (a.node_id, a.joint, why)
                for a in self.config.axes
                for why in self._problems.get(a.node_id, ())
            ]
        return CommissioningMismatch(problems) if problems else None

    def activate(self) -> None:
        """Enable every drive in IPM, ready for a motion (:meth:`Epos2Axis.prepare_ipm`).

        Raises:
            DriverStateError: not inactive, or a drive is lost.
            CommissioningMismatch: a drive's commissioning does not fit (nothing enabled).
            ModeError: a drive does not show mode 7 in 0x6061 (it is not enabled).
            StateTransitionError: a drive did not reach Operation enabled.
            SdoError: a drive refused a write.
        """
        with self._lock:
            if self._state is not DriverState.INACTIVE:
                raise DriverStateError(f"activate: driver is {self._state}, not inactive")
            if self._lost:
                raise DriverStateError("activate: " + "; ".join(self._lost.values()))
        mismatch = self.commissioning_mismatch()
        if mismatch is not None:
            raise mismatch
        self._prepare_ipm()
        with self._lock:
            self._state = DriverState.ACTIVE
        self._set_status(MotionStatus(MotionState.IDLE))

    def deactivate(self) -> None:
        """Stop any motion and halt the drives (they stay powered)."""
        self._watch_enabled_since = None
        self.halt("driver deactivated")
        with self._lock:
            if self._state is DriverState.ACTIVE:
                self._state = DriverState.INACTIVE

    def cleanup(self) -> None:
        """Stop supervision and release the drives (back to unconfigured)."""
        self._watch_enabled_since = self._watch_fault_since = None
        if self._producers is not None:
            self._producers.disarm()  # a deliberate release: the heartbeat goes on until off
        self._stop_stream()
        self._monitor_stop.set()
        if (
            self._monitor_thread is not None
            and self._monitor_thread is not threading.current_thread()
        ):
            self._monitor_thread.join(timeout=2.0)
        self._monitor_thread = None
        if any(_powered(axis) for axis in self._axes):
            # e.g. on_error: a controlled stop first, never a moving axis powered off
            self.stop_and_disable("released", RELEASE_STOP_TIMEOUT)
        with self._lock:
            for axis in self._axes:
                try:
                    # Leave no drive powered without supervision: Shutdown (0x0006) switches
                    # the power stage off (Ready to switch on); read back to confirm.
                    axis.write(controlword_write(Controlword.SHUTDOWN, "shutdown on release"))
                    off = axis.state() not in POWERED_STATES
                except Epos2Error as exc:
                    logger.warning("drive %d: shutdown on release failed: %s", axis.node_id, exc)
                    off = False
                if not off:  # the watch stays on: the drive stops when the heartbeat does
                    logger.error(
                        "drive %d: power-off not confirmed; it keeps watching the master's "
                        "heartbeat, which now ends",
                        axis.node_id,
                    )
                else:
                    try:
                        # A deliberate release of a drive whose power stage is off: it stops
                        # watching the master's heartbeat (a crash leaves the watch on).
                        axis.set_consumer_heartbeat(self.config.master_node_id, 0)
                    except Epos2Error as exc:
                        logger.warning(
                            "drive %d: consumer heartbeat off failed: %s", axis.node_id, exc
                        )
                axis.close()
            self._axes = []
            self._references = {}
            self._homing_results = {}
            if self._producers is not None:
                self._producers.stop()
                self._producers = None
            self._state = DriverState.UNCONFIGURED

    # ------------------------------------------------------------------ motion
    def current_counts(self) -> List[Optional[int]]:
        """Latest position actual of every drive (qc), from the status TPDO (or configuration)."""
        out: List[Optional[int]] = []
        for i, axis in enumerate(self._axes):
            status = axis.status
            out.append(status.position if status is not None else self._initial_counts[i])
        return out

    def positions(self) -> np.ndarray:
        """Joint positions in SI units (m, rad), NaN for a drive not heard from."""
        counts = self.current_counts()
        return np.array(
            [
                a.scaling.counts_to_position(c) if c is not None else np.nan
                for a, c in zip(self.config.axes, counts)
            ]
        )

    def validate(
        self,
        names: Sequence[str],
        times_s: ArrayLike,
        positions: ArrayLike,
        velocities: Optional[ArrayLike],
    ) -> EncodedTrajectory:
        """Plan and validate a trajectory from the drives at rest where they are (no I/O).

        Args:
            names: joint name of each column.
            times_s: (N,) point times, s.
            positions: (N, J) joint positions (m, rad).
            velocities: (N, J) joint velocities (m/s, rad/s), or ``None`` (derived).

        Returns:
            The encoded knots, in configured joint order.

        Raises:
            TrajectoryRejected: with the joint, point and value concerned.
        """
        return self._plan(names, times_s, positions, velocities, self._rest_start(), 0.0).encoded

    def _rest_start(self) -> StartState:
        counts = self.current_counts()
        unknown = [a.node_id for a, c in zip(self.config.axes, counts) if c is None]
        if unknown:
            raise TrajectoryRejected(
                f"the position of drive(s) {unknown} is unknown (no status received yet)"
            )
        return StartState.at_rest([int(c) for c in counts if c is not None])

    def _plan(
        self,
        names: Sequence[str],
        times_s: ArrayLike,
        positions: ArrayLike,
        velocities: Optional[ArrayLike],
        start: StartState,
        offset_s: float,
    ) -> PlannedTrajectory:
        plan = plan_trajectory(
            names,
            times_s,
            positions,
            velocities,
            [a.scaling for a in self.config.axes],
            [a.limits for a in self.config.axes],
            start=start,
            offset_s=offset_s,
            check=self.config.check,
            tolerance=self.config.resample_tolerance,
        )
        self._check_bus_load(plan)
        self._check_drive_limits(plan)
        return plan

    def _check_drive_limits(self, plan: PlannedTrajectory) -> None:
        """Reject ``plan`` if a drive's own limits (read at configure) would abort it."""
        limits = self.drive_limits()
        if limits is not None:
            check_drive_limits(plan.encoded, [a.scaling for a in self.config.axes], limits)

    def _check_bus_load(self, plan: PlannedTrajectory) -> None:
        """Reject ``plan`` if the bus cannot carry its records with the status traffic."""
        check_bus_load(plan.encoded, self.config.bus_budget)

    def submit(
        self,
        names: Sequence[str],
        times_s: ArrayLike,
        positions: ArrayLike,
        velocities: Optional[ArrayLike] = None,
        *,
        stamp: Tuple[int, int] = (0, 0),
        start_delay: Optional[float] = None,
        seq: Optional[int] = None,
        received_at: Optional[float] = None,
    ) -> Optional[PlannedTrajectory]:
        """Plan and validate a trajectory whole, then stream it, or splice it into the motion.

        With joint_trajectory_controller's semantics (docs/driver.md, "Trajectory
        semantics"): the drives go from where they are (at rest, or the running motion's state
        at the splice) to the first point still ahead; a running motion is replaced from the
        splice on; no point at all (``times_s`` empty) stops the motion smoothly.

        Every refusal makes the motion status REJECTED (:meth:`reject`) before it is raised.

        Args:
            names: joint name of each column.
            times_s: (N,) ``time_from_start`` of every point, s; empty: stop.
            positions: (N, J) joint positions (m, rad).
            velocities: (N, J) joint velocities (m/s, rad/s), or ``None`` to derive them.
            stamp: the message's ``header.stamp`` ``(sec, nanosec)``, for the status.
            start_delay: ``header.stamp`` minus the receive time, s; ``None`` for a zero stamp
                (start now).
            seq: the trajectory's number (:func:`next_trajectory_seq` when ``None``).
            received_at: when it was received (``time.monotonic()``; default now).

        Returns:
            The plan being streamed, or ``None`` when nothing needed to move (an empty
            trajectory while idle, a stop ramp replaced by a halt).

        Raises:
            DriverStateError: not active, faulted (recover first), homing, or halted while
                planned.
            AxesNotReferenced: it would move axes that are not referenced (a
                :class:`DriverStateError`); nothing was sent.
            TrajectoryRejected: the trajectory is invalid; nothing was sent.
        """
        ident = TrajectoryIdentity(seq or next_trajectory_seq(), stamp)
        received = time.monotonic() if received_at is None else received_at
        self._refuse_unless_ready(ident)
        with self._lock:
            generation = self._halts
        stop = np.asarray(times_s).shape[:1] == (0,)
        if not stop:
            self._refuse_unreferenced(ident, names, positions)
        for _ in range(SPLICE_ATTEMPTS):
            streamer = self._running_streamer()
            if streamer is None:
                if stop:
                    self._set_status(
                        MotionStatus(
                            MotionState.FINISHED,
                            "empty trajectory: no motion to stop, the drives hold their position",
                            seq=ident.seq,
                            stamp=ident.stamp,
                        )
                    )
                    return None
                result = self._start_from_rest(
                    ident, names, times_s, positions, velocities, start_delay, received, generation
                )
            else:
                result = self._splice(
                    streamer,
                    ident,
                    None if stop else (names, times_s, positions, velocities),
                    start_delay,
                    received,
                    generation,
                )
            if not isinstance(result, _Retry):
                return result
        raise self._rejected(
            ident,
            "trajectory refused: it could not be spliced into the running motion in time "
            f"({SPLICE_ATTEMPTS} attempts)",
        )

    def submit_message(
        self,
        joint_names: Sequence[str],
        points: Sequence,
        *,
        stamp: Tuple[int, int] = (0, 0),
        start_delay: Optional[float] = None,
        seq: Optional[int] = None,
        received_at: Optional[float] = None,
    ) -> int:
        """Queue a JointTrajectory's fields for :meth:`submit` in the planner thread; returns.

        The message's shape is checked (:func:`~.trajectory_message.trajectory_arrays`) and
        the trajectory planned and validated in the driver's planner thread, so that a large
        trajectory does not hold up the caller (the node's executor keeps publishing).
        Trajectories are taken in the order they were queued. The outcome is the motion
        status (MOVING, REJECTED, ...) with the trajectory's number.

        Args:
            joint_names: the message's ``joint_names``.
            points: the message's ``points``.
            stamp: the message's ``header.stamp`` ``(sec, nanosec)``.
            start_delay: see :meth:`submit`.
            seq: the trajectory's number (:func:`next_trajectory_seq` when ``None``).
            received_at: see :meth:`submit` (default now).

        Returns:
            The trajectory's number.
        """
        names = list(joint_names)
        return self._queue(
            lambda: trajectory_arrays(names, points), stamp, start_delay, seq, received_at
        )

    def submit_serialized(
        self,
        data: bytes,
        *,
        start_delay: Optional[float] = None,
        seq: Optional[int] = None,
        received_at: Optional[float] = None,
    ) -> int:
        """Queue a serialized JointTrajectory (CDR, from a raw subscription) for :meth:`submit`.

        As :meth:`submit_message`; the message is read
        (:func:`~.trajectory_cdr.trajectory_from_cdr`) in the planner thread too.

        Args:
            data: the serialized message.
            start_delay: see :meth:`submit`.
            seq: the trajectory's number (:func:`next_trajectory_seq` when ``None``).
            received_at: see :meth:`submit` (default now).

        Returns:
            The trajectory's number.
        """
        try:
            stamp = trajectory_stamp_from_cdr(data)
        except TrajectoryRejected:
            stamp = (0, 0)
        return self._queue(
            lambda: trajectory_from_cdr(data).arrays, stamp, start_delay, seq, received_at
        )

    def _queue(
        self,
        read: Callable[[], TrajectoryArrays],
        stamp: Tuple[int, int],
        start_delay: Optional[float],
        seq: Optional[int],
        received_at: Optional[float],
    ) -> int:
        job = _PlannerJob(
            seq or next_trajectory_seq(),
            stamp,
            start_delay,
            time.monotonic() if received_at is None else received_at,
            read,
        )
        with self._lock:
            if self._planner is None or not self._planner.is_alive():
                self._planner = threading.Thread(
                    target=self._plan_jobs, name="epos2-planner", daemon=True
                )
                self._planner.start()
            self._jobs.put(job)
        return job.seq

    def _plan_jobs(self) -> None:
        while True:
            job = self._jobs.get()
            ident = TrajectoryIdentity(job.seq, job.stamp)
            try:
                try:
                    arrays = job.read()
                except TrajectoryRejected as exc:  # the message's shape
                    self.reject(str(exc), ident)
                    continue
                self.submit(
                    *arrays,
                    stamp=job.stamp,
                    start_delay=job.start_delay,
                    seq=job.seq,
                    received_at=job.received_at,
                )
            except (TrajectoryRejected, DriverStateError):
                pass  # reported by submit
            except Exception as exc:  # unexpected: say so, keep the planner alive
                logger.exception("planning trajectory %d failed", job.seq)
                self.reject(f"trajectory refused: {exc}", ident)
            finally:
                self._jobs.task_done()

    def _rejected(
        self, ident: "TrajectoryIdentity", reason: str, error: Optional[TrajectoryRejected] = None
    ) -> Epos2Error:
        """Publish REJECTED for ``ident`` (saying what still moves) and return the error."""
        self.reject(reason, ident)
        if error is not None:
            return error
        return DriverStateError(self.motion_status.reason)

    def _running_streamer(self) -> Optional[IpmStreamer]:
        """The streamer of the motion in progress, or ``None`` when the drives are idle."""
        with self._lock:
            thread, streamer = self._stream_thread, self._streamer
            if thread is None or not thread.is_alive() or self._stream_stop.is_set():
                return None
            return streamer

    def _start_from_rest(
        self,
        ident: "TrajectoryIdentity",
        names: Sequence[str],
        times_s: ArrayLike,
        positions: ArrayLike,
        velocities: Optional[ArrayLike],
        start_delay: Optional[float],
        received: float,
        generation: int,
    ) -> _Outcome:
        """Plan from rest and start the stream thread; ``_RETRY`` if a motion started meanwhile."""
        start_at: Optional[float] = None
        offset = 0.0
        if start_delay is not None:
            # a stamped trajectory runs on the clock: it starts once the drives are prepared
            latency = min(max(self.config.start_latency, 1.5 * self._prepare_time), 1.0)
            start_at = time.monotonic() + latency
            # Start up to 1 ms later, so that the stamp lies a whole number of ms from the
            # start: points on the stamp's millisecond grid are then knots themselves and
            # are not resampled (a planner's knots reach the drives exactly as planned).
            offset = math.floor((received + start_delay - start_at) * 1000.0) / 1000.0
            start_at = received + start_delay - offset
        t0 = time.monotonic()
        try:
            plan = self._plan(names, times_s, positions, velocities, self._rest_start(), offset)
        except TrajectoryRejected as exc:
            raise self._rejected(ident, str(exc), exc) from None
        self._note_plan_time(time.monotonic() - t0, plan.points_given)
        with self._lock:
            if self._running_streamer() is not None:
                return _RETRY  # another trajectory started while this one was planned
            self._refuse_unless_ready(ident, generation)
            stop = threading.Event()  # one per stream: a late old thread never sees it cleared
            self._stream_stop = stop
            motion = _Motion(ident, plan, base=0, total=plan.n_knots)
            self._active = motion
            streamer = IpmStreamer(
                self._axes,
                self.config.ipm,
                horizon=self.config.stream_horizon,
                end_lead=self.config.end_record_lead,
                producers=self._producers,
                counts_per_rev=[a.scaling.counts_per_rev for a in self.config.axes],
            )
            self._streamer = streamer
            self._stream_thread = threading.Thread(
                target=self._stream,
                args=(streamer, plan.encoded, start_at, stop),
                name="epos2-stream",
                daemon=True,
            )
            # under the lock: the stream's progress and final status wait for this MOVING
            self._stream_thread.start()
            self._set_status(self._moving(motion, 0))
        self._log_plan(ident, plan)
        return plan

    def _splice(
        self,
        streamer: IpmStreamer,
        ident: "TrajectoryIdentity",
        arrays: Optional[Tuple[Sequence[str], ArrayLike, ArrayLike, Optional[ArrayLike]]],
        start_delay: Optional[float],
        received: float,
        generation: int,
    ) -> _Outcome:
        """Replace the running motion from a splice point; ``_RETRY`` when it ended meanwhile.

        The splice point is reserved far enough ahead for the planning (three times what a
        trajectory of this size took lately, plus :data:`SPLICE_MIN_LEAD`), the trajectory is
        planned from the state there, and the records after it are replaced
        (:meth:`IpmStreamer.commit_splice`). A rejection only releases the reservation: the
        running motion goes on as it was.
        """
        old = self._active
        old_seq = old.ident.seq if old is not None else 0
        n_points = 2 if arrays is None else max(len(np.atleast_1d(arrays[1])), 2)
        lead = SPLICE_MIN_LEAD + 3.0 * self._expected_plan_time(n_points)
        point = streamer.reserve_splice(lead)
        if point is None:
            return self._wait_for_end(streamer)
        t0 = time.monotonic()
        try:
            plan = self._plan_splice(ident, arrays, point, old_seq, start_delay, received)
        except TrajectoryRejected as exc:
            streamer.release_splice()
            if arrays is None:  # the stop ramp leaves the limits: halt instead
                self._halt_for_stop(ident, old_seq, str(exc))
                return None
            raise self._rejected(ident, str(exc), exc) from None
        self._note_plan_time(time.monotonic() - t0, n_points)
        with self._lock:
            if self._halts != generation:
                streamer.release_splice()
                raise self._rejected(
                    ident, "trajectory refused: the motion was halted while it was planned"
                )
            if not streamer.commit_splice(point, plan.encoded):
                return _RETRY
            previous = self._active
            motion = _Motion(
                ident,
                plan,
                base=point.index + 1,
                total=plan.n_knots - 1,
                finish_reason="stopped (empty trajectory): at rest" if arrays is None else "",
            )
            self._active = motion
            # REPLACED names the new trajectory in active_seq; its MOVING follows with the next
            # progress report (not at once: a latched depth-1 reader keeps the REPLACED)
            sent = min(point.index + 1 - previous.base, previous.total) if previous else 0
            self._set_status(
                MotionStatus(
                    MotionState.REPLACED,
                    f"replaced by trajectory {ident.seq} "
                    f"{'(empty: smooth stop) ' if arrays is None else ''}"
                    f"{point.time_ms / 1000.0:.3f} s into the motion "
                    f"({sent} of {previous.total if previous else 0} points sent)",
                    points_total=previous.total if previous else 0,
                    points_sent=sent,
                    seq=previous.ident.seq if previous else 0,
                    stamp=previous.ident.stamp if previous else (0, 0),
                    active_seq=ident.seq,
                    resampling_error=previous.errors if previous else (),
                )
            )
        self._log_plan(ident, plan, spliced_at=point)
        return plan

    def _note_plan_time(self, seconds: float, n_points: int) -> None:
        """Keep the planning times (the largest recent ones) for the splice leads.

        Small trajectories measure the fixed cost, large ones (1000 points or more) the cost
        per point.
        """
        with self._lock:
            if n_points < 1000:
                self._plan_small = min(max(seconds, 0.8 * self._plan_small), PLAN_SMALL_CAP)
            else:
                rate = seconds / n_points
                self._plan_rate = max(rate, 0.8 * self._plan_rate, PLAN_RATE_FLOOR)

    def _expected_plan_time(self, n_points: int) -> float:
        """What planning ``n_points`` points should take, s (from the recent plans)."""
        with self._lock:
            return self._plan_small + self._plan_rate * n_points

    def _plan_splice(
        self,
        ident: "TrajectoryIdentity",
        arrays: Optional[Tuple[Sequence[str], ArrayLike, ArrayLike, Optional[ArrayLike]]],
        point: SplicePoint,
        old_seq: int,
        start_delay: Optional[float],
        received: float,
    ) -> PlannedTrajectory:
        start = StartState(
            point.counts,
            point.rpm,
            f"where trajectory {old_seq} is at the splice ({point.time_ms / 1000.0:.3f} s)",
        )
        axes = [a.scaling for a in self.config.axes]
        limits = [a.limits for a in self.config.axes]
        if arrays is None:
            plan = plan_stop(axes, limits, start=start, check=self.config.check)
            self._check_bus_load(plan)
            self._check_drive_limits(plan)
            return plan
        # time_from_start counts from the stamp, or from the receive time for a zero stamp
        offset = received + (start_delay or 0.0) - point.at
        names, times_s, positions, velocities = arrays
        return self._plan(names, times_s, positions, velocities, start, offset)

    def _wait_for_end(self, streamer: IpmStreamer) -> _Outcome:
        """The running motion cannot be spliced (not started yet, or ending): wait, retry."""
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and self._running_streamer() is streamer:
            if streamer.reserve_splice(0.0, reserve=False) is not None:
                break  # started meanwhile: splice now
            time.sleep(0.005)
        return _RETRY

    def _halt_for_stop(self, ident: "TrajectoryIdentity", old_seq: int, why: str) -> None:
        self.halt(
            f"halted (0x010F) for the empty trajectory {ident.seq}: a smooth stop of trajectory "
            f"{old_seq} within the joint limits is not possible ({why})"
        )

    def _log_plan(
        self,
        ident: "TrajectoryIdentity",
        plan: PlannedTrajectory,
        spliced_at: Optional[SplicePoint] = None,
    ) -> None:
        where = (
            f", spliced {spliced_at.time_ms / 1000.0:.3f} s into the running motion"
            if spliced_at is not None
            else ""
        )
        scalings = [a.scaling for a in self.config.axes]
        logger.debug("trajectory %d: %s%s", ident.seq, plan.summary(scalings), where)
        worst: Dict[str, float] = {}
        for scaling, error in zip(scalings, plan.resampling_error):
            worst[scaling.joint_unit] = max(worst.get(scaling.joint_unit, 0.0), float(error))
        points = f"{plan.points_given} points" if plan.kind == "trajectory" else plan.kind
        logger.info(
            "trajectory %d: %s, %.3f s (%d knots), resampling error <= %s%s",
            ident.seq,
            points,
            plan.encoded.duration_ms / 1000.0,
            plan.n_knots,
            ", ".join(f"{e:.2g} {unit}" for unit, e in worst.items()),
            where,
        )

    def _moving(self, motion: "_Motion", sent: int, reason: str = "") -> MotionStatus:
        return MotionStatus(
            MotionState.MOVING,
            reason,
            points_total=motion.total,
            points_sent=min(max(sent, 0), motion.total),
            seq=motion.ident.seq,
            stamp=motion.ident.stamp,
            active_seq=motion.ident.seq,
            resampling_error=motion.errors,
            start_late=motion.start_late,
        )

    def _refuse_unreferenced(
        self, ident: "TrajectoryIdentity", names: Sequence[str], positions: ArrayLike
    ) -> None:
        """Reject and raise :class:`AxesNotReferenced` if unreferenced axes would move."""
        references = self.references
        if all(r.referenced for r in references):
            return
        current = self.positions()
        unreferenced = [
            (a.joint, a.scaling, float(p) if math.isfinite(p) else None)
            for a, r, p in zip(self.config.axes, references, current)
            if not r.referenced
        ]
        moving = unreferenced_moves(names, positions, unreferenced)
        if not moving:
            return
        reason = (
            f"trajectory refused: {', '.join(moving)} not referenced (after power-up an "
            "incremental encoder's count is arbitrary, so the joint's position and limits "
            "mean nothing): home the axes (~/home), or name the joints in the parameter "
            "referenced_externally if they are referenced otherwise (absolute encoder, homed "
            "by another tool)"
        )
        self.reject(reason, ident)
        raise AxesNotReferenced(moving, reason)

    def _refuse_unless_ready(
        self, ident: Optional["TrajectoryIdentity"] = None, generation: Optional[int] = None
    ) -> None:
        """Reject and raise :class:`DriverStateError` unless a trajectory may start now."""
        with self._lock:
            problem = ""
            if self._state is not DriverState.ACTIVE:
                problem = f"trajectory refused: the driver is {self._state}, not active"
            elif self._status.state == MotionState.FAULT or self._fault_reason or self._lost:
                why = self._fault_reason or self._status.reason
                problem = (
                    f"trajectory refused: the drives are in fault ({why}); call ~/recover first"
                )
            elif self._homing_active:
                problem = "trajectory refused: the drives are homing (~/home); wait for its end"
            elif generation is not None and self._halts != generation:
                problem = "trajectory refused: the motion was halted while it was planned"
            if problem:
                self.reject(problem, ident)
                raise DriverStateError(problem)

    def wait(self, timeout: Optional[float] = None) -> MotionStatus:
        """Block until the current motion ends (or ``timeout`` s); return the status."""
        thread = self._stream_thread
        if thread is not None:
            thread.join(timeout)
        return self.motion_status

    def _report_progress(self, streamer: IpmStreamer, sent: int) -> None:
        with self._lock:  # never overwrite a FAULT or HALTED set meanwhile
            motion = self._active
            if (
                motion is not None
                and streamer is self._streamer
                and self._status.state
                in (MotionState.MOVING, MotionState.REJECTED, MotionState.REPLACED)
                and not self._stream_stop.is_set()
            ):
                self._set_status(self._moving(motion, sent - motion.base))

    def _points_of_active(self, sent: int) -> Tuple[int, int]:
        motion = self._active
        if motion is None:
            return 0, 0
        return motion.total, min(max(sent - motion.base, 0), motion.total)

    def _stream(
        self,
        streamer: IpmStreamer,
        trajectory: EncodedTrajectory,
        start_at: Optional[float],
        stop: threading.Event,
    ) -> None:
        begun = time.monotonic()

        def started(at: float) -> None:
            with self._lock:  # how long the set-up took (without waiting for start_at)
                self._prepare_time = max(
                    0.8 * self._prepare_time, at - begun - streamer.start_wait
                )
                if self._active is not None and self._streamer is streamer:
                    self._active.start_late = streamer.start_late
            self._report_progress(streamer, streamer.points_sent)  # a MOVING with it, now
            if streamer.start_late > 0.05:
                logger.warning(
                    "motion started %.3f s after the time its header.stamp asks for",
                    streamer.start_late,
                )

        try:
            finished = streamer.run(
                trajectory,
                loop_period=self.config.loop_period,
                enable_timeout=self.config.enable_timeout,
                health_check=self._check_health,
                stop=stop,
                on_progress=lambda sent: self._report_progress(streamer, sent),
                start_at=start_at,
                on_start=started,
            )
        except (
            DriveFault,
            DriveTimeout,
            FlowControlError,
            SdoError,
            StateTransitionError,
            DriveLost,
            DriveLeftOperation,
            TransmitQueueFull,
            ControllerBusOff,
        ) as exc:
            if not stop.is_set():
                self._fault(exc, *self._points_of_active(streamer.points_sent))
            return
        except Exception as exc:  # unexpected: still stop the axes and say so
            logger.exception("streaming failed")
            self._fault(exc, *self._points_of_active(streamer.points_sent))
            return
        if not finished:
            return
        with self._lock:
            motion = self._active
            if stop.is_set() or streamer is not self._streamer:
                return
            if motion and self._status.state in (
                MotionState.MOVING,
                MotionState.REJECTED,
                MotionState.REPLACED,
            ):
                self.trajectories_done += 1
                self._active = None
                self._set_status(
                    MotionStatus(
                        MotionState.FINISHED,
                        motion.finish_reason,
                        points_total=motion.total,
                        points_sent=motion.total,
                        seq=motion.ident.seq,
                        stamp=motion.ident.stamp,
                        resampling_error=motion.errors,
                    )
                )

    def _stop_stream(self) -> None:
        self._stream_stop.set()
        thread = self._stream_thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=2.0)

    def _halt_all(self, faulted: int = 0, fault_at: Optional[float] = None) -> List[str]:
        """Halt every reachable drive (controlword 0x010F); return what failed.

        With :attr:`DriverConfig.coordinated_halt` (and the SYNC producer running) every
        axis comes to rest at the same time (:meth:`_coordinated_halt`); otherwise, or if
        that fails, each drive gets 0x010F by RPDO2 and stops with its own 0x6084.

        Args:
            faulted: node id of a drive in fault reaction (it gets nothing: it ramps as its
                0x605E says, and the others stop no sooner than it), 0: none.
            fault_at: when its EMCY arrived (``time.monotonic()``): its ramp began then.

        Drives whose halt the interface refused with a full transmit queue are named together
        (the pacer then gives each frame only a short retry: the bus is stuck).
        """
        if self.config.coordinated_halt:
            try:
                return self._coordinated_halt(faulted, fault_at)
            except Exception as exc:  # fall back to the drives' own ramps
                logger.warning("coordinated halt failed (%s): each drive stops on its own", exc)
        failed = []
        queue_full: List[int] = []
        for cfg, axis in zip(self.config.axes, self._axes):
            if cfg.node_id in self._lost or cfg.node_id == faulted:
                continue
            try:
                axis.send_controlword_pdo(Controlword.IPM_HALT)
            except TransmitQueueFull:
                queue_full.append(cfg.node_id)
            except Exception as exc:  # bus gone: keep halting the others
                failed.append(f"drive {cfg.node_id}: {exc}")
        if queue_full:
            failed.append(_queue_full_halt(queue_full))
        return failed

    def _coordinated_halt(self, faulted: int, fault_at: Optional[float] = None) -> List[str]:
        """Halt the drives on one SYNC, each with the deceleration that stops all together.

        The velocities are the ones commanded now (the running stream's knots); the caps
        are each drive's 0x6084 for a halt, its quick stop deceleration 0x6085 when another
        drive faulted (the stop is then an emergency, and no axis must stop later than
        needed). A faulted drive's own reaction (its 0x605E ramp of ``T_f`` from the
        velocity it had when its EMCY arrived, ``d`` ago) sets the others' stop time to
        ``T_f - 2 d`` (see :mod:`.stop_ramps`).
        After the stop, :meth:`_restore_decelerations` gives every drive its 0x6084 back
        (by SDO, :data:`RESTORE_DECELERATION_DELAY` after the stop time).

        Raises:
            RuntimeError: no SYNC producer runs (the caller falls back).
        """
        producers = self._producers
        if producers is None or not producers.running:
            raise RuntimeError("no SYNC producer")
        streamer = self._streamer
        now = time.monotonic()
        since = min(max(now - fault_at, 0.0), 1.0) if fault_at is not None else 0.0
        if streamer is not None:
            velocities = streamer.commanded_velocities(now)
            at_fault = streamer.commanded_velocities(now - since)
        else:
            velocities = at_fault = np.zeros(len(self._axes))
        caps, min_time, min_axis = [], 0.0, None
        for j, (cfg, axis) in enumerate(zip(self.config.axes, self._axes)):
            c = self._commissioning[j]
            own = axis.profile_deceleration or (c.profile_deceleration if c else 0)
            quick = c.quick_stop_deceleration if c else own
            caps.append(max(int(quick if faulted else own), 1))
            if cfg.node_id == faulted and c is not None:
                reaction = fault_reaction_deceleration(
                    c.fault_reaction_option, own or c.profile_deceleration, quick
                )
                # The others ran on at full speed for `since`, while this axis already
                # ramped: stopping them `2 since` before its ramp ends puts every axis at
                # the same fraction of its stopping distance at rest (stop_ramps docstring).
                left = fault_reaction_time(at_fault[j], reaction) - 2.0 * since
                min_time, min_axis = max(left, 0.0), j
        ramps = coordinated_decelerations(velocities.tolist(), caps, min_time, min_axis)
        targets = [
            (cfg, axis, dec)
            for cfg, axis, dec in zip(self.config.axes, self._axes, ramps.decelerations)
            if cfg.node_id not in self._lost and cfg.node_id != faulted
        ]
        failed: List[str] = []
        queue_full: List[int] = []

        def send() -> None:
            for cfg, axis, dec in targets:
                try:
                    axis.send_sync_control(Controlword.IPM_HALT, dec)
                except TransmitQueueFull:
                    queue_full.append(cfg.node_id)
                except Exception as exc:  # keep halting the others
                    failed.append(f"drive {cfg.node_id}: {exc}")

        try:
            producers.send_then_sync(send)
        except TransmitQueueFull:
            # the SYNC could not leave either: the bus is stuck, RPDO2 would not leave now
            queue_full = [cfg.node_id for cfg, _, _ in targets]
        if queue_full:
            failed.append(_queue_full_halt(sorted(set(queue_full))))
            return failed
        self.last_stop = ramps
        if ramps.stop_time > 0.0:
            limited_by = (
                self.config.axes[ramps.limited_by].joint if ramps.limited_by is not None else "-"
            )
            logger.info(
                "halt: every axis at rest in %.3f s (limited by %s)", ramps.stop_time, limited_by
            )
            logger.debug("halt: decelerations %s rpm/s", list(ramps.decelerations))
        timer = threading.Timer(
            ramps.stop_time + RESTORE_DECELERATION_DELAY,
            self._restore_decelerations,
            args=([axis for _, axis, _ in targets],),
        )
        timer.daemon = True
        timer.start()
        return failed

    def _restore_decelerations(self, axes: Sequence[Epos2Axis]) -> None:
        """After a coordinated halt: each drive gets its own 0x6084 back, by SDO.

        Not by RPDO3, whose controlword would re-enable a drive powered off meanwhile (the
        controlled stop of a shutdown). A start meanwhile sends the drive's own 0x6084
        itself, so the write is the same value in any order.
        """
        for axis in axes:
            own, sent = axis.profile_deceleration, axis.sync_control
            if own is None or sent is None or sent[1] == own:
                continue
            try:
                axis.write(
                    SdoWrite(
                        PROFILE_DECELERATION.index,
                        PROFILE_DECELERATION.subindex,
                        own,
                        canopen.objectdictionary.UNSIGNED32,
                        "profile deceleration back to the drive's own after a halt",
                    )
                )
                axis.sync_control = (sent[0], own)
            except Exception as exc:  # bus gone or drive lost: reported, not raised
                logger.warning("drive %d: 0x6084 not restored after a halt: %s", axis.node_id, exc)

    def halt(self, reason: str = "halt requested") -> None:
        """Stop streaming and halt every drive (decelerate with the profile deceleration)."""
        with self._lock:
            self._halts += 1
            was_moving = self._status.state == MotionState.MOVING or self._active is not None
            if self._homing_active:
                self._homing_stop.set()  # home() halts the drives still homing
        self._stop_stream()
        if self._axes:
            self._halt_all()
        with self._lock:
            status, motion = self._status, self._active
            if status.state != MotionState.FAULT:
                total, sent = (
                    (motion.total, min(status.points_sent, motion.total))
                    if motion is not None
                    else (status.points_total, status.points_sent)
                )
                self._active = None
                self._set_status(
                    MotionStatus(
                        MotionState.HALTED,
                        reason if was_moving else f"{reason} (no motion)",
                        points_total=total,
                        points_sent=sent,
                        seq=motion.ident.seq if motion is not None else 0,
                        stamp=motion.ident.stamp if motion is not None else (0, 0),
                        resampling_error=motion.errors if motion is not None else (),
                    )
                )
            self._active = None

    def _fault(self, exc: BaseException, points_total: int = 0, points_sent: int = 0) -> None:
        node_id = getattr(exc, "node_id", 0) or 0
        with self._lock:
            if self._status.state == MotionState.FAULT or self._fault_reason:
                return
            self._stream_stop.set()
            fault_at = getattr(exc, "received_at", None)
            failed = self._halt_all(node_id, fault_at) if self._axes else []
            joint = self._joint_of(node_id)
            who = f"drive {node_id} ({joint}): " if node_id else ""
            text = str(exc)
            prefix = f"node {node_id}: "
            if text.startswith(prefix):
                text = text[len(prefix) :]
            reason = f"{who}{text}; all drives halted"
            if points_total:
                reason += f", {points_sent} of {points_total} points sent"
            if failed:
                reason += "; halt failed for " + ", ".join(failed)
            motion = self._active
            self._active = None
            self._fault_reason = reason
            self._set_status(
                MotionStatus(
                    MotionState.FAULT,
                    reason,
                    node_id,
                    joint,
                    points_total,
                    points_sent,
                    seq=motion.ident.seq if motion is not None else 0,
                    stamp=motion.ident.stamp if motion is not None else (0, 0),
                    resampling_error=motion.errors if motion is not None else (),
                )
            )

    # ------------------------------------------------------------------ supervision
    def _check_health(self) -> None:
        """Raise for a lost drive, a new EMCY or a bus-off controller (stream, monitor loops)."""
        self._check_can_state()
        now = time.monotonic()
        for cfg, axis in zip(self.config.axes, self._axes):
            age = axis.heartbeat_age()
            status = axis.status
            why = ""
            if age is not None and age > self.config.heartbeat_timeout:
                why = (
                    f"stopped answering: heartbeat lost (none for {age:.2f} s, "
                    f"timeout {self.config.heartbeat_timeout:.2f} s)"
                )
            elif status is not None and now - status.time > self.config.status_timeout:
                why = (
                    f"stopped answering: no status TPDO for {now - status.time:.2f} s "
                    f"(timeout {self.config.status_timeout:.2f} s)"
                )
            if why:
                with self._lock:
                    self._lost.setdefault(cfg.node_id, f"drive {cfg.node_id} ({cfg.joint}): {why}")
                raise DriveLost(cfg.node_id, why)
            if status is not None:
                self._watch_reference(cfg, status.statusword, status.time)
            faults = axis.faults()
            with self._lock:
                new = faults[self._seen_faults[cfg.node_id] :]
                self._seen_faults[cfg.node_id] = len(faults)
                self._history[cfg.node_id].extend(new)
            if new:
                raise new[0]
            if status is not None:
                self._watch_state(cfg, status)

    def _check_can_state(self) -> None:
        """Log a change of the CAN controller state; raise while it is bus-off (not faulted)."""
        watch = self._can_watch
        if watch is None:
            return
        current = watch.state
        with self._lock:
            previous, self._can_state = self._can_state, current
            faulted = self._status.state == MotionState.FAULT or bool(self._fault_reason)
        action = state_action(previous, current, self.bus_name)
        if action is None:
            return
        if action.fault and not faulted:
            raise ControllerBusOff(action.message)  # the FAULT status logs it
        if action.level is not None:
            logger.log(action.level, "%s", action.message)

    def _watch_state(self, cfg: AxisConfig, status: DriveStatus) -> None:
        """Raise when a drive's status TPDO shows a state the driver did not command.

        Fault (from configure on, outside ``~/recover``) and, while active and not homing,
        anything but Operation enabled, or "ip mode active" clear while a motion runs: a
        drive that quick-stopped on an enable input, or whose EMCY was lost.
        """
        state = status.state
        fault_since, enabled_since = self._watch_fault_since, self._watch_enabled_since
        where = f"statusword 0x{status.statusword:04X}, no EMCY"
        if state in (State402.FAULT, State402.FAULT_REACTION_ACTIVE):
            if fault_since is None or status.time <= fault_since:
                return
            # a drive sends its EMCY as it faults: give the frame time to arrive and be read
            first = self._fault_seen.setdefault(cfg.node_id, status.time)
            if status.time - first >= FAULT_EMCY_GRACE:
                raise DriveLeftOperation(cfg.node_id, f"in {state.value.lower()} ({where})")
            return
        self._fault_seen.pop(cfg.node_id, None)
        if enabled_since is None or status.time <= enabled_since or self._homing_active:
            return
        if self._state is not DriverState.ACTIVE:
            return
        if state is not State402.OPERATION_ENABLED:
            raise DriveLeftOperation(
                cfg.node_id, f"left operation enabled: {state.value.lower()} ({where})"
            )
        streamer = self._streamer
        window = None
        if streamer is not None and self._active is not None and not self._stream_stop.is_set():
            window = streamer.interpolation_window
        margin = 3.0 * self.config.sync_period
        if (
            window is not None
            and window[0] + margin < status.time < window[1] - margin
            and not status.ip_active
        ):
            raise DriveLeftOperation(
                cfg.node_id,
                f"stopped interpolating while records remain (0x20C4:01 = "
                f"0x{status.buffer_status:04X}, ip mode active clear, no EMCY)",
            )

    def _watch_reference(self, cfg: AxisConfig, statusword: int, received: float) -> None:
        """Drop the reference of a drive whose status shows bit 15 clear (a reset drive)."""
        with self._lock:
            ref = self._references.get(cfg.node_id)
            if (
                ref is None
                or not ref.referenced
                or ref.external
                or self._homing_active
                or received < ref.since + _REFERENCE_SETTLE
                or is_referenced(statusword)
            ):
                return
            why = (
                f"the drive lost its reference (status TPDO statusword 0x{statusword:04X}, "
                "bit 15 clear: reset or power loss): home it again (~/home)"
            )
            self._references[cfg.node_id] = AxisReference(False, why, since=time.monotonic())
        logger.warning("drive %d (%s): %s", cfg.node_id, cfg.joint, why)

    def _monitor(self) -> None:
        period = max(self.config.loop_period, 0.01)
        while not self._monitor_stop.wait(period):
            producers = self._producers
            if producers is not None:
                producers.kick()  # SYNC and the heartbeat go on while this loop runs
            try:
                streamer = self._streamer
                if streamer is not None:
                    # The stream loop itself may be the one that is late: check from here too.
                    streamer.check_keeping_up()
                self._check_health()
            except (
                DriveLost,
                DriveLeftOperation,
                DriveFault,
                FlowControlError,
                ControllerBusOff,
            ) as exc:
                streamer = self._streamer
                self._fault(exc, *self._points_of_active(streamer.points_sent if streamer else 0))

    def recover(self) -> None:
        """Fault reset and re-enable every drive in IPM; the motion state returns to IDLE.

        Raises:
            DriverStateError: not configured, or homing.
            DrivesNotResponding: a drive still does not answer.
            CommissioningMismatch: (active) a drive's commissioning no longer fits.
        """
        with self._lock:
            if self._state is DriverState.UNCONFIGURED:
                raise DriverStateError("recover: driver is unconfigured; configure it first")
            if self._homing_active:
                raise DriverStateError("recover refused: the axes are homing; ~/halt stops it")
            self._watch_enabled_since = self._watch_fault_since = None
        self._stop_stream()
        self._check_answering(self._axes)
        # A drive may have rebooted (e.g. after a power loss): its heartbeats and PDO layout are
        # written again before it is brought back, the overrides too, and its commissioning
        # is read again.
        if self._producers is not None:
            self._producers.start()
        self._start_communication(self._axes)
        self._read_commissioning(self._axes)
        self._read_references(self._axes)
        mismatch = self.commissioning_mismatch()
        if mismatch is not None and self._state is DriverState.ACTIVE:
            raise mismatch  # e.g. a drive was replaced by one commissioned otherwise
        for axis in self._axes:
            axis.clear_faults()
        with self._lock:
            self._seen_faults = {a.node_id: 0 for a in self.config.axes}
            self._lost.clear()
            self._fault_reason = ""
        if self._state is DriverState.ACTIVE:
            self._prepare_ipm()
        self._watch_fault_since = time.monotonic()
        self._set_status(MotionStatus(MotionState.IDLE, "recovered"))

    # ------------------------------------------------------------------ homing
    def home(
        self, joints: Optional[Sequence[str]] = None, *, only_unreferenced: bool = False
    ) -> HomingReport:
        """Home the axes (CiA 402 homing mode 6), all at once, and return to IPM.

        Every axis asked for (all by default) that has a homing set-up
        (:attr:`AxisConfig.homing`) and is not referenced externally is set up and started
        (:meth:`Epos2Axis.prepare_homing`, :meth:`Epos2Axis.start_homing`, one after the
        other, then the start edges back to back); then the statusword of each is polled
        until it is attained (the axis is then referenced at its home position), fails
        (bit 13: the reference was not found), or :attr:`DriverConfig.homing_timeout` runs
        out (the axis is halted). :meth:`halt` interrupts it (the axes still homing are
        halted), as does a drive fault or a lost drive (the monitor's FAULT). Afterwards every
        drive is brought back to Operation enabled in IPM, unless the drives are in fault
        (then ``~/recover``). An axis that fails is not referenced (its reference was dropped
        at the start); the others stay referenced.

        Args:
            joints: the joints to home; ``None``: every joint.
            only_unreferenced: skip the axes that are referenced already (what ``~/init``
                does with ``home_on_init``).

        Returns:
            The outcome of every axis (:class:`~.referencing.HomingReport`; ``ok`` when all
            homed).

        Raises:
            DriverStateError: not active, in fault, a trajectory executing, or a homing
                already running (nothing was written).
            ConfigError: an unknown joint, or a joint without a homing set-up.
        """
        started_at = time.monotonic()
        names = self.config.joint_names
        wanted = list(names) if joints is None else list(joints)
        unknown = [j for j in wanted if j not in names]
        if unknown:
            raise ConfigError("joints", f"home: {unknown} are not joints of {list(names)}")
        with self._lock:
            problem = ""
            streamer = self._running_streamer()
            if self._state is not DriverState.ACTIVE:
                problem = (
                    f"homing refused: the driver is {self._state}, not active; call ~/init first"
                )
            elif self._homing_active:
                problem = "homing refused: a homing is already in progress"
            elif self._status.state == MotionState.FAULT or self._fault_reason or self._lost:
                why = self._fault_reason or self._status.reason or "; ".join(self._lost.values())
                problem = f"homing refused: the drives are in fault ({why}); call ~/recover first"
            elif streamer is not None:
                seq = self._active.ident.seq if self._active is not None else 0
                problem = (
                    f"homing refused: trajectory {seq} is executing; stop it first (~/halt, or an "
                    "empty trajectory) or wait for its end"
                )
            if problem:
                raise DriverStateError(problem)
            self._homing_active = True
            self._homing_stop.clear()
        try:
            return self._home(wanted, only_unreferenced, started_at)
        finally:
            with self._lock:
                self._homing_active = False

    def _home(
        self, wanted: Sequence[str], only_unreferenced: bool, started_at: float
    ) -> HomingReport:
        skipped: List[Tuple[str, str]] = []
        selected: List[Tuple[int, AxisConfig, Epos2Axis, JointHoming, HomingSetup]] = []
        missing: List[str] = []
        for i, (cfg, axis) in enumerate(zip(self.config.axes, self._axes)):
            if cfg.joint not in wanted:
                continue
            with self._lock:
                ref = self._references.get(cfg.node_id, _NOT_READ)
            if ref.external:
                skipped.append((cfg.joint, "referenced externally"))
                continue
            if only_unreferenced and ref.referenced:
                skipped.append((cfg.joint, "already referenced"))
                continue
            if cfg.homing is None or cfg.homing_setup is None:
                missing.append(cfg.joint)
                continue
            selected.append((i, cfg, axis, cfg.homing, cfg.homing_setup))
        if missing:  # before any axis moves
            raise ConfigError(
                "homing_method",
                f"homing refused: no homing_method for {', '.join(missing)} (0, the default); "
                "set one per joint (35 = here, only if the robot stands at home_position)",
            )
        outcomes: Dict[int, HomingOutcome] = {}

        def failed(i: int, cfg: AxisConfig, exc: Epos2Error, elapsed: float = 0.0) -> None:
            outcomes[i] = HomingOutcome(
                cfg.joint, cfg.node_id, False, _strip_who(str(exc), cfg), elapsed, error=exc
            )

        running: Dict[int, Tuple[AxisConfig, Epos2Axis, JointHoming, HomingSetup]] = {}
        if selected:
            logger.info("homing %s", ", ".join(cfg.joint for _, cfg, _, _, _ in selected))
        for i, cfg, axis, homing, setup in selected:
            logger.debug(
                "drive %d (%s): homing with %s",
                cfg.node_id,
                cfg.joint,
                homing.describe(cfg.scaling),
            )
            with self._lock:  # the drive drops its reference when the homing starts
                self._references[cfg.node_id] = AxisReference(
                    False, f"homing in progress ({homing.describe(cfg.scaling)})"
                )
            try:
                axis.prepare_homing(setup, self.config.enable_timeout, joint=cfg.joint)
            except Epos2Error as exc:
                failed(i, cfg, exc)
                continue
            running[i] = (cfg, axis, homing, setup)
        started: Dict[int, float] = {}
        for i, (cfg, axis, _, _) in running.items():
            try:
                axis.start_homing()
                started[i] = time.monotonic()
            except Epos2Error as exc:
                failed(i, cfg, exc)
        pending = {i: running[i] for i in started}
        seen_running: set = set()
        while pending:
            with self._lock:
                interrupted = (
                    "homing interrupted by a halt (~/halt)" if self._homing_stop.is_set() else ""
                )
                if self._fault_reason:
                    interrupted = f"homing stopped by a fault: {self._fault_reason}"
            if interrupted:
                for i, (cfg, axis, homing, _) in pending.items():
                    elapsed = time.monotonic() - started[i]
                    try:  # one that was attained meanwhile counts
                        status, statusword = axis.homing_status()
                        if status in (
                            HomingStatus.ATTAINED,
                            HomingStatus.COMPLETED,
                        ) and is_referenced(statusword):
                            outcomes[i] = self._homed(cfg, axis, homing, elapsed)
                            continue
                        axis.halt_homing()
                    except Epos2Error:
                        pass  # the fault's halt already went out by RPDO
                    failed(i, cfg, HomingError(cfg.node_id, cfg.joint, interrupted), elapsed)
                break
            for i in list(pending):
                cfg, axis, homing, setup = pending[i]
                try:
                    status, statusword = axis.homing_status()
                except Epos2Error as exc:
                    failed(i, cfg, exc, time.monotonic() - started[i])
                    del pending[i]
                    continue
                now = time.monotonic()
                elapsed = now - started[i]
                if status is HomingStatus.IN_PROGRESS or elapsed > HOMING_START_GRACE:
                    seen_running.add(i)
                why = homing_failure(status, statusword, setup, i in seen_running)
                if why:
                    failed(i, cfg, HomingError(cfg.node_id, cfg.joint, why), elapsed)
                    del pending[i]
                elif status in (HomingStatus.ATTAINED, HomingStatus.COMPLETED):
                    outcomes[i] = self._homed(cfg, axis, homing, elapsed)
                    del pending[i]
                elif elapsed > self.config.homing_timeout:
                    try:
                        axis.halt_homing()
                        where = cfg.scaling.counts_to_position(axis.read(POSITION_ACTUAL_VALUE))
                        detail = (
                            f"statusword 0x{statusword:04X}, still searching the "
                            f"{setup.info.reference} at {where:.6g} {cfg.scaling.joint_unit} "
                            "(uncalibrated count)"
                        )
                    except Epos2Error as exc:
                        detail = f"statusword 0x{statusword:04X}; halt failed: {exc}"
                    timeout = self.config.homing_timeout
                    failed(i, cfg, HomingTimeout(cfg.node_id, cfg.joint, timeout, detail), elapsed)
                    del pending[i]
            if pending:
                time.sleep(self.config.homing_poll)
        for i, outcome in outcomes.items():
            cfg = self.config.axes[i]
            with self._lock:
                self._homing_results[cfg.node_id] = (not outcome.ok, outcome.text)
                if not outcome.ok:
                    self._references[cfg.node_id] = AxisReference(
                        False, f"homing failed: {outcome.text}; home it again (~/home)"
                    )
            if not outcome.ok:
                logger.error("drive %d (%s): %s", cfg.node_id, cfg.joint, outcome.text)
        with self._lock:
            faulted = bool(self._fault_reason)
        if not faulted and selected:
            try:
                self._prepare_ipm()  # back to what motion needs
            except Epos2Error as exc:
                self._fault(exc)
        report = HomingReport(
            tuple(outcomes[i] for i in sorted(outcomes)),
            tuple(skipped),
            time.monotonic() - started_at,
        )
        (logger.info if report.ok else logger.error)(
            "homing: %s" if report.outcomes else "%s", report.summary()
        )
        return report

    def _homed(
        self, cfg: AxisConfig, axis: Epos2Axis, homing: JointHoming, elapsed: float
    ) -> HomingOutcome:
        """The outcome of an axis whose homing was attained; it is referenced from now."""
        position: Optional[float] = None
        try:
            position = cfg.scaling.counts_to_position(axis.read(POSITION_ACTUAL_VALUE))
        except Epos2Error:
            pass
        unit = cfg.scaling.joint_unit
        where = f"at {position:.6g} {unit}" if position is not None else "position unread"
        text = f"homed with {homing.info} in {elapsed:.2f} s, {where}"
        with self._lock:
            self._references[cfg.node_id] = AxisReference(
                True,
                f"homed with {homing.info} (home position {homing.home_position:g} {unit})",
                since=time.monotonic(),
            )
        logger.debug("drive %d (%s): %s", cfg.node_id, cfg.joint, text)
        return HomingOutcome(cfg.joint, cfg.node_id, True, text, elapsed, position)

    # ------------------------------------------------------------------ diagnostics
    def reports(self) -> List[DriveReport]:
        """One :class:`DriveReport` per drive (no bus traffic: from the latest TPDOs and EMCYs)."""
        out = []
        for i, cfg in enumerate(self.config.axes):
            axis = self._axes[i] if i < len(self._axes) else None
            status = axis.status if axis is not None else None
            with self._lock:
                history = tuple(self._history[cfg.node_id])
                lost = cfg.node_id in self._lost
                commissioning = self._commissioning[i]
                problems = tuple(self._problems.get(cfg.node_id, ()))
                reference = self._references.get(cfg.node_id, _NOT_READ)
                homing_failed, homing = self._homing_results.get(cfg.node_id, (False, ""))
            counts = status.position if status is not None else self._initial_counts[i]
            buffer_status = status.buffer_status if status is not None else None
            out.append(
                DriveReport(
                    joint=cfg.joint,
                    node_id=cfg.node_id,
                    state=status.state if status is not None else None,
                    statusword=status.statusword if status is not None else None,
                    buffer_status=buffer_status,
                    fill=_fill_text(buffer_status, self.config.ipm),
                    position=(
                        cfg.scaling.counts_to_position(counts) if counts is not None else None
                    ),
                    heartbeat_age=axis.heartbeat_age() if axis is not None else None,
                    lost=lost,
                    last_emcy=history[-1] if history else None,
                    emcy_history=history,
                    commissioning=commissioning,
                    problems=problems,
                    referenced=reference.referenced,
                    reference=reference.how,
                    homing=homing,
                    homing_failed=homing_failed,
                )
            )
        return out

    def stop_and_disable(self, reason: str, timeout: float = 2.0) -> MotionStatus:
        """Controlled stop: halt, wait (bounded) for standstill, then every power stage off.

        Stops the stream, halts every reachable drive (0x010F), waits at most ``timeout`` s for
        standstill, writes 0x0006 (*Shutdown*) to every drive and publishes the final status
        (:mod:`.controlled_stop`). Used on shutdown and cleanup; the drives stay configured.

        Args:
            reason: why, e.g. ``node shutting down (SIGINT)``; starts the status reason.
            timeout: longest wait for standstill after the halt, s.

        Returns:
            The final status: HALTED for a running motion, FAULT kept, else IDLE.
        """
        previous, streamer = self.motion_status, self._streamer
        self._watch_enabled_since = None  # the power stages go off on purpose
        self._stop_stream()
        halted_at = time.monotonic()
        failed = self._halt_all() if self._axes else []
        reachable = [
            a for c, a in zip(self.config.axes, self._axes) if c.node_id not in self._lost
        ]
        moving = wait_for_standstill(reachable, halted_at, timeout)
        still: List[int] = []
        if moving:  # never power off a moving axis: its own quick stop ramp stops it first
            movers = [a for a in reachable if a.node_id in moving]
            stopped_at = time.monotonic()
            failed += quick_stop(movers)
            still = wait_until_unpowered(movers, stopped_at, timeout)
        failed += power_off([a for a in self._axes if a.node_id not in still])
        status = final_stop_status(
            previous,
            reason,
            still_moving=[f"drive {n} ({self._joint_of(n)})" for n in still],
            quick_stopped=[f"drive {n} ({self._joint_of(n)})" for n in moving],
            failed=failed,
            timeout=timeout,
            points_sent=streamer.points_sent if streamer is not None else None,
        )
        self._set_status(status)
        return status

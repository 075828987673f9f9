"""Master side: configuring and commanding EPOS2 drives with the canopen package.

:class:`Epos2Axis` wraps one ``canopen.RemoteNode`` (with the dictionary of
:mod:`.protocol.od`, which holds only what a real EPOS2 has) and offers NMT, serialised SDO
access with specific errors (a write of an object or sub-index the drive does not have is
refused before it is sent: :class:`~.errors.ObjectNotOnDrive`), PDO configuration by the
bit-31 procedure (the unused PDOs switched off), the consumer heartbeat that watches the
master, the commissioning read-back (:meth:`Epos2Axis.read_commissioning`), the CiA 402 walk
to Operation enabled, the IPM set-up before a motion (:meth:`Epos2Axis.prepare_ipm`, the one
owner of that sequence, which reads 0x6061 back before the enable), homing
(:meth:`Epos2Axis.home`, or its steps :meth:`~Epos2Axis.prepare_homing`,
:meth:`~Epos2Axis.start_homing`, :meth:`~Epos2Axis.homing_status`,
:meth:`~Epos2Axis.halt_homing`, for several axes at once), PVT records by RPDO, and the
decoded status TPDO (:class:`DriveStatus`).

:class:`BusProducers` is what the master produces on the bus for the drives: the SYNC that
triggers the status TPDOs, and the master's heartbeat the drives' consumer heartbeat 0x1016
watches (a host that dies stops the drives).

:class:`IpmStreamer` streams an :class:`~.trajectory_check.EncodedTrajectory` to several
axes in lockstep with :class:`~.flow.FlowController`. :meth:`IpmStreamer.run` is the one
streaming loop (the driver's, the tests' and the benchmarks'): it owns the deadline
(:data:`END_MARGIN` past the motion) and the keep-up check
(:meth:`IpmStreamer.check_keeping_up`, :data:`MIN_QUEUED_RECORDS`), and calls the caller's
health check on every cycle. :data:`STREAM_IPM_PARAMETERS` holds the FIFO warning levels
the driver streams with.

Threading rules (notes §5.1): TPDO, EMCY and heartbeat callbacks run on the
network's receive thread; they only store data under a short lock and never
issue an SDO. SDO transfers of one axis are serialised by a lock, so several
threads may use an axis.
"""

from __future__ import annotations

import logging
import math
import struct
import threading
import time
from dataclasses import dataclass
from typing import Callable, List, Optional, Sequence, Tuple, Union

import can
import canopen
import numpy as np
from canopen import objectdictionary as cod
from canopen.objectdictionary import ODVariable
from canopen.sdo import SdoAbortedError, SdoCommunicationError

from .errors import (
    DriveFault,
    DriveTimeout,
    FlowControlError,
    HomingError,
    HomingTimeout,
    ModeError,
    ObjectNotOnDrive,
    SdoError,
    StateTransitionError,
)
from .flow import FillReport, FlowController
from .protocol.cia402 import (
    Controlword,
    State402,
    decode_statusword,
    fault_reset_sequence,
    next_controlword,
)
from .protocol.commands import HEARTBEAT_BASE, SYNC_COB_ID, NmtCommand, NmtState, SdoWrite
from .protocol.commissioning import CommissioningOverride, DriveCommissioning
from .protocol.emcy_codes import BufferStatusBit, EmcyCode, describe_emcy
from .protocol.epos2_facts import check_write
from .protocol.hermite import cubic_position, cubic_velocity, power_coefficients, segment_index
from .protocol.homing import (
    HOMING_ATTAINED,
    HOMING_HALT,
    HOMING_START,
    HOMING_STOP,
    MODE_HOMING,
    HomingSetup,
    HomingStatus,
    controlword_writes,
    decode_homing_status,
    homing_mode_writes,
    homing_writes,
    is_referenced,
)
from .protocol.ipm import (
    MIN_POINTS_BEFORE_START,
    MODE_INTERPOLATED_POSITION,
    IpmParameters,
    buffer_clear_writes,
    controlword_write,
    mode_writes,
    parameter_writes,
)
from .protocol.od import (
    CONSUMER_HEARTBEAT_ENTRIES,
    CONSUMER_HEARTBEAT_TIME,
    INTERPOLATION_BUFFER_STATUS,
    IP_BUFFER_POSITION,
    MODES_OF_OPERATION_DISPLAY,
    PRODUCER_HEARTBEAT_TIME,
    PROFILE_DECELERATION,
    STATUSWORD,
    ObjectAddress,
    build_epos2_od,
)
from .protocol.pdo_layout import (
    DRIVER_PDO_LAYOUT,
    RPDO_CONTROLWORD,
    RPDO_PVT,
    RPDO_SYNC_CONTROLWORD,
    TPDO_STATUS,
    UNUSED_PDOS,
    PdoMapping,
    pdo_configuration_writes,
    pdo_disable_writes,
)
from .protocol.pvt import RECORD_SIZE
from .trajectory_check import EncodedTrajectory, RecordColumn

__all__ = [
    "STREAM_IPM_PARAMETERS",
    "END_MARGIN",
    "MIN_QUEUED_RECORDS",
    "PROGRESS_PERIOD",
    "MIN_AHEAD_RECORDS",
    "SPLICE_ABORT_MARGIN",
    "DriveStatus",
    "BusProducers",
    "consumer_heartbeat_entry",
    "Epos2Axis",
    "homing_failure",
    "HOMING_START_GRACE",
    "SplicePoint",
    "IpmStreamer",
]

#: IPM parameters the driver streams with: a wide FIFO warning band (0x20C4:02 underflow 16,
#: 0x20C4:03 overflow 60) so that a refill starts well before the FIFO runs low. The drive's
#: own levels are :data:`.protocol.ipm.DRIVE_UNDERFLOW_WARNING` and
#: :data:`.protocol.ipm.DRIVE_OVERFLOW_WARNING`.
STREAM_IPM_PARAMETERS = IpmParameters(underflow_warning=16, overflow_warning=60)
#: Seconds past the trajectory's duration before :meth:`IpmStreamer.run` gives up.
END_MARGIN = 2.0
#: Records the drives must still hold (estimated from the clock) while records remain unsent;
#: the EPOS2 needs at least two queued while interpolating.
MIN_QUEUED_RECORDS = 4
#: How far (ms) before the clock's estimate :meth:`IpmStreamer.drive_time` looks for the
#: drives on their trajectory.
DRIVE_TIME_WINDOW = 500.0
#: Seconds between progress reports of :meth:`IpmStreamer.run`.
PROGRESS_PERIOD = 0.1
#: Records an :class:`IpmStreamer` with a horizon keeps queued whatever the horizon (more than
#: :data:`MIN_QUEUED_RECORDS`, so that long segments do not trip the keep-up check).
MIN_AHEAD_RECORDS = 6
#: A splice reservation lapses when the drives are this close (s) to the reserved record (or
#: hold no more than :data:`MIN_QUEUED_RECORDS` + 1 records up to it).
SPLICE_ABORT_MARGIN = 0.1

logger = logging.getLogger(__name__)

#: Longest wait (s) for the modes of operation display 0x6061 to show the mode written to
#: 0x6060 (CiA 402 leaves the switch time to the device), and how often it is read meanwhile.
MODE_SWITCH_TIMEOUT = 0.5
MODE_POLL_PERIOD = 0.01

_STATUS_TPDO = struct.Struct("<HHi")
#: RPDO3: controlword (16 bit), profile deceleration 0x6084 (32 bit).
_SYNC_CONTROL = struct.Struct("<HI")
#: NMT state byte of the master's heartbeat (operational).
_MASTER_HEARTBEAT_STATE = bytes((int(NmtState.OPERATIONAL),))


def consumer_heartbeat_entry(node_id: int, timeout_ms: int) -> int:
    """The 0x1016 entry that watches ``node_id``'s heartbeat: ``node_id << 16 | timeout_ms``.

    >>> hex(consumer_heartbeat_entry(127, 350))
    '0x7f015e'

    Raises:
        ValueError: a node id outside 1..127 or a time outside 0..65535 ms.
    """
    if not 1 <= node_id <= 127 or not 0 <= timeout_ms <= 0xFFFF:
        raise ValueError(f"bad consumer heartbeat node {node_id} / time {timeout_ms} ms")
    return node_id << 16 | timeout_ms


def _next_tick(previous: float, period: float, now: float) -> float:
    """The next time on the grid of ``period`` after ``previous``; a new grid when late."""
    nxt = previous + period
    return nxt if nxt > now else now + period


class BusProducers:
    """What the master produces for the drives: SYNC and its own heartbeat, from this process.

    * SYNC (COB-ID 0x080, no data) every ``sync_period``: the drives' status TPDO is
      synchronous (:data:`~.protocol.pdo_layout.TPDO_STATUS`), so every drive reports once
      per SYNC, moving or not.
    * The master's heartbeat (0x700 + ``master_node_id``, state operational) every
      ``heartbeat_period``: each drive's consumer heartbeat 0x1016 watches it, so the drives
      stop (fault reaction) when the host dies or hangs.

    Both come from one thread of the driver's process, kept alive by the control loop: the
    driver's monitor loop calls :meth:`kick` every cycle, and when no kick came for
    ``stall_timeout`` the thread sends neither SYNC nor heartbeat until kicks resume. A hung
    control loop, or a hung or dead process, therefore stops them, and the drives' consumer
    heartbeat stops the axes. (The kernel's broadcast manager, which python-can's
    ``send_periodic`` uses on SocketCAN, kept both going for a process that no longer ran.)
    A frame that finds the transmit queue full is dropped, as a periodic frame is, and
    counted in :attr:`dropped`.

    Args:
        network: a connected ``canopen.Network``.
        master_node_id: the master's node id (heartbeat COB-ID 0x700 + id).
        sync_period: SYNC period, s.
        heartbeat_period: heartbeat period, s; 0 = no heartbeat.
        stall_timeout: s without a :meth:`kick` after which both stop; 0 = no watch (for
            tools and tests without a control loop).
    """

    def __init__(
        self,
        network: canopen.Network,
        master_node_id: int,
        sync_period: float,
        heartbeat_period: float,
        stall_timeout: float = 0.0,
    ) -> None:
        if not 1 <= master_node_id <= 127:
            raise ValueError(f"master node id must be 1..127, got {master_node_id}")
        if not sync_period > 0 or heartbeat_period < 0 or stall_timeout < 0:
            raise ValueError("sync_period must be > 0, heartbeat_period and stall_timeout >= 0")
        self.network = network
        self.master_node_id = master_node_id
        self.sync_period = sync_period
        self.heartbeat_period = heartbeat_period
        self.stall_timeout = stall_timeout
        #: periodic frames dropped on a full transmit queue
        self.dropped = 0
        #: True while the control loop is late by more than ``stall_timeout`` (nothing sent)
        self.stalled = False
        self._heartbeat_on = heartbeat_period > 0
        self._lock = threading.Lock()  # serialises the sends and :meth:`send_then_sync`
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self._last_kick: Optional[float] = None  # the watch is armed by the first kick
        self._next_sync = 0.0

    @property
    def heartbeat_cob_id(self) -> int:
        """COB-ID of the master's heartbeat."""
        return HEARTBEAT_BASE + self.master_node_id

    def start(self) -> None:
        """Start both producers (idempotent); the stall watch waits for the first :meth:`kick`."""
        self._last_kick = None
        if self._thread is not None and self._thread.is_alive():
            return
        self._stop.clear()
        self._heartbeat_on = self.heartbeat_period > 0
        self._thread = threading.Thread(target=self._run, name="epos2-sync", daemon=True)
        self._thread.start()

    def kick(self) -> None:
        """The control loop is alive: call it every cycle; the first call arms the watch."""
        self._last_kick = time.monotonic()

    def disarm(self) -> None:
        """Stop watching the control loop (before it stops on purpose, e.g. on release)."""
        self._last_kick = None

    def stop_heartbeat(self) -> None:
        """Stop the heartbeat only (the drives' consumer heartbeat then expires)."""
        self._heartbeat_on = False

    def stop(self) -> None:
        """Stop both producers."""
        self._stop.set()
        thread, self._thread = self._thread, None
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=1.0)

    @property
    def running(self) -> bool:
        """True while SYNC is produced."""
        return self._thread is not None and not self._stop.is_set()

    def send_then_sync(self, send: Callable[[], None]) -> float:
        """Call ``send`` (frames for synchronous RPDOs), then send one SYNC at once.

        No periodic SYNC falls between the frames ``send`` puts on the bus (some drives would
        act on it while others wait for the next one); the periodic SYNC resumes one period
        after this one.

        Returns:
            ``time.monotonic()`` just before the SYNC was sent.
        """
        with self._lock:
            send()
            at = time.monotonic()
            self.network.sync.transmit()
            self._next_sync = at + self.sync_period
        return at

    def _send_periodic_frame(self, can_id: int, data: bytes) -> None:
        bus = self.network.bus
        if bus is None:
            return
        msg = can.Message(arbitration_id=can_id, data=data, is_extended_id=False)
        dropping = getattr(bus, "send_dropping", None)  # a simulated interface counts it
        try:
            if dropping is not None:
                dropping(msg)
            else:
                bus.send(msg)
        except can.CanError:
            self.dropped += 1

    def _run(self) -> None:
        now = time.monotonic()
        self._next_sync, next_heartbeat = now, now
        while not self._stop.is_set():
            now = time.monotonic()
            last = self._last_kick
            stalled = (
                self.stall_timeout > 0 and last is not None and now - last > self.stall_timeout
            )
            if stalled != self.stalled:
                self.stalled = stalled
                if stalled:
                    logger.error(
                        "control loop stalled for %.2f s: SYNC and heartbeat stopped, the "
                        "drives' heartbeat watch stops them",
                        now - (last or now),
                    )
                else:
                    logger.warning("control loop running again: SYNC and heartbeat resumed")
            if not stalled:
                with self._lock:
                    if now >= self._next_sync:
                        self._send_periodic_frame(SYNC_COB_ID, b"")
                        self._next_sync = _next_tick(self._next_sync, self.sync_period, now)
                if self._heartbeat_on and now >= next_heartbeat:
                    self._send_periodic_frame(self.heartbeat_cob_id, _MASTER_HEARTBEAT_STATE)
                    next_heartbeat = _next_tick(next_heartbeat, self.heartbeat_period, now)
            due = self._next_sync
            if self._heartbeat_on:
                due = min(due, next_heartbeat)
            self._stop.wait(min(max(due - time.monotonic(), 0.0), self.sync_period))


@dataclass(frozen=True)
class DriveStatus:
    """Content of the status TPDO (TPDO1 of the driver layout).

    Attributes:
        statusword: 0x6041.
        buffer_status: 0x20C4:01.
        position: 0x6064, qc.
        time: receive time (``time.monotonic()``).
    """

    statusword: int
    buffer_status: int
    position: int
    time: float

    @property
    def state(self) -> State402:
        """Decoded CiA 402 state."""
        return decode_statusword(self.statusword)

    @property
    def ip_active(self) -> bool:
        """True while the drive is interpolating."""
        return bool(self.buffer_status & BufferStatusBit.IP_MODE_ACTIVE)


class Epos2Axis:
    """One EPOS2 drive on a canopen network, seen from the master.

    Args:
        network: a connected ``canopen.Network``.
        node_id: CANopen node id of the drive.
        sdo_timeout: SDO response timeout in seconds.
        sdo_retries: SDO request attempts (canopen ``MAX_RETRIES``).
    """

    def __init__(
        self,
        network: canopen.Network,
        node_id: int,
        *,
        sdo_timeout: float = 0.3,
        sdo_retries: int = 1,
    ):
        self.network = network
        self.node_id = node_id
        self.node = canopen.RemoteNode(node_id, build_epos2_od(node_id))
        self.node.sdo.RESPONSE_TIMEOUT = sdo_timeout
        self.node.sdo.MAX_RETRIES = sdo_retries
        network.add_node(self.node)
        self._sdo_lock = threading.Lock()
        self._data_lock = threading.Lock()
        self._emcy: List[DriveFault] = []
        self._status: Optional[DriveStatus] = None
        self._status_callbacks: List[Callable[["Epos2Axis", DriveStatus], None]] = []
        self._fault_listeners: List[Callable[[], None]] = []
        self._last_heartbeat: Optional[float] = None
        self._heartbeat_state: Optional[int] = None
        #: the drive's own profile deceleration 0x6084 (rpm/s), read by :meth:`prepare_ipm`:
        #: what RPDO3 carries but for a coordinated halt, and what restores it after one
        self.profile_deceleration: Optional[int] = None
        #: the controlword and deceleration last sent by RPDO3 (:meth:`send_sync_control`)
        self.sync_control: Optional[Tuple[int, int]] = None
        self.node.emcy.add_callback(self._on_emcy)
        self.node.nmt.add_heartbeat_callback(self._on_heartbeat)
        self._status_cob = TPDO_STATUS.cob_id(node_id)
        network.subscribe(self._status_cob, self._on_status)

    def close(self) -> None:
        """Detach from the network."""
        try:
            self.network.unsubscribe(self._status_cob, self._on_status)
        except (KeyError, ValueError):
            pass
        if self.node_id in self.network.nodes:
            del self.network[self.node_id]

    # --------------------------------------------------------------- callbacks
    def _on_emcy(self, entry) -> None:
        if entry.code == EmcyCode.NO_ERROR:
            return
        fault = DriveFault(
            self.node_id,
            entry.code,
            entry.register,
            describe_emcy(entry.code),
            received_at=time.monotonic(),
        )
        with self._data_lock:
            self._emcy.append(fault)
            listeners = list(self._fault_listeners)
        for listener in listeners:
            listener()

    def _on_heartbeat(self, state: int) -> None:
        with self._data_lock:
            self._last_heartbeat = time.monotonic()
            self._heartbeat_state = state

    def _on_status(self, can_id: int, data: bytearray, timestamp: float) -> None:
        if len(data) < _STATUS_TPDO.size:
            return
        sw, buf, pos = _STATUS_TPDO.unpack_from(bytes(data))
        now = time.monotonic()
        # Date the report by the frame's receive time, not by when this thread got to it: a
        # backlog in the receive thread must not make a report look fresher than it is.
        age = time.time() - timestamp if timestamp else 0.0
        status = DriveStatus(sw, buf, pos, now - age if 0.0 < age < 5.0 else now)
        with self._data_lock:
            self._status = status
            callbacks = list(self._status_callbacks)
        for cb in callbacks:
            cb(self, status)

    def add_status_callback(self, callback: Callable[["Epos2Axis", DriveStatus], None]) -> None:
        """Call ``callback(axis, status)`` on every status TPDO (receive thread: do not block)."""
        with self._data_lock:
            self._status_callbacks.append(callback)

    def add_fault_listener(self, listener: Callable[[], None]) -> None:
        """Call ``listener()`` on every EMCY, on the receive thread (it must only signal)."""
        with self._data_lock:
            self._fault_listeners.append(listener)

    def remove_fault_listener(self, listener: Callable[[], None]) -> None:
        """Undo :meth:`add_fault_listener` (no error if absent)."""
        with self._data_lock:
            if listener in self._fault_listeners:
                self._fault_listeners.remove(listener)

    def remove_status_callback(self, callback) -> None:
        """Undo :meth:`add_status_callback`."""
        with self._data_lock:
            if callback in self._status_callbacks:
                self._status_callbacks.remove(callback)

    @property
    def status(self) -> Optional[DriveStatus]:
        """The latest status TPDO, or ``None``."""
        with self._data_lock:
            return self._status

    def faults(self) -> List[DriveFault]:
        """EMCY faults received since the last :meth:`clear_faults`."""
        with self._data_lock:
            return list(self._emcy)

    def clear_faults(self) -> None:
        """Forget the received EMCY faults."""
        with self._data_lock:
            self._emcy.clear()

    def raise_if_faulted(self) -> None:
        """Raise the first received :class:`~.errors.DriveFault`, if any."""
        with self._data_lock:
            if self._emcy:
                raise self._emcy[0]

    # -------------------------------------------------------------------- SDO
    def read(self, index: Union[int, ObjectAddress], subindex: int = 0) -> int:
        """SDO upload of an integer object (decoded with the dictionary's type).

        Args:
            index: object index, or an :class:`~.protocol.od.ObjectAddress` (then
                ``subindex`` is the address's).
            subindex: object sub-index (ignored for a variable without sub-indices).

        Raises:
            SdoError: the transfer was aborted or failed.
        """
        if isinstance(index, ObjectAddress):
            address = index
            index, subindex = address.index, address.subindex
        with self._sdo_lock:
            try:
                entry = self.node.sdo[index]
                if not isinstance(self.node.object_dictionary[index], ODVariable):
                    entry = entry[subindex]
                return entry.raw
            except SdoAbortedError as exc:
                raise SdoError(self.node_id, index, subindex, exc.code, str(exc)) from exc
            except SdoCommunicationError as exc:
                raise SdoError(self.node_id, index, subindex, None, str(exc)) from exc

    def write(self, write: SdoWrite) -> None:
        """SDO download of one :class:`~.protocol.commands.SdoWrite`.

        The write is checked against the EPOS2's dictionary first
        (:func:`~.protocol.epos2_facts.check_write`): nothing the drive does not have, or
        has read-only, or with another length, is ever sent.

        Raises:
            ObjectNotOnDrive: the drive has no such writable object (nothing was sent).
            SdoError: the transfer was aborted or failed.
        """
        why = check_write(write.index, write.subindex, write.data_type)
        if why is not None:
            raise ObjectNotOnDrive(self.node_id, write.index, write.subindex, why)
        with self._sdo_lock:
            try:
                self.node.sdo.download(write.index, write.subindex, write.data)
            except SdoAbortedError as exc:
                raise SdoError(
                    self.node_id,
                    write.index,
                    write.subindex,
                    exc.code,
                    f"{exc}; writing {write}",
                ) from exc
            except SdoCommunicationError as exc:
                raise SdoError(
                    self.node_id, write.index, write.subindex, None, f"{exc}; writing {write}"
                ) from exc

    def run(self, writes: Sequence[SdoWrite]) -> None:
        """Execute SDO writes in order; stops at the first failure."""
        for w in writes:
            self.write(w)

    # -------------------------------------------------------------------- NMT
    def nmt(self, command: NmtCommand) -> None:
        """Send an NMT command to this node."""
        self.node.nmt.send_command(int(command))

    def wait_for_heartbeat(self, timeout: float) -> NmtState:
        """Wait for the next heartbeat; returns the NMT state it reports.

        A boot-up frame (same COB-ID, state 0) counts and returns ``NmtState.BOOTUP``.

        Raises:
            DriveTimeout: none arrives within ``timeout``.
        """
        start = time.monotonic()
        try:
            self.node.nmt.wait_for_heartbeat(timeout)
        except canopen.nmt.NmtError:
            raise DriveTimeout(self.node_id, "heartbeat", timeout) from None
        with self._data_lock:
            state = self._heartbeat_state
        if state is None:  # pragma: no cover - callback not yet run
            raise DriveTimeout(self.node_id, "heartbeat", time.monotonic() - start)
        return NmtState(state)

    def heartbeat_age(self) -> Optional[float]:
        """Seconds since the last heartbeat, or ``None`` if none was seen."""
        with self._data_lock:
            return (
                None if self._last_heartbeat is None else time.monotonic() - self._last_heartbeat
            )

    def set_heartbeat(self, period_ms: int) -> None:
        """Write the producer heartbeat time 0x1017."""
        address = PRODUCER_HEARTBEAT_TIME
        self.write(
            SdoWrite(address.index, address.subindex, period_ms, cod.UNSIGNED16, "heartbeat")
        )

    def set_consumer_heartbeat(self, master_node_id: int, timeout_ms: int) -> None:
        """Make the drive watch the master's heartbeat (0x1016:01; 0x1016:02 cleared).

        With ``timeout_ms`` 0 the watch is switched off. A drive whose consumer heartbeat
        expires signals it (EMCY 0x8130) and runs its fault reaction.

        Raises:
            SdoError: the drive refused it.
        """
        address = CONSUMER_HEARTBEAT_TIME
        value = consumer_heartbeat_entry(master_node_id, timeout_ms) if timeout_ms else 0
        # the other entry first: two entries for one node id abort with 0x06040043
        for sub in range(2, CONSUMER_HEARTBEAT_ENTRIES + 1):
            self.write(SdoWrite(address.index, sub, 0, cod.UNSIGNED32, "consumer heartbeat off"))
        self.write(
            SdoWrite(
                address.index,
                address.subindex,
                value,
                cod.UNSIGNED32,
                f"consumer heartbeat: node {master_node_id}, {timeout_ms} ms",
            )
        )

    def read_commissioning(self) -> DriveCommissioning:
        """Read the drive's commissioning (:mod:`.protocol.commissioning`) by SDO.

        Raises:
            SdoError: a read failed.
        """
        return DriveCommissioning.read(self.read)

    def apply_override(self, override: CommissioningOverride) -> None:
        """Write one explicit commissioning override (``commissioning_overrides``).

        Raises:
            SdoError: the drive refused it.
        """
        a = override.address
        self.write(SdoWrite(a.index, a.subindex, override.value, override.data_type, "override"))

    # ------------------------------------------------------------------- PDOs
    def configure_pdos(self, layout: Sequence[PdoMapping] = DRIVER_PDO_LAYOUT) -> None:
        """Configure ``layout`` with the bit-31 procedure (enters pre-operational first).

        Every PDO of the drive that ``layout`` does not use is switched off (COB-ID bit 31).
        The node stays pre-operational; call ``nmt(NmtCommand.START)`` after.
        """
        self.nmt(NmtCommand.ENTER_PRE_OPERATIONAL)
        for mapping in layout:
            self.run(pdo_configuration_writes(mapping, self.node_id))
        used = {(m.kind, m.number) for m in layout}
        for kind, number in UNUSED_PDOS:
            if (kind, number) not in used:
                self.run(pdo_disable_writes(kind, number, self.node_id))

    def send_record(self, record: bytes) -> None:
        """Send one PVT record by RPDO1 (needs NMT operational)."""
        if len(record) != RECORD_SIZE:
            raise ValueError(f"a PVT record is {RECORD_SIZE} bytes, got {len(record)}")
        self.network.send_message(RPDO_PVT.cob_id(self.node_id), record)

    def send_controlword_pdo(self, value: int) -> None:
        """Write the controlword by RPDO2 (needs NMT operational): applied on receipt."""
        self.network.send_message(RPDO_CONTROLWORD.cob_id(self.node_id), struct.pack("<H", value))

    def send_sync_control(self, controlword: int, deceleration: Optional[int] = None) -> None:
        """Write the controlword and 0x6084 by RPDO3 (NMT operational): applied on the next SYNC.

        Args:
            controlword: the controlword.
            deceleration: the profile deceleration 0x6084, rpm/s; ``None``: the drive's own
                (:attr:`profile_deceleration`, read by SDO now if not known yet).
        """
        if deceleration is None:
            if self.profile_deceleration is None:
                self.profile_deceleration = self.read(PROFILE_DECELERATION)
            deceleration = self.profile_deceleration
        if not 1 <= deceleration <= 0xFFFFFFFF:
            raise ValueError(f"node {self.node_id}: deceleration {deceleration} rpm/s")
        self.network.send_message(
            RPDO_SYNC_CONTROLWORD.cob_id(self.node_id),
            _SYNC_CONTROL.pack(controlword, deceleration),
        )
        self.sync_control = (controlword, deceleration)

    # ---------------------------------------------------------- device control
    def statusword(self) -> int:
        """Read 0x6041 by SDO."""
        return self.read(STATUSWORD.index)

    def state(self) -> State402:
        """Read and decode the CiA 402 state."""
        return decode_statusword(self.statusword())

    def enable(self, timeout: float = 1.0, poll: float = 0.002) -> None:
        """Bring the drive to Operation enabled from any state (incl. a fault reset).

        Args:
            timeout: time allowed for the walk, s.
            poll: statusword polling period while waiting for a transition, s.

        Raises:
            StateTransitionError: Operation enabled is not reached within ``timeout``.
            SdoError: an SDO failure.
        """
        deadline = time.monotonic() + timeout
        state = self.state()
        while state is not State402.OPERATION_ENABLED:
            if state is State402.FAULT:
                self.run([controlword_write(cw, "fault reset") for cw in fault_reset_sequence()])
            else:
                cw = next_controlword(state)
                if cw is not None:
                    self.write(controlword_write(cw, f"enable from {state}"))
            new_state = self.state()
            while new_state is state and state is not State402.OPERATION_ENABLED:
                if time.monotonic() > deadline:
                    raise StateTransitionError(
                        self.node_id, str(State402.OPERATION_ENABLED), str(state), "timeout"
                    )
                time.sleep(poll)
                new_state = self.state()
            if time.monotonic() > deadline and new_state is not State402.OPERATION_ENABLED:
                raise StateTransitionError(
                    self.node_id, str(State402.OPERATION_ENABLED), str(new_state), "timeout"
                )
            state = new_state

    def prepare_ipm(
        self, params: IpmParameters = STREAM_IPM_PARAMETERS, timeout: float = 1.0
    ) -> None:
        """Bring the drive to IPM, ready for a new motion: the one owner of this sequence.

        Steps 1-4 of the IPM sequence (mode 7, which also clears the FIFO; ``params``;
        the walk to Operation enabled; buffer clear), then controlword 0x000F and NMT start.
        Before the enable, 0x6061 is read back and must show 7: in any other mode the start
        bit 4 means something else (in profile position mode, the power-on mode, it moves
        the axis to 0x607A).
        Bit 4 of the controlword starts interpolation on its rising edge: after a previous
        motion it is still set, and after a halt bit 8 is, so 0x000F clears both before the
        next start. NMT start makes sure the PDOs flow (a rebooted drive is pre-operational).
        After this the master sends at least two records, then 0x001F.

        Args:
            params: the FIFO warning levels to write.
            timeout: time allowed for the walk to Operation enabled, s.

        Raises:
            ModeError: 0x6061 does not read back 7 (nothing was enabled).
            StateTransitionError: Operation enabled is not reached within ``timeout``.
            SdoError: an SDO failure.
        """
        self.run(mode_writes())
        self.check_mode(MODE_INTERPOLATED_POSITION)
        self.profile_deceleration = self.read(PROFILE_DECELERATION)
        self.run(parameter_writes(params))
        self.enable(timeout)
        self.run(buffer_clear_writes())
        self.write(
            controlword_write(
                Controlword.ENABLE_OPERATION, "clear enable-ip-mode bit before a new motion"
            )
        )
        self.nmt(NmtCommand.START)

    # ------------------------------------------------------------------ homing
    #: Longest wait (s) for statusword bit 12 to clear after controlword 0x000F in homing mode.
    HOMING_READY_TIMEOUT = 0.5

    def prepare_homing(
        self, setup: HomingSetup, enable_timeout: float = 1.0, joint: str = ""
    ) -> None:
        """Homing mode and its set-up, ready for the start edge.

        ``0x6060 = 6`` with 0x6061 read back (nothing else is written in another mode), the
        set-up (:func:`~.protocol.homing.homing_writes`), the walk to Operation enabled,
        controlword 0x000F (bit 4 low), and a wait until statusword bit 12 (homing attained,
        perhaps from an earlier homing) is clear, so that the start is seen (maxon's command
        library waits the same way).

        Args:
            setup: what to write.
            enable_timeout: time allowed for the walk to Operation enabled, s.
            joint: the joint, for the error messages.

        Raises:
            ModeError: 0x6061 does not read back 6.
            HomingError: bit 12 did not clear.
            StateTransitionError, SdoError: the drive refused the set-up.
        """
        self.run(homing_mode_writes())
        self.check_mode(MODE_HOMING)
        self.run(homing_writes(setup))
        self.enable(enable_timeout)
        self.run(controlword_writes(HOMING_STOP))
        deadline = time.monotonic() + self.HOMING_READY_TIMEOUT
        while True:
            statusword = self.statusword()
            if not statusword & HOMING_ATTAINED:
                return
            if time.monotonic() > deadline:
                raise HomingError(
                    self.node_id,
                    joint or f"node {self.node_id}",
                    f"statusword 0x{statusword:04X} still shows bit 12 (homing attained) "
                    f"{self.HOMING_READY_TIMEOUT} s after controlword 0x000F: a new homing "
                    "could not be told from the last one",
                )
            time.sleep(0.005)

    def start_homing(self) -> None:
        """Controlword 0x001F: the rising edge of bit 4 starts the homing."""
        self.run(controlword_writes(HOMING_START))

    def homing_status(self) -> Tuple[HomingStatus, int]:
        """The homing state and the statusword it was read from (by SDO)."""
        statusword = self.statusword()
        return decode_homing_status(statusword), statusword

    def halt_homing(self) -> None:
        """Controlword 0x011F (halt): stop a homing in progress."""
        self.run(controlword_writes(HOMING_HALT))

    def home(
        self,
        setup: HomingSetup,
        timeout: float,
        *,
        joint: str = "",
        poll: float = 0.01,
        enable_timeout: float = 1.0,
        ipm: Optional[IpmParameters] = STREAM_IPM_PARAMETERS,
        stop: Optional[threading.Event] = None,
    ) -> float:
        """Home this drive and bring it back to IPM: the whole sequence for one axis.

        :meth:`prepare_homing`, :meth:`start_homing`, then the statusword every ``poll`` s
        until bit 12 (attained; bit 15, position referenced, must then be set too) or bit
        13 (homing error), or ``timeout`` (the drive is halted), or ``stop`` is set (halted);
        then, whatever the outcome, :meth:`prepare_ipm` with ``ipm`` (``None``: stay in
        homing mode).

        Args:
            setup: the homing set-up.
            timeout: longest homing, s.
            joint: the joint, for the error messages.
            poll: statusword polling period, s.
            enable_timeout: time allowed for the walk to Operation enabled, s.
            ipm: the IPM parameters to return with, or ``None``.
            stop: set from another thread to give up (halts the drive).

        Returns:
            How long the homing took, s (start edge to attained).

        Raises:
            HomingError: bit 13 (the reference was not found), attained without bit 15, or
                interrupted (``stop``, or a halt from elsewhere).
            HomingTimeout: not attained within ``timeout``.
            ModeError, StateTransitionError, SdoError: the drive refused a step.
        """
        who = joint or f"node {self.node_id}"
        self.prepare_homing(setup, enable_timeout, joint=who)
        self.start_homing()
        started = time.monotonic()
        running = False
        try:
            while True:
                status, statusword = self.homing_status()
                elapsed = time.monotonic() - started
                running |= status is HomingStatus.IN_PROGRESS or elapsed > HOMING_START_GRACE
                why = homing_failure(status, statusword, setup, running)
                if why:
                    raise HomingError(self.node_id, who, why)
                if status in (HomingStatus.ATTAINED, HomingStatus.COMPLETED):
                    return elapsed
                if stop is not None and stop.is_set():
                    self.halt_homing()
                    raise HomingError(self.node_id, who, "homing interrupted (halted)")
                if elapsed > timeout:
                    self.halt_homing()
                    raise HomingTimeout(
                        self.node_id, who, timeout, f"statusword 0x{statusword:04X}"
                    )
                time.sleep(poll)
        finally:
            if ipm is not None:
                self.prepare_ipm(ipm, enable_timeout)

    def mode_display(self) -> int:
        """Modes of operation display 0x6061 (by SDO)."""
        return self.read(MODES_OF_OPERATION_DISPLAY)

    def check_mode(self, wanted: int, timeout: float = MODE_SWITCH_TIMEOUT) -> None:
        """Poll 0x6061 until it reads ``wanted`` (a drive may take a while to switch modes).

        Raises:
            ModeError: 0x6061 still shows another mode after ``timeout`` s (the last value).
        """
        deadline = time.monotonic() + timeout
        while True:
            actual = self.mode_display()
            if actual == wanted:
                return
            if time.monotonic() >= deadline:
                raise ModeError(self.node_id, wanted, actual)
            time.sleep(MODE_POLL_PERIOD)

    def fill_level(self) -> int:
        """Records in the FIFO (0x60C4:04, by SDO)."""
        return self.read(IP_BUFFER_POSITION)

    def buffer_status(self) -> int:
        """Interpolation buffer status 0x20C4:01 (by SDO)."""
        return self.read(INTERPOLATION_BUFFER_STATUS)


#: A homing that shows "interrupted or not started" (bits 13, 12 clear, bit 10 set) this long
#: after the start edge, or after it was seen in progress, was stopped (e.g. halted).
HOMING_START_GRACE = 0.2


def homing_failure(
    status: HomingStatus, statusword: int, setup: HomingSetup, started: bool = True
) -> str:
    """Why a homing failed, from the statusword in homing mode; empty while it is fine.

    Args:
        status: the decoded homing state.
        statusword: the statusword it came from.
        setup: the set-up (its method is named).
        started: the homing is known to have started (seen in progress, or
            :data:`HOMING_START_GRACE` passed since the start edge): "interrupted or not
            started" then means it was stopped.
    """
    info = setup.info
    if status is HomingStatus.INTERRUPTED and started:
        return f"homing interrupted (statusword 0x{statusword:04X}: stopped, not attained)"
    if status in (HomingStatus.ERROR, HomingStatus.ERROR_MOVING):
        return (
            f"homing error (statusword 0x{statusword:04X}, bit 13) with {info}: the "
            f"{info.reference} was not found before the axis ran into a stop or limit"
        )
    if status in (HomingStatus.ATTAINED, HomingStatus.COMPLETED) and not is_referenced(statusword):
        return (
            f"homing attained (statusword 0x{statusword:04X}) but bit 15 (position referenced) "
            "is clear"
        )
    return ""


@dataclass(frozen=True)
class SplicePoint:
    """Where a running stream can be spliced: the last of its records the drives will run.

    Attributes:
        index: that record's index (records up to it stay; the ones after are replaced).
        time_ms: its time from the start of the motion, ms.
        at: when the drives reach it (the streamer's clock, ``time.monotonic()``).
        counts: (J,) its positions, qc: the state the new records start from.
        rpm: (J,) its velocities, rpm.
    """

    index: int
    time_ms: int
    at: float
    counts: np.ndarray
    rpm: np.ndarray


class IpmStreamer:
    """Streams one trajectory to several axes in lockstep, and splices new ones into it.

    Feeding is driven by the status TPDO: each buffer status becomes a
    :class:`~.flow.FillReport` (warning bits -> fill interval), decoded with the warning
    levels of ``params`` (normally :data:`STREAM_IPM_PARAMETERS`).

    Splicing (:meth:`reserve_splice`, :meth:`commit_splice`): the records already in the
    drives' FIFOs cannot be withdrawn, so a new trajectory takes over after the last record
    that was (or, while it is planned, will be) sent. :meth:`reserve_splice` picks that record
    and stops sending beyond it; :meth:`commit_splice` replaces every record after it with
    the new trajectory's (whose first knot is that record's state); the drives never stop.
    Should the drives come within :data:`SPLICE_ABORT_MARGIN` of the reserved record before
    the commit, the reservation lapses and the old stream goes on.

    Args:
        axes: the drives, in the trajectory's joint order.
        params: IPM parameters written to every drive (levels included), or one per
            axis (e.g. each with its own software position limits 0x607D).
        report_latency: see :class:`~.flow.FlowController`.
        max_batch: records per axis sent in one burst (bounds the lag of a
            status report produced during a burst).
        horizon: send no record due more than this many seconds ahead of the drives (but
            keep at least ``min_ahead`` queued); ``None``: fill the FIFOs to the overflow
            warning level. Bounds how late a splice takes over.
        min_ahead: records kept queued whatever the horizon.
        end_lead: send the end record (time 0) only when the drives are this close (s) to
            the last point, so that a new trajectory can still be spliced until then;
            ``None``: as soon as the FIFOs have room.
        producers: the master's SYNC producer, paused around the start's SYNC
            (:meth:`start`); ``None``: the start's SYNC is sent without pausing anything.
        counts_per_rev: every axis' qc per revolution, for :meth:`commanded_velocities`.

    Attributes:
        axes: as given.
        axis_params: the IPM parameters of every axis.
        params: those of the first axis (every axis has the same warning levels).
        flow: the flow controller of the current trajectory (after :meth:`prepare`).
        start_late: how late (s) the start was against the ``start_at`` given to
            :meth:`run` (0 when on time or none was given).
        start_wait: how long (s) :meth:`run` waited for ``start_at`` after the set-up.
    """

    def __init__(
        self,
        axes: Sequence[Epos2Axis],
        params: Union[IpmParameters, Sequence[IpmParameters]] = STREAM_IPM_PARAMETERS,
        *,
        report_latency: float = 0.02,
        max_batch: int = 8,
        horizon: Optional[float] = None,
        min_ahead: int = MIN_AHEAD_RECORDS,
        end_lead: Optional[float] = None,
        producers: Optional[BusProducers] = None,
        counts_per_rev: Optional[Sequence[int]] = None,
    ):
        self.axes = list(axes)
        self.producers = producers
        self.sync_ms = producers.sync_period * 1000.0 if producers is not None else 10.0
        #: qc/ms per rpm of every axis (empty: unknown, no commanded velocities)
        self._per_ms = (
            np.asarray(counts_per_rev, dtype=float) / 60000.0
            if counts_per_rev is not None
            else np.zeros(0)
        )
        if isinstance(params, IpmParameters):
            self.axis_params = [params] * len(self.axes)
        else:
            self.axis_params = list(params)
            if len(self.axis_params) != len(self.axes):
                raise ValueError(
                    f"{len(self.axis_params)} IpmParameters for {len(self.axes)} axes"
                )
            levels = {(p.underflow_warning, p.overflow_warning) for p in self.axis_params}
            if len(levels) != 1:
                raise ValueError(
                    "every axis must use the same buffer warning levels (lockstep flow control)"
                )
        if min_ahead < MIN_QUEUED_RECORDS + 1:
            raise ValueError(f"min_ahead must be > {MIN_QUEUED_RECORDS}, got {min_ahead}")
        self.params = self.axis_params[0]
        self.report_latency = report_latency
        self.max_batch = max_batch
        self.horizon = horizon
        self.min_ahead = min_ahead
        self.end_lead = end_lead
        self.flow: Optional[FlowController] = None
        self.start_late = 0.0
        self.start_wait = 0.0
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._finished = [False] * len(self.axes)
        # the stream: per axis its records (end record last), the point times (ms from the
        # start) and the knots' counts and rpm; replaced beyond a splice point
        self._columns: List[RecordColumn] = []
        self._times_ms = np.zeros(0, dtype=np.int64)
        self._times_s = np.zeros(0)
        self._counts = np.zeros((0, len(self.axes)), dtype=np.int64)
        self._rpm = np.zeros((0, len(self.axes)), dtype=np.int64)
        self._started: Optional[float] = None
        self._deadline = math.inf
        self._cap: Optional[int] = None
        self._cap_lapsed = False
        self._prefill_need = 0
        self._streaming = False

    # status TPDO -> flow report (receive thread)
    def _on_status(self, axis: Epos2Axis, status: DriveStatus) -> None:
        with self._lock:
            if self.flow is not None and not self.flow.started:
                # Before 0x001F nothing is consumed: the exact fill read by SDO in prepare()
                # stands; a warning-bit report (e.g. "below 16") would only blur it.
                return
        i = self.axes.index(axis)
        report = FillReport.from_buffer_status(
            status.buffer_status,
            status.time,
            underflow_warning=self.params.underflow_warning,
            overflow_warning=self.params.overflow_warning,
        )
        with self._lock:
            if self.flow is not None:
                self.flow.report(i, report)
                # A drive has finished when, every record sent, it reports ip mode inactive in
                # a report made after the motion's end: a status TPDO sampled on a SYNC just
                # before the drive took 0x001F may arrive after the start, showing the drive
                # not yet interpolating.
                started = self._started
                if (
                    self.flow.started
                    and self.flow.done
                    and not status.ip_active
                    and started is not None
                    and status.time >= started + float(self._times_s[-1])
                ):
                    self._finished[i] = True

    @property
    def n_points(self) -> int:
        """Points (records without the end record) of the stream as it stands."""
        return int(self._times_ms.shape[0])

    def _load(self, trajectory: EncodedTrajectory) -> None:
        if len(trajectory.joint_names) != len(self.axes):
            raise ValueError(
                f"trajectory has {len(trajectory.joint_names)} joints, "
                f"streamer {len(self.axes)} axes"
            )
        self._columns = [
            col if isinstance(col, RecordColumn) else RecordColumn(b"".join(col))
            for col in trajectory.records
        ]
        self._times_ms = np.asarray(trajectory.times_ms, dtype=np.int64)
        self._times_s = self._times_ms / 1000.0
        self._counts = np.asarray(trajectory.counts, dtype=np.int64)
        self._rpm = np.asarray(trajectory.rpm, dtype=np.int64)
        self._cap, self._cap_lapsed = None, False
        self._started = None

    def _send_limit(self, now: float) -> int:
        """Index bound of the records that may be sent now (call with the lock held)."""
        n = self.n_points
        limit = n + 1
        started = self._started
        elapsed = now - started if started is not None else 0.0
        if self._cap is not None:
            last = self._times_s[self._cap - 1]
            consumed = int(np.searchsorted(self._times_s, elapsed, side="right"))
            if started is not None and (
                elapsed >= last - SPLICE_ABORT_MARGIN
                or self._cap - consumed <= MIN_QUEUED_RECORDS + 1
            ):
                self._cap, self._cap_lapsed = None, True  # too late: the old stream goes on
            else:
                limit = min(limit, self._cap)
        if self.end_lead is not None and limit > n:
            due = self._times_s[n - 1] - self.end_lead
            if elapsed < due:
                limit = n  # hold the end record back
        if self.horizon is not None:
            ahead = int(np.searchsorted(self._times_s, elapsed + self.horizon, side="right"))
            consumed = (
                int(np.searchsorted(self._times_s, elapsed, side="right"))
                if started is not None
                else 0
            )
            ahead = max(ahead, consumed + self.min_ahead, MIN_POINTS_BEFORE_START)
            if ahead < n:
                limit = min(limit, ahead)
        return limit

    def prepare(self, trajectory: EncodedTrajectory, timeout: float = 1.0) -> None:
        """Set up every drive, fill the FIFOs and verify the fill by SDO.

        Every axis forgets its received EMCYs and is brought to IPM by
        :meth:`Epos2Axis.prepare_ipm`; then the FIFOs are filled towards the overflow warning
        level (within the horizon) and the fill read back by SDO.

        Args:
            trajectory: what to stream, one record column per axis.
            timeout: time allowed for the walk to Operation enabled of each drive, s.

        Raises:
            ValueError: the trajectory has another number of joints than there are axes.
            DriveFault: a FIFO does not hold the records sent.
            StateTransitionError, SdoError: a drive refused the set-up.
        """
        with self._lock:
            self._load(trajectory)
        for axis, params in zip(self.axes, self.axis_params):
            axis.clear_faults()
            axis.prepare_ipm(params, timeout)
        with self._lock:
            self.flow = FlowController(
                len(self.axes),
                self.n_points + 1,
                target_fill=self.params.overflow_warning,
                report_latency=self.report_latency,
                min_segment_ms=float(min(trajectory.segment_ms)),
                max_batch=self.max_batch,
            )
            self._finished = [False] * len(self.axes)
            flow = self.flow
            need = min(flow.target_fill, self._send_limit(time.monotonic()))
            self._prefill_need = need
        for axis in self.axes:
            axis.add_status_callback(self._on_status)
            axis.add_fault_listener(self._wake.set)
        while True:
            while self._send_allowed(time.monotonic()):
                pass  # prefill towards the target level
            # SDO barrier: every record sent so far has been processed; the
            # exact fill replaces the coarse warning-bit reports
            for i, axis in enumerate(self.axes):
                fill = axis.fill_level()
                if fill != flow.sent:
                    raise DriveFault(
                        axis.node_id,
                        0,
                        0,
                        f"FIFO holds {fill} records, {flow.sent} were sent",
                    )
                with self._lock:
                    flow.report(i, FillReport.exact(fill, time.monotonic()))
            if flow.sent >= need:
                break

    def start(self) -> None:
        """Start every axis on one SYNC.

        0x001F goes to every drive by the synchronous RPDO3
        (:data:`~.protocol.pdo_layout.RPDO_SYNC_CONTROLWORD`), which a drive applies on the
        next SYNC; then one SYNC follows at once (:meth:`BusProducers.send_then_sync`, or
        sent directly without producers). All axes start on the same frame, whatever the
        time between their controlword frames.

        Raises:
            RuntimeError: too few records are known to be queued.
        """
        assert self.flow is not None, "prepare() first"
        if not self.flow.ready_to_start(time.monotonic(), need=self._prefill_need):
            raise RuntimeError("not enough records queued to start")

        flow = self.flow

        def send_start() -> None:
            for axis in self.axes:
                axis.send_sync_control(Controlword.IPM_START)
            # started just before the SYNC: the status reports that SYNC triggers already
            # count as reports of a running motion
            with self._lock:
                now = time.monotonic()
                flow.mark_started(now)
                self._started = now

        if self.producers is not None:
            self.producers.send_then_sync(send_start)
        else:
            send_start()
            self.axes[0].network.sync.transmit()

    def drive_time(self, now: float) -> Optional[float]:
        """The time (ms from the start) of the trajectory the drives are at ``now``.

        From the clock alone it is ``now - start``; but the drives may run late against the
        master's clock (the start SYNC queued behind other frames, a simulated drive on a
        loaded host). So the last status report of every axis (its position at the SYNC) is
        located on the trajectory: the knots' cubics are sampled every ms within
        :data:`DRIVE_TIME_WINDOW` ms of the clock's estimate, the time whose positions are
        nearest to the reported ones (each axis scaled by its travel) is taken and advanced
        by the time since the report. ``None`` before the start and after the last point.
        """
        with self._lock:
            started, times, counts, rpm = self._started, self._times_ms, self._counts, self._rpm
        if started is None or times.shape[0] < 2:
            return None
        clock = (now - started) * 1000.0
        end = float(times[-1])
        statuses = [axis.status for axis in self.axes]
        if any(st is None or st.time < started for st in statuses):
            return clock if 0.0 <= clock < end else None
        reported = np.array([st.position for st in statuses], dtype=float)  # type: ignore
        at = max(st.time for st in statuses)  # type: ignore[union-attr]
        guess = (at - started) * 1000.0
        grid = np.arange(
            max(0.0, guess - DRIVE_TIME_WINDOW), min(end, guess + 2.0 * self.sync_ms) + 1.0
        )
        if grid.size == 0:
            return None
        positions = self._positions_at(grid, times, counts, rpm)
        travel = np.ptp(counts, axis=0).astype(float) + 1.0
        cost = (((positions - reported) / travel) ** 2).sum(axis=1)
        tau = float(grid[int(np.argmin(cost))]) + (now - at) * 1000.0
        return tau if 0.0 <= tau < end else None

    def _positions_at(
        self, t_ms: np.ndarray, times: np.ndarray, counts: np.ndarray, rpm: np.ndarray
    ) -> np.ndarray:
        """(G, J) positions (qc) of the knots' cubics at times ``t_ms`` (ms from the start)."""
        k = segment_index(times, t_ms)
        per_ms = self._per_ms[None, :]
        T = (times[k + 1] - times[k]).astype(float)[:, None]
        cubics = power_coefficients(
            counts[k], rpm[k] * per_ms, counts[k + 1], rpm[k + 1] * per_ms, T
        )
        return cubic_position(cubics, (t_ms - times[k])[:, None])

    def commanded_velocities(self, now: float) -> np.ndarray:
        """(J,) the velocity (rpm) the drives interpolate at ``now``: the knots' cubic there.

        The time is :meth:`drive_time`; zeros before the start and after the last point
        (the drives are at rest then), or when the axes' counts per revolution are unknown.
        """
        out = np.zeros(len(self.axes))
        tau = self.drive_time(now) if self._per_ms.size else None
        if tau is None:
            return out
        with self._lock:
            times, counts, rpm = self._times_ms, self._counts, self._rpm
        k = int(segment_index(times, tau))
        per_ms = self._per_ms
        cubics = power_coefficients(
            counts[k],
            rpm[k] * per_ms,
            counts[k + 1],
            rpm[k + 1] * per_ms,
            float(times[k + 1] - times[k]),
        )
        return cubic_velocity(cubics, tau - float(times[k])) / per_ms

    def _send_allowed(self, now: float) -> int:
        assert self.flow is not None
        with self._lock:
            count = self.flow.points_to_send(now, limit=self._send_limit(now))
            first = self.flow.sent
            columns = self._columns
        for k in range(first, first + count):
            for j, axis in enumerate(self.axes):
                axis.send_record(columns[j][k])
        with self._lock:
            self.flow.mark_sent(count, time.monotonic())  # burst end: latency starts here
        return count

    def service(self) -> int:
        """Send what fits now; raises on a drive fault or a flow violation.

        Returns:
            The records sent to every axis by this call.

        Raises:
            DriveFault: an axis received an EMCY.
            FlowControlError: a status report broke the flow rules.
        """
        for axis in self.axes:
            axis.raise_if_faulted()
        assert self.flow is not None
        with self._lock:
            self.flow.check()
        return self._send_allowed(time.monotonic())

    def check_keeping_up(self) -> None:
        """Raise when the drives, consuming one record per segment, hold too few records.

        The queue is estimated from the clock: records sent minus the points whose time has
        passed since :meth:`run` started the motion. Fewer than :data:`MIN_QUEUED_RECORDS`
        while points remain unsent means the sender fell behind; this catches it before the
        drives underflow (they need two records queued while interpolating). The drives'
        own recent reports overrule the clock: when every drive is known to hold more
        (:meth:`~.flow.FlowController.fill_lower_bound`, e.g. a report of 16 or more records
        a few ms ago), a drive whose interpolation runs behind the host's clock is not taken
        for a sender that fell behind; nor is one whose reported positions lie where the
        records sent still cover at least :data:`MIN_QUEUED_RECORDS` (:meth:`drive_time`,
        asked only when the clock and the fill reports find too few). Safe to call from
        another thread (the driver's monitor does); does nothing unless :meth:`run` is
        streaming.

        Raises:
            FlowControlError: the driver cannot keep up.
        """
        with self._lock:
            started, point_times, flow = self._started, self._times_s, self.flow
            if not self._streaming or started is None or flow is None:
                return
            now = time.monotonic()
            self._send_limit(now)  # a splice reservation held too long lapses
            sent = flow.sent
            reported = min(flow.fill_lower_bound(a, now) for a in range(len(self.axes)))
        n_points = point_times.shape[0]
        if sent >= n_points:  # every point is queued; the end record follows in time
            return
        elapsed = now - started
        consumed = int(np.searchsorted(point_times, elapsed, side="right"))
        queued = sent - consumed
        if queued < MIN_QUEUED_RECORDS and reported <= MIN_QUEUED_RECORDS:
            # Second opinion before stopping the axes: where the drives' reported positions
            # put them on the trajectory (drive_time). Drives that run behind the host's
            # clock (the start SYNC late, a simulated drive on a loaded host) have consumed
            # fewer records than the clock says; only when their positions agree is the
            # sender behind.
            tau = self.drive_time(now) if self._per_ms.size else None
            if tau is not None:
                at_drives = int(np.searchsorted(point_times, tau / 1000.0, side="right"))
                if sent - at_drives >= MIN_QUEUED_RECORDS:
                    return
                queued = min(queued, sent - at_drives)
            raise FlowControlError(
                f"the driver cannot keep up: about {max(queued, 0)} records left in the drives' "
                f"FIFOs {elapsed:.3f} s into the motion ({sent} of {n_points + 1} records sent)"
            )

    # ------------------------------------------------------------------ splicing
    def reserve_splice(self, lead: float, reserve: bool = True) -> Optional[SplicePoint]:
        """Pick the record a new trajectory will take over after, and send nothing beyond it.

        The record is the last one sent, or a later one that the drives reach no sooner than
        ``lead`` seconds from now (time to plan the new trajectory), and at most the last point
        of the stream. Until :meth:`commit_splice` or :meth:`release_splice` no record after
        it is sent.

        Args:
            lead: seconds from now the splice must lie at least.
            reserve: False: only say where the splice would be (nothing is held back).

        Returns:
            The :class:`SplicePoint`, or ``None`` when the stream cannot be spliced: not
            started (yet), or its end record is already sent.
        """
        with self._lock:
            flow, started = self.flow, self._started
            if not self._streaming or flow is None or started is None:
                return None
            n = self.n_points
            if flow.sent > n:  # the end record is queued: the motion ends
                return None
            elapsed = time.monotonic() - started
            want = int(np.searchsorted(self._times_s, elapsed + lead, side="left"))
            index = min(max(flow.sent - 1, want), n - 1)
            if reserve:
                self._cap, self._cap_lapsed = index + 1, False
            return SplicePoint(
                index=index,
                time_ms=int(self._times_ms[index]),
                at=started + float(self._times_s[index]),
                counts=self._counts[index].copy(),
                rpm=self._rpm[index].copy(),
            )

    def release_splice(self) -> None:
        """Drop a reservation: the stream goes on as it was."""
        with self._lock:
            self._cap = None

    def commit_splice(self, point: SplicePoint, trajectory: EncodedTrajectory) -> bool:
        """Replace every record after ``point`` with ``trajectory`` (from its second knot on).

        ``trajectory``'s first knot must be ``point``'s state (it is not sent again); its
        times count from ``point``.

        Args:
            point: from :meth:`reserve_splice`, still reserved.
            trajectory: the new trajectory, validated, in the streamer's joint order.

        Returns:
            True when spliced; False when the reservation had lapsed (the drives came too close
            to the record) or the stream ended meanwhile.
        """
        with self._lock:
            flow = self.flow
            ok = (
                self._streaming
                and flow is not None
                and self._cap == point.index + 1
                and not self._cap_lapsed
                and flow.sent <= point.index + 1
            )
            if not ok or flow is None:
                self._cap = None
                return False
            k = point.index + 1
            self._columns = [
                RecordColumn(old.data[: k * RECORD_SIZE] + _column_data(new)[RECORD_SIZE:])
                for old, new in zip(self._columns, trajectory.records)
            ]
            new_times = point.time_ms + np.asarray(trajectory.times_ms[1:], dtype=np.int64)
            self._times_ms = np.concatenate((self._times_ms[:k], new_times))
            self._times_s = self._times_ms / 1000.0
            self._counts = np.concatenate((self._counts[:k], trajectory.counts[1:]))
            self._rpm = np.concatenate((self._rpm[:k], trajectory.rpm[1:]))
            flow.set_n_records(self.n_points + 1)
            flow.min_segment_ms = min(flow.min_segment_ms, float(min(trajectory.segment_ms)))
            if self._started is not None:
                self._deadline = self._started + float(self._times_s[-1]) + END_MARGIN
            self._cap = None
            return True

    # ------------------------------------------------------------------ the loop
    def run(
        self,
        trajectory: EncodedTrajectory,
        *,
        loop_period: float,
        enable_timeout: float = 1.0,
        health_check: Optional[Callable[[], None]] = None,
        stop: Optional[threading.Event] = None,
        on_progress: Optional[Callable[[int], None]] = None,
        start_at: Optional[float] = None,
        on_start: Optional[Callable[[float], None]] = None,
    ) -> bool:
        """Stream ``trajectory``: the one streaming loop.

        :meth:`prepare`, ``health_check()``, wait for ``start_at``, :meth:`start`; then, every
        ``loop_period`` until every drive finished: stop if ``stop`` is set,
        :meth:`check_keeping_up`, ``health_check()``, :meth:`service`, ``on_progress(records
        sent)`` at most every :data:`PROGRESS_PERIOD` s when it changed, and the deadline (the
        stream's duration plus :data:`END_MARGIN` after the start; a splice moves it). At the
        end every axis is checked for an EMCY once more, and the status callbacks are always
        detached.

        Args:
            trajectory: what to stream, one record column per axis.
            loop_period: sleep between two cycles, s (the driver's
                :func:`~.parameters.loop_period`).
            enable_timeout: time allowed for the walk to Operation enabled of each drive, s.
            health_check: called before the start and every cycle; raises to abort (the
                driver's heartbeat, status-TPDO and EMCY supervision).
            stop: set from another thread to abandon the stream (no exception).
            on_progress: called with the records sent to every axis so far.
            start_at: start interpolation no sooner than this (``time.monotonic()``); when the
                set-up ends later, :attr:`start_late` says by how much.
            on_start: called with the start time once 0x001F went out.

        Returns:
            True when every drive finished the trajectory, False when ``stop`` was set.

        Raises:
            DriveFault: an axis received an EMCY.
            DriveTimeout: the drives did not finish by the deadline (node id 0: all of them).
            FlowControlError: a flow violation, or the loop fell behind the motion.
            StateTransitionError, SdoError: a drive refused the set-up.
        """
        try:
            self.prepare(trajectory, timeout=enable_timeout)
            if health_check is not None:
                health_check()
            self.start_late = self.start_wait = 0.0
            if start_at is not None:
                self.start_wait = max(0.0, start_at - time.monotonic())
                while time.monotonic() < start_at:
                    if stop is not None and stop.is_set():
                        return False
                    if health_check is not None:
                        health_check()
                    time.sleep(min(loop_period, max(0.0, start_at - time.monotonic())))
                self.start_late = max(0.0, time.monotonic() - start_at)
            with self._lock:
                self._streaming = True
            self.start()
            started = self._started
            assert started is not None
            with self._lock:
                self._deadline = started + float(self._times_s[-1]) + END_MARGIN
            if on_start is not None:
                on_start(started)
            last_report, last_sent = started, -1
            while not self.finished:
                if stop is not None and stop.is_set():
                    return False
                # The root cause first: a late loop makes the drives underflow, report that.
                self.check_keeping_up()
                if health_check is not None:
                    health_check()
                self.service()
                now = time.monotonic()
                sent = self.points_sent
                if on_progress is not None and now - last_report >= PROGRESS_PERIOD:
                    if sent != last_sent:
                        last_report, last_sent = now, sent
                        on_progress(sent)
                if now > self._deadline:
                    raise DriveTimeout(0, "end of trajectory", self._deadline - started)
                # an EMCY wakes the loop at once: the health check halts the axes without
                # waiting for the rest of the period
                self._wake.wait(loop_period)
                self._wake.clear()
            for axis in self.axes:
                axis.raise_if_faulted()
            return True
        finally:
            with self._lock:
                self._streaming = False
                self._cap = None
            self.detach()

    def detach(self) -> None:
        """Stop listening to the axes' status TPDOs (after a run, or when abandoning one)."""
        for axis in self.axes:
            axis.remove_status_callback(self._on_status)
            axis.remove_fault_listener(self._wake.set)

    @property
    def interpolation_window(self) -> Optional[Tuple[float, float]]:
        """``(start, end)`` (``time.monotonic()``) of the motion once started, else ``None``.

        Between the two every drive must report "ip mode active" (0x20C4:01 bit 15).
        """
        with self._lock:
            if self._started is None or not len(self._times_s):
                return None
            return self._started, self._started + float(self._times_s[-1])

    @property
    def points_sent(self) -> int:
        """Records sent to every axis so far (the end record included)."""
        with self._lock:
            return self.flow.sent if self.flow is not None else 0

    @property
    def finished(self) -> bool:
        """True when every record was sent and every drive left ip mode."""
        with self._lock:
            return bool(self.flow and self.flow.done and all(self._finished))


def _column_data(column: Sequence[bytes]) -> bytes:
    """The records of ``column`` back to back."""
    return column.data if isinstance(column, RecordColumn) else b"".join(column)

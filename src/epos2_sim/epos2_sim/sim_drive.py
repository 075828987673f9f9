"""A simulated EPOS2 on a canopen :class:`~canopen.Network`, as strict as the real one.

:class:`SimDrive` puts an :class:`~.drive_model.Epos2Model` behind a canopen ``LocalNode``
whose data store is the object dictionary of a real EPOS2
(:func:`epos2_driver.protocol.od.build_epos2_od`, built from the table
:mod:`epos2_driver.protocol.epos2_facts`): exactly the objects and sub-indexes the drive has,
with its types, access and ranges, and its factory power-on values.

* **SDO server** (expedited and segmented, from canopen's ``SdoServer``) that refuses what a
  real drive refuses, with the CiA 301 abort codes
  (:func:`~epos2_driver.protocol.epos2_facts.abort_code_for_write`): 0x06020000 no such
  object (0x1404, 0x1804, ...), 0x06090011 no such sub-index (0x1800:05, the event timer an
  EPOS2 does not have; any sub-index but 0 of a plain variable), 0x06010002 read-only /
  const, 0x06010001 write-only, 0x06070010 length, 0x06090031 / 0x06090032 value too high /
  too low (the table's ranges and fixed values: 0x1005 = 0x80, 0x60C0 = -1, ...),
  0x06090030 other bad values (0x1003:00 but 0), 0x08000020 a wrong store / restore
  signature, 0x06040043 two consumer heartbeat entries for one node.
* **Power-on values.** The factory defaults (modes of operation 1 = profile position, the
  factory PDO mapping: RPDO1 controlword, TPDO1 statusword, TPDO2..4 invalid), then what the
  drive has saved: the ``commissioning`` it was built with (encoder lines from
  ``counts_per_rev``, limits, a PDO layout if given) and whatever a master saved with
  0x1010:01 = "save". 0x1011:01 = "load" restores the factory values at the next reset.
* **NMT slave** (start / stop / pre-operational / reset node / reset communication),
  boot-up frame, heartbeat producer (0x1017).
* **Consumer heartbeat** (0x1016:01/02: node id << 16 | ms): monitoring starts with the
  first heartbeat of that node; when none comes for the time, the drive sends EMCY 0x8130
  and runs its fault reaction (0x605E: quick stop ramp, then Fault).
* **PDOs** (4 RPDOs, 4 TPDOs) configured from 0x14xx/0x16xx, 0x18xx/0x1Axx and
  reconfigurable with the CiA 301 bit-31 procedure (mapping changes only while the PDO is
  invalid and the entry count is 0, mappable objects only, at most 64 bits). TPDO
  transmission: 254/255 only when a mapped value changes (at most once per inhibit time
  0x18xx:03; there is no event timer, so an idle drive is silent), 1..240 on every n-th
  SYNC, 0 on the SYNC after a change; 252/253 (RTR) are never sent (canopen delivers no
  remote frames). Synchronous RPDOs act on the next SYNC.
* **CiA 402 and IPM**: the model, driven by controlword writes by SDO or RPDO; IPM FIFO fed
  through whatever RPDO maps 0x20C1; EMCY frames for every fault (0xFF0C buffer errors,
  0x8611 following error, ...).

Time: the device advances only in :meth:`SimDrive.step` (deterministic tests call it
directly; :class:`SimClock` calls it from a thread in real time). Frames are handled on the
network's receive thread, as canopen does; every entry point takes the drive's lock, and
nothing here ever waits for a frame, so no callback blocks (notes §5.1 pitfall 1).

Fault injection: :meth:`SimDrive.set_silent` (stop answering: no SDO, NMT, PDO, heartbeat
or EMCY), :meth:`SimDrive.refuse_sdo` (abort SDO accesses), :meth:`SimDrive.inject_emcy`
(send an EMCY, optionally entering Fault), :meth:`SimDrive.delay_frames` (hold every
outgoing frame for a while, in real time), :meth:`SimDrive.set_jammed` (axis blocked ->
following error), :meth:`SimDrive.ignore_mode_writes` (0x6060 writes acknowledged but
without effect, as a drive that cannot change its mode) and
:meth:`SimDrive.set_homing_features` (take away or move what a homing looks for: the
reference is then never found, bit 13, or the search goes on until the master gives up).

Homing: 0x6098 takes only the EPOS2's fifteen methods
(:data:`~epos2_driver.protocol.homing.EPOS2_HOMING_METHODS`); another value is refused with
0x06090030 (value range exceeded: the facts table gives 0x6098 no range, so the code a real
drive sends is not known). The homing itself is the model's (:mod:`.drive_model`).
"""

from __future__ import annotations

import heapq
import itertools
import logging
import threading
import time
from dataclasses import dataclass
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import canopen
from canopen import objectdictionary as cod
from canopen.objectdictionary import ObjectDictionary, ODVariable
from canopen.sdo import SdoAbortedError, SdoServer

from epos2_driver.protocol.commands import (
    COB_ID_INVALID,
    COB_ID_MASK,
    EMCY_BASE,
    HEARTBEAT_BASE,
    NMT_COB_ID,
    SDO_RX_BASE,
    SDO_TX_BASE,
    SYNC_COB_ID,
    NmtCommand,
    NmtState,
)
from epos2_driver.protocol.emcy_codes import EmcyCode, ErrorRegisterBit, encode_emcy
from epos2_driver.protocol.epos2_facts import (
    SDO_ABORT_OBJECT_DOES_NOT_EXIST,
    SDO_ABORT_SUBINDEX_DOES_NOT_EXIST,
    SDO_ABORT_VALUE_RANGE,
    SDO_ABORT_VALUE_TOO_HIGH,
    abort_code_for_read,
    abort_code_for_write,
)
from epos2_driver.protocol.homing import EPOS2_HOMING_METHODS
from epos2_driver.protocol.od import (
    COB_ID_EMCY,
    COMMUNICATION_PROFILE_AREA,
    CONSUMER_HEARTBEAT_ENTRIES,
    CONSUMER_HEARTBEAT_TIME,
    CONTROLWORD,
    CURRENT_ACTUAL_AVERAGED,
    CURRENT_ACTUAL_VALUE,
    ENCODER_PULSES,
    ERROR_HISTORY_COUNT,
    ERROR_REGISTER,
    FOLLOWING_ERROR_ACTUAL,
    HOMING_METHOD,
    INCREMENTAL_ENCODER_COUNTER,
    INTERPOLATION_BUFFER_STATUS,
    INTERPOLATION_DATA_RECORD,
    IP_ACTUAL_BUFFER_SIZE,
    IP_BUFFER_CLEAR,
    IP_BUFFER_POSITION,
    IP_MAX_BUFFER_SIZE,
    MODES_OF_OPERATION,
    MODES_OF_OPERATION_DISPLAY,
    PDO_COB_ID_SUB,
    PDO_COUNT,
    PDO_ENTRY_COUNT_SUB,
    PDO_INHIBIT_TIME_SUB,
    PDO_MAX_BITS,
    PDO_MAX_ENTRIES,
    PDO_PARAMETER_AREA,
    PDO_TRANSMISSION_TYPE_SUB,
    POSITION_ACTUAL_VALUE,
    POSITION_DEMAND_VALUE,
    PRODUCER_HEARTBEAT_TIME,
    RESTORE_ALL_DEFAULTS,
    RESTORE_FACTORY_DEFAULTS,
    RESTORE_PDO_COB_IDS,
    RPDO_COMM_BASE,
    RPDO_MAPPING_BASE,
    STATUSWORD,
    STORE_ALL_PARAMETERS,
    TPDO_COMM_BASE,
    TPDO_MAPPING_BASE,
    TRANS_TYPE_EVENT_DRIVEN,
    TRANS_TYPE_RTR_ONLY,
    TRANS_TYPE_SYNC_ACYCLIC,
    TRANS_TYPE_SYNC_CYCLIC,
    TRANS_TYPE_SYNCHRONOUS,
    VELOCITY_ACTUAL_AVERAGED,
    VELOCITY_ACTUAL_VALUE,
    VELOCITY_DEMAND_VALUE,
    VELOCITY_SENSOR_ACTUAL,
    ObjectAddress,
    build_epos2_od,
)
from epos2_driver.protocol.pdo_layout import PDO_INVALID, PdoMapping, parse_mapping_word
from epos2_driver.protocol.pdo_layout import pdo_configuration_writes as _pdo_writes
from epos2_driver.protocol.pvt import RECORD_SIZE

from .drive_model import MODEL_PARAMETERS, Epos2Model, HomingFeatures

__all__ = [
    "SimDrive",
    "SimClock",
    "SdoRefusal",
    "SAVE_SIGNATURE",
    "LOAD_SIGNATURE",
    "ABORT_CANNOT_STORE",
    "ABORT_DEVICE_STATE",
]

logger = logging.getLogger(__name__)

# SDO abort codes of the semantics beyond the table (CiA 301)
ABORT_NOT_MAPPABLE = 0x06040041
ABORT_PDO_LENGTH = 0x06040042
ABORT_PARAMETER_INCOMPATIBLE = 0x06040043
ABORT_LENGTH_MISMATCH = 0x06070010
ABORT_CANNOT_STORE = 0x08000020
ABORT_DEVICE_STATE = 0x08000022

#: CiA 301 signatures of 0x1010 ("save") and 0x1011 ("load"), as UNSIGNED32.
SAVE_SIGNATURE = 0x65766173
LOAD_SIGNATURE = 0x64616F6C

#: Values a drive holds: a number, or the raw bytes of a string / domain.
_Value = Union[int, bytes]

# OD object -> DriveParameters attribute (the model is the source of truth)
_PARAMETERS: Dict[ObjectAddress, str] = dict(MODEL_PARAMETERS)


@dataclass
class SdoRefusal:
    """An injected SDO refusal (see :meth:`SimDrive.refuse_sdo`).

    Attributes:
        index: Refused object index.
        subindex: Refused sub-index, or ``None`` for all of ``index``.
        abort_code: The SDO abort code answered.
        reads: Refuse uploads.
        writes: Refuse downloads.
        remaining: Accesses still to refuse; ``None`` = always.
    """

    index: int
    subindex: Optional[int]
    abort_code: int
    reads: bool
    writes: bool
    remaining: Optional[int]

    def matches(self, index: int, subindex: int, write: bool) -> bool:
        """True if this refusal applies to an access of ``index:subindex``."""
        if index != self.index or (self.subindex is not None and subindex != self.subindex):
            return False
        return self.writes if write else self.reads


@dataclass
class _PdoConfig:
    number: int
    cob_id: int
    valid: bool
    trans_type: int
    inhibit_100us: int
    entries: Tuple[Tuple[int, int, int], ...]  # (index, subindex, bits)


@dataclass
class _Consumer:
    """One consumer heartbeat entry of 0x1016 being watched."""

    node_id: int
    timeout: float  # s
    last: Optional[float] = None  # simulated time of the last heartbeat; None: not started


class _SimSdoServer(SdoServer):
    """canopen's SDO server, sending its responses through the drive."""

    def __init__(
        self,
        rx_cobid: int,
        tx_cobid: int,
        node: canopen.LocalNode,
        transmit: Callable[[int, bytes], None],
    ):
        super().__init__(rx_cobid, tx_cobid, node)
        self._transmit = transmit

    def init_download(self, request: bytes) -> None:
        """Refuse a segmented download of a missing or read-only object at once, as a drive."""
        command = request[0]
        if not command & 0x02:  # segmented: canopen would only check at the last segment
            index = int.from_bytes(request[1:3], "little")
            subindex = request[3]
            self._index, self._subindex = index, subindex
            code = abort_code_for_write(index, subindex, b"")
            if code is not None and code != ABORT_LENGTH_MISMATCH:
                raise SdoAbortedError(code)
        super().init_download(request)

    def send_response(self, response: bytes) -> None:
        """Send ``response`` as the drive does (silence and delay apply)."""
        self._transmit(self.tx_cobid, bytes(response))


class _SimLocalNode(canopen.LocalNode):
    """A LocalNode whose object access is served by a :class:`SimDrive`."""

    def __init__(self, node_id: int, od: ObjectDictionary, drive: SimDrive):
        super().__init__(node_id, od)
        self._drive = drive
        self.sdo = _SimSdoServer(
            SDO_RX_BASE + node_id, SDO_TX_BASE + node_id, self, drive._transmit
        )

    def associate_network(self, network: canopen.Network) -> None:
        """Attach to ``network``: its SDO, NMT and SYNC frames go to the drive.

        The drive subscribes its RPDOs and consumed heartbeats itself, as their
        configuration changes.
        """
        if self.has_network():
            raise RuntimeError("Node is already associated with a network")
        self.network = network
        for part in (self.sdo, self.tpdo, self.rpdo, self.nmt, self.emcy):
            part.network = network
        network.subscribe(self.sdo.rx_cobid, self._drive._on_sdo_request)
        network.subscribe(NMT_COB_ID, self._drive._on_nmt)
        network.subscribe(SYNC_COB_ID, self._drive._on_sync)

    def remove_network(self) -> None:
        """Detach from the network (the drive's own subscriptions too)."""
        if not self.has_network():
            return
        network = self.network
        network.unsubscribe(self.sdo.rx_cobid, self._drive._on_sdo_request)
        network.unsubscribe(NMT_COB_ID, self._drive._on_nmt)
        network.unsubscribe(SYNC_COB_ID, self._drive._on_sync)
        self._drive._unsubscribe_rpdos()
        self._drive._unsubscribe_consumers()
        uninit = canopen.network._UNINITIALIZED_NETWORK
        self.network = uninit
        for part in (self.sdo, self.tpdo, self.rpdo, self.nmt, self.emcy):
            part.network = uninit

    def _lookup(self, index: int, subindex: int) -> ODVariable:
        """The dictionary entry, or the abort a drive gives for a missing one."""
        if index not in self.object_dictionary:
            raise SdoAbortedError(SDO_ABORT_OBJECT_DOES_NOT_EXIST)
        obj = self.object_dictionary[index]
        if isinstance(obj, ODVariable):
            if subindex != 0:
                raise SdoAbortedError(SDO_ABORT_SUBINDEX_DOES_NOT_EXIST)
            return obj
        if subindex not in obj.subindices:
            raise SdoAbortedError(SDO_ABORT_SUBINDEX_DOES_NOT_EXIST)
        return obj.subindices[subindex]

    def get_data(self, index: int, subindex: int, check_readable: bool = False) -> bytes:
        """SDO upload: the drive's current value of ``index:subindex``."""
        code = abort_code_for_read(index, subindex)
        if code is not None and (check_readable or code != 0x06010001):
            raise SdoAbortedError(code)
        obj = self._lookup(index, subindex)
        self._drive._check_refusal(index, subindex, write=False)
        return self._drive._encode(obj, self._drive._read_object(obj))

    def set_data(
        self, index: int, subindex: int, data: bytes, check_writable: bool = False
    ) -> None:
        """SDO download: ``data`` written to ``index:subindex`` of the drive."""
        obj = self._lookup(index, subindex)
        self._drive._check_refusal(index, subindex, write=True)
        code = abort_code_for_write(index, subindex, bytes(data), self._drive.node_id)
        if code is not None:
            raise SdoAbortedError(code)
        self._drive._write_object(obj, bytes(data))


class _DelayedSender:
    """Sends frames after a delay (real time), in order, from one thread."""

    def __init__(self, send: Callable[[int, bytes], None]):
        self._send = send
        self._heap: List[Tuple[float, int, int, bytes]] = []
        self._seq = itertools.count()
        self._cond = threading.Condition()
        self._closed = False
        self._thread: Optional[threading.Thread] = None

    def submit(self, due: float, cob_id: int, data: bytes) -> None:
        with self._cond:
            if self._closed:
                return
            heapq.heappush(self._heap, (due, next(self._seq), cob_id, data))
            if self._thread is None:
                self._thread = threading.Thread(
                    target=self._run, name="sim-drive-delay", daemon=True
                )
                self._thread.start()
            self._cond.notify()

    def _run(self) -> None:
        while True:
            with self._cond:
                while not self._closed and (not self._heap or self._heap[0][0] > time.monotonic()):
                    timeout = (
                        None if not self._heap else max(0.0, self._heap[0][0] - time.monotonic())
                    )
                    self._cond.wait(timeout)
                if self._closed:
                    return
                _, _, cob_id, data = heapq.heappop(self._heap)
            try:
                self._send(cob_id, data)
            except Exception:  # pragma: no cover - bus gone
                logger.exception("delayed frame 0x%03X could not be sent", cob_id)

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._heap.clear()
            self._cond.notify_all()
        if self._thread is not None:
            self._thread.join(timeout=1.0)


class SimDrive:
    """A simulated EPOS2 with node id ``node_id`` on ``network``.

    Args:
        network: A connected canopen network (e.g. on python-can's ``virtual``
            bus). It must not be the master's network object: use a second
            ``Network`` on the same virtual channel.
        node_id: CANopen node id 1..127.
        counts_per_rev: Encoder qc per motor revolution (the physical encoder); the drive
            is commissioned with 0x2210:01 = a quarter of it (encoder lines) unless
            ``commissioning`` says otherwise.
        initial_position: Actual position at power-on, qc.
        following_time_constant: Lag (s) of the actual position behind the demand.
        heartbeat_ms: Saved producer heartbeat time (0x1017); 0 = off (the factory value).
        pdo_layout: PDOs saved on the drive in place of the factory mapping (as if
            commissioned with this layout and saved); ``None``: the factory mapping.
        commissioning: Further values the drive holds at power-on (its saved
            commissioning, or a device property such as the firmware version 0x2003:01),
            by object.
        count_offset: The count at power-on minus the physical position, qc (0: the count is
            the physical position; the position is unreferenced either way).
        homing_features: What the axis can be homed on (hard stops, switches, index), in
            physical qc (default: the index every ``counts_per_rev``).
        boot: Send the boot-up frame and enter pre-operational now.

    Attributes:
        model: The device logic.
        od: The object dictionary (the factory values as defaults).
        node: The canopen ``LocalNode`` on ``network``.
        nmt_state: The NMT state.
        time: Simulated time, s (advanced by :meth:`step`).
        heartbeat_events: Consumer heartbeat timeouts so far.
    """

    def __init__(
        self,
        network: canopen.Network,
        node_id: int,
        *,
        counts_per_rev: int = 2000,
        initial_position: int = 0,
        following_time_constant: float = 0.0,
        heartbeat_ms: int = 0,
        pdo_layout: Optional[Sequence[PdoMapping]] = None,
        commissioning: Optional[Mapping[ObjectAddress, int]] = None,
        count_offset: int = 0,
        homing_features: Optional[HomingFeatures] = None,
        boot: bool = True,
    ):
        self._lock = threading.RLock()
        self.node_id = node_id
        self.network = network
        self.model = Epos2Model(
            counts_per_rev,
            initial_position,
            following_time_constant,
            count_offset=count_offset,
            homing_features=homing_features,
        )
        self.model.emcy_listener = self._on_model_emcy
        self.od = build_epos2_od(node_id)
        self.nmt_state = NmtState.BOOTUP
        self._silent = False
        self._ignore_mode = False
        self._mode_delay = 0.0  # s of drive time before 0x6061 shows a newly written mode
        self._mode_shown: Optional[Tuple[int, float]] = None  # (mode shown, until drive time)
        self._delay = 0.0
        self._refusals: List[SdoRefusal] = []
        self._delayed = _DelayedSender(self._send_now)
        self._rpdo_subscriptions: Dict[int, int] = {}  # cob_id -> number
        self._rpdo_sync_buffer: Dict[int, bytes] = {}
        self._rpdo_cfg: Dict[int, _PdoConfig] = {}
        self._tpdo_cfg: Dict[int, _PdoConfig] = {}
        self._tpdo_last: Dict[int, Tuple[bytes, float]] = {}
        self._tpdo_sync_count: Dict[int, int] = {}
        self._consumers: Dict[int, _Consumer] = {}  # node id -> watch
        self._consumer_subscriptions: List[int] = []
        self._hb_elapsed = 0.0
        self._heartbeat_ms = 0
        self.time = 0.0
        self.heartbeat_events = 0
        # objects read from the model's state
        m = self.model
        self._dynamic: Dict[ObjectAddress, Callable[[], int]] = {
            STATUSWORD: lambda: m.statusword,
            CONTROLWORD: lambda: m.controlword,
            MODES_OF_OPERATION: lambda: m.mode,
            MODES_OF_OPERATION_DISPLAY: self._mode_display,
            POSITION_DEMAND_VALUE: lambda: m.position_demand,
            POSITION_ACTUAL_VALUE: lambda: m.position_actual,
            VELOCITY_ACTUAL_VALUE: lambda: m.velocity_actual_rpm,
            VELOCITY_SENSOR_ACTUAL: lambda: m.velocity_actual_rpm,
            VELOCITY_ACTUAL_AVERAGED: lambda: m.velocity_actual_rpm,
            VELOCITY_DEMAND_VALUE: lambda: m.velocity_demand_rpm,
            CURRENT_ACTUAL_VALUE: lambda: 0,
            CURRENT_ACTUAL_AVERAGED: lambda: 0,
            FOLLOWING_ERROR_ACTUAL: lambda: max(-32768, min(32767, m.following_error)),
            INCREMENTAL_ENCODER_COUNTER: lambda: m.position_actual & 0xFFFFFFFF,
            INTERPOLATION_BUFFER_STATUS: lambda: m.buffer_status,
            IP_MAX_BUFFER_SIZE: lambda: m.capacity,
            IP_ACTUAL_BUFFER_SIZE: lambda: m.free_records,
            IP_BUFFER_POSITION: lambda: m.fill_level,
            ERROR_REGISTER: lambda: m.error_register,
            ERROR_HISTORY_COUNT: lambda: len(m.error_history),
            STORE_ALL_PARAMETERS: lambda: 1,  # saves on command (CiA 301)
            RESTORE_ALL_DEFAULTS: lambda: 1,
            RESTORE_FACTORY_DEFAULTS: lambda: 1,
            RESTORE_PDO_COB_IDS: lambda: 1,
        }
        # the drive's non-volatile memory: what it holds at power-on beyond the factory values
        self.saved: Dict[ObjectAddress, _Value] = {}
        self._commission(counts_per_rev, heartbeat_ms, pdo_layout, commissioning or {})
        self.node = _SimLocalNode(node_id, self.od, self)
        network.add_node(self.node)
        self._power_on_values()
        if boot:
            self._boot_up()

    def _commission(
        self,
        counts_per_rev: int,
        heartbeat_ms: int,
        pdo_layout: Optional[Sequence[PdoMapping]],
        commissioning: Mapping[ObjectAddress, int],
    ) -> None:
        """Fill the saved values: encoder lines, heartbeat, PDO layout, the rest as given."""
        self.saved[ENCODER_PULSES] = counts_per_rev // 4
        if heartbeat_ms:
            self.saved[PRODUCER_HEARTBEAT_TIME] = int(heartbeat_ms)
        for mapping in pdo_layout or ():
            for w in _pdo_writes(mapping, self.node_id):
                self.saved[ObjectAddress(w.index, w.subindex)] = w.value
        for address, value in commissioning.items():
            self.saved[address] = value

    # ------------------------------------------------------------ lifecycle
    def boot(self) -> None:
        """Power-on: reset the device to its saved values, send boot-up, enter pre-operational."""
        with self._lock:
            self.model.power_on()
            self._power_on_values()
            self._boot_up()

    def close(self) -> None:
        """Stop the delay thread and detach from the network."""
        self._delayed.close()
        if self.node_id in self.network.nodes:
            del self.network[self.node_id]

    def _power_on_values(self) -> None:
        """Factory values, then the saved ones (data store and model parameters)."""
        self.node.data_store.clear()
        self._apply_saved(lambda address: True)
        self._reload_pdos()
        self._reload_consumers()
        self._reload_heartbeat()

    def _apply_saved(self, which: Callable[[ObjectAddress], bool]) -> None:
        for address, value in self.saved.items():
            if not which(address):
                continue
            field = _PARAMETERS.get(address)
            if field is not None and isinstance(value, int):
                setattr(self.model.params, field, value)
            elif address == MODES_OF_OPERATION and isinstance(value, int):
                self.model.mode = value
            elif isinstance(value, bytes):
                self.node.data_store.setdefault(address.index, {})[address.subindex] = value
            else:
                self._store(address.index, address.subindex, value)

    def _reset_communication_store(self) -> None:
        """NMT reset communication: the communication profile back to its power-on values."""
        store = self.node.data_store
        for index in list(store):
            if index in COMMUNICATION_PROFILE_AREA:
                del store[index]
        self._apply_saved(lambda address: address.index in COMMUNICATION_PROFILE_AREA)
        self._reload_pdos()
        self._reload_consumers()
        self._reload_heartbeat()

    def _boot_up(self) -> None:
        self.nmt_state = NmtState.BOOTUP
        self._transmit(HEARTBEAT_BASE + self.node_id, bytes((NmtState.BOOTUP,)))
        self.nmt_state = NmtState.PRE_OPERATIONAL
        self._hb_elapsed = 0.0

    # --------------------------------------------------------- fault injection
    def set_silent(self, silent: bool = True) -> None:
        """Stop (or resume) answering: no SDO/NMT/PDO handling, no frames out."""
        with self._lock:
            self._silent = bool(silent)

    def _mode_display(self) -> int:
        shown = self._mode_shown
        if shown is not None and self.time < shown[1]:
            return shown[0]
        return int(self.model.mode)

    def delay_mode_switch(self, seconds: float) -> None:
        """0x6061 shows a mode written to 0x6060 only ``seconds`` (drive time) later; 0 = at once.

        Raises:
            ValueError: If ``seconds`` is negative.
        """
        if seconds < 0:
            raise ValueError("delay must be >= 0")
        with self._lock:
            self._mode_delay = float(seconds)

    def ignore_mode_writes(self, ignore: bool = True) -> None:
        """Acknowledge 0x6060 writes without changing the mode (0x6061 keeps the old one)."""
        with self._lock:
            self._ignore_mode = bool(ignore)

    def refuse_sdo(
        self,
        index: int,
        subindex: Optional[int] = None,
        abort_code: int = ABORT_DEVICE_STATE,
        *,
        reads: bool = True,
        writes: bool = True,
        count: Optional[int] = None,
    ) -> None:
        """Abort SDO access to ``index`` (``subindex`` or all) with ``abort_code``.

        Args:
            index: Object index.
            subindex: Sub-index; ``None`` refuses every sub-index of ``index``.
            abort_code: The abort code to answer (default: device state).
            reads: Refuse uploads.
            writes: Refuse downloads.
            count: Refuse this many accesses, then accept again; ``None`` = always.
        """
        with self._lock:
            self._refusals.append(SdoRefusal(index, subindex, abort_code, reads, writes, count))

    def inject_emcy(
        self,
        code: int,
        register: int = int(ErrorRegisterBit.GENERIC),
        data: bytes = b"",
        *,
        fault: bool = True,
    ) -> None:
        """Send EMCY ``code``; with ``fault`` the drive also runs its fault reaction.

        Args:
            code: EMCY error code.
            register: Error register bits sent (and, with ``fault``, set).
            data: Manufacturer bytes (at most 5 are sent).
            fault: Fault (as the device does) rather than only send the frame.
        """
        with self._lock:
            if fault:
                self.model.raise_fault(code, register, data)
            else:
                self._send_emcy(code, register, data)

    def inject_stop(self, kind: str) -> None:
        """Leave Operation enabled without an EMCY (:meth:`.drive_model.Epos2Model.external_stop`).

        Raises:
            ValueError: an unknown ``kind``, or the drive is not enabled.
        """
        with self._lock:
            self.model.external_stop(kind)

    def delay_frames(self, seconds: float) -> None:
        """Hold every frame this drive sends for ``seconds`` (real time); 0 = off.

        Raises:
            ValueError: If ``seconds`` is negative.
        """
        if seconds < 0:
            raise ValueError("delay must be >= 0")
        with self._lock:
            self._delay = float(seconds)

    def set_homing_features(self, features: HomingFeatures) -> None:
        """Replace what the axis can be homed on (e.g. take the home switch away)."""
        with self._lock:
            self.model.homing_features = features

    def set_jammed(self, jammed: bool = True) -> None:
        """Block (or free) the axis: the actual position stops following the demand."""
        with self._lock:
            self.model.jammed = bool(jammed)

    # ------------------------------------------------------------------- time
    def step(self, dt: float) -> None:
        """Advance the drive by ``dt`` seconds: motion, heartbeats, TPDOs."""
        with self._lock:
            self.time += dt
            self.model.step(dt)
            period_ms = self._heartbeat_ms
            if period_ms and self.nmt_state is not NmtState.BOOTUP:
                self._hb_elapsed += dt
                if self._hb_elapsed + 1e-9 >= period_ms / 1000.0:
                    self._hb_elapsed = 0.0
                    self._transmit(HEARTBEAT_BASE + self.node_id, bytes((int(self.nmt_state),)))
            self._watch_consumers()
            self._service_tpdos()

    # ------------------------------------------------------------ frame input
    def _on_sdo_request(self, can_id: int, data: bytearray, timestamp: float) -> None:
        with self._lock:
            if self._silent or self.nmt_state is NmtState.STOPPED:
                return
            self.model.frame_time = timestamp
            self.node.sdo.on_request(can_id, data, timestamp)
            self._service_tpdos()

    def _on_nmt(self, can_id: int, data: bytearray, timestamp: float) -> None:
        if len(data) < 2:
            return
        command, target = data[0], data[1]
        with self._lock:
            if self._silent or target not in (0, self.node_id):
                return
            if command == NmtCommand.START:
                self.nmt_state = NmtState.OPERATIONAL
                self._tpdo_last.clear()
                self._service_tpdos()
            elif command == NmtCommand.STOP:
                self.nmt_state = NmtState.STOPPED
            elif command == NmtCommand.ENTER_PRE_OPERATIONAL:
                self.nmt_state = NmtState.PRE_OPERATIONAL
            elif command == NmtCommand.RESET_NODE:
                self.boot()
            elif command == NmtCommand.RESET_COMMUNICATION:
                self._reset_communication_store()
                self._boot_up()

    def _on_sync(self, can_id: int, data: bytearray, timestamp: float) -> None:
        with self._lock:
            if self._silent or self.nmt_state is not NmtState.OPERATIONAL:
                return
            self.model.frame_time = timestamp  # what the synchronous RPDOs act on
            for number, payload in sorted(self._rpdo_sync_buffer.items()):
                cfg = self._rpdo_cfg.get(number)
                if cfg is not None:
                    self._apply_rpdo(cfg, payload)
            self._rpdo_sync_buffer.clear()
            for number, cfg in self._tpdo_cfg.items():
                if not cfg.valid or not cfg.entries:
                    continue
                if cfg.trans_type in TRANS_TYPE_SYNC_CYCLIC:
                    count = self._tpdo_sync_count.get(number, 0) + 1
                    if count >= cfg.trans_type:
                        count = 0
                        self._send_tpdo(number, cfg, self._tpdo_payload(cfg))
                    self._tpdo_sync_count[number] = count
                elif cfg.trans_type == TRANS_TYPE_SYNC_ACYCLIC:
                    payload = self._tpdo_payload(cfg)
                    last = self._tpdo_last.get(number)
                    if last is None or last[0] != payload:
                        self._send_tpdo(number, cfg, payload)

    def _on_rpdo(self, can_id: int, data: bytearray, timestamp: float) -> None:
        with self._lock:
            if self._silent or self.nmt_state is not NmtState.OPERATIONAL:
                return
            number = self._rpdo_subscriptions.get(can_id)
            cfg = self._rpdo_cfg.get(number) if number is not None else None
            if cfg is None or not cfg.valid:
                return
            self.model.frame_time = timestamp
            needed = sum(bits for _, _, bits in cfg.entries) // 8
            if len(data) < needed:
                self.model.raise_fault(
                    EmcyCode.CAN_PDO_LENGTH, int(ErrorRegisterBit.COMMUNICATION)
                )
                return
            if cfg.trans_type in TRANS_TYPE_SYNCHRONOUS:
                self._rpdo_sync_buffer[cfg.number] = bytes(data)
                return
            self._apply_rpdo(cfg, bytes(data))
            self._service_tpdos()

    def _on_consumed_heartbeat(self, can_id: int, data: bytearray, timestamp: float) -> None:
        with self._lock:
            consumer = self._consumers.get(can_id - HEARTBEAT_BASE)
            if consumer is not None and not self._silent:
                consumer.last = self.time

    def _apply_rpdo(self, cfg: _PdoConfig, data: bytes) -> None:
        offset = 0
        for index, subindex, bits in cfg.entries:
            n = bits // 8
            chunk = data[offset : offset + n]
            offset += n
            try:
                obj = self.node._lookup(index, subindex)
                code = abort_code_for_write(index, subindex, chunk, self.node_id)
                if code is not None:
                    raise SdoAbortedError(code)
                self._write_object(obj, chunk)
            except (SdoAbortedError, ValueError) as exc:
                logger.warning(
                    "node %d: RPDO%d write to 0x%04X:%02X refused: %s",
                    self.node_id,
                    cfg.number,
                    index,
                    subindex,
                    exc,
                )

    # ----------------------------------------------------------- frame output
    def _send_now(self, cob_id: int, data: bytes) -> None:
        self.network.send_message(cob_id, data)

    def _transmit(self, cob_id: int, data: bytes) -> None:
        if self._silent:
            return
        if self._delay > 0.0:
            self._delayed.submit(time.monotonic() + self._delay, cob_id, bytes(data))
        else:
            self._send_now(cob_id, bytes(data))

    def _on_model_emcy(self, code: int, register: int, data: bytes) -> None:
        self._send_emcy(code, register, data)

    def _send_emcy(self, code: int, register: int, data: bytes) -> None:
        if self.nmt_state not in (NmtState.PRE_OPERATIONAL, NmtState.OPERATIONAL):
            return
        cob = self._int(COB_ID_EMCY.index, COB_ID_EMCY.subindex)
        if cob & COB_ID_INVALID:
            return
        self._transmit(
            cob & COB_ID_MASK if cob else EMCY_BASE + self.node_id,
            encode_emcy(code, register, data[:5]),
        )

    # --------------------------------------------------------- object access
    def _check_refusal(self, index: int, subindex: int, write: bool) -> None:
        for refusal in self._refusals:
            if refusal.matches(index, subindex, write):
                if refusal.remaining is not None:
                    refusal.remaining -= 1
                    if refusal.remaining <= 0:
                        self._refusals.remove(refusal)
                raise SdoAbortedError(refusal.abort_code)

    def _default(self, index: int, subindex: int) -> int:
        default = self.node._lookup(index, subindex).default
        return default if isinstance(default, int) else 0

    def _int(self, index: int, subindex: int) -> int:
        """The stored value of ``index:subindex`` (its power-on value if never written)."""
        obj = self.node._lookup(index, subindex)
        stored = self.node.data_store.get(obj.index, {}).get(obj.subindex)
        if stored is not None:
            return int(obj.decode_raw(stored))
        return self._default(index, subindex)

    def _store(self, index: int, subindex: int, value: int) -> None:
        """Store ``value`` for ``index:subindex``, encoded with the dictionary's type."""
        obj = self.node._lookup(index, subindex)
        assert obj.data_type is not None, obj  # every object of the dictionary has a type
        packed = obj.STRUCT_TYPES[obj.data_type].pack(value)
        self.node.data_store.setdefault(index, {})[subindex] = packed

    @staticmethod
    def _encode(obj: ODVariable, value: Union[int, bytes, str, None]) -> bytes:
        if isinstance(value, bytes):
            return value
        if value is None:
            return b""
        return bytes(obj.encode_raw(value))

    def _read_object(self, obj: ODVariable) -> Union[int, bytes, str, None]:
        address = ObjectAddress(obj.index, obj.subindex)
        m = self.model
        dynamic = self._dynamic.get(address)
        if dynamic is not None:
            return int(dynamic())
        if obj.index == ERROR_HISTORY_COUNT.index:
            k = obj.subindex - 1
            return m.error_history[k] if k < len(m.error_history) else 0
        if address in _PARAMETERS:
            return int(getattr(m.params, _PARAMETERS[address]))
        if obj.data_type in cod.NUMBER_TYPES:
            return self._int(obj.index, obj.subindex)
        stored = self.node.data_store.get(obj.index, {}).get(obj.subindex)
        return bytes(stored) if stored is not None else obj.default

    def _write_object(self, obj: ODVariable, data: bytes) -> None:
        """Apply a write (from SDO or RPDO) of ``data`` to ``obj`` (already range-checked)."""
        index, sub = obj.index, obj.subindex
        address = ObjectAddress(index, sub)
        m = self.model
        if index == INTERPOLATION_DATA_RECORD.index:
            if len(data) != RECORD_SIZE:
                raise SdoAbortedError(ABORT_LENGTH_MISMATCH)
            if not m.push_record(data):
                raise SdoAbortedError(ABORT_DEVICE_STATE)
            return
        if obj.data_type not in cod.NUMBER_TYPES:
            self.node.data_store.setdefault(index, {})[sub] = bytes(data)
            return
        value = int(obj.decode_raw(data))
        try:
            if index == CONTROLWORD.index:
                m.write_controlword(value)
            elif index == MODES_OF_OPERATION.index:
                if not self._ignore_mode:
                    if self._mode_delay > 0.0:
                        self._mode_shown = (int(m.mode), self.time + self._mode_delay)
                    m.write_mode(value)
                return
            elif address == IP_BUFFER_CLEAR:
                m.clear_buffer(value)
                return
            elif index == ERROR_HISTORY_COUNT.index:
                if value != 0:
                    raise SdoAbortedError(SDO_ABORT_VALUE_RANGE)
                m.clear_error_history()
                return
            elif address == STORE_ALL_PARAMETERS:
                if value != SAVE_SIGNATURE:
                    raise SdoAbortedError(ABORT_CANNOT_STORE)
                self._save_all()
                return
            elif address in (RESTORE_ALL_DEFAULTS, RESTORE_FACTORY_DEFAULTS, RESTORE_PDO_COB_IDS):
                if value != LOAD_SIGNATURE:
                    raise SdoAbortedError(ABORT_CANNOT_STORE)
                self._restore_defaults(pdo_cob_ids_only=address == RESTORE_PDO_COB_IDS)
                return
            elif address == HOMING_METHOD and value not in EPOS2_HOMING_METHODS:
                raise SdoAbortedError(SDO_ABORT_VALUE_RANGE)
            elif address in _PARAMETERS:
                setattr(m.params, _PARAMETERS[address], value)
                return
            elif index == CONSUMER_HEARTBEAT_TIME.index:
                self._check_consumer_write(sub, value)
            elif index in PDO_PARAMETER_AREA:
                self._check_pdo_write(index, sub, value)
        except ValueError:
            raise SdoAbortedError(SDO_ABORT_VALUE_RANGE) from None
        self.node.data_store.setdefault(index, {})[sub] = bytes(data)
        if index in PDO_PARAMETER_AREA:
            self._reload_pdos()
        elif index == CONSUMER_HEARTBEAT_TIME.index:
            self._reload_consumers()
        elif index == PRODUCER_HEARTBEAT_TIME.index:
            self._reload_heartbeat()

    # --------------------------------------------------------- store / restore
    def _save_all(self) -> None:
        """0x1010:01 = "save": every writable value becomes a power-on value."""
        for index, subs in self.node.data_store.items():
            for sub, raw in subs.items():
                obj = self.node._lookup(index, sub)
                if not obj.writable or index == CONTROLWORD.index:
                    continue
                address = ObjectAddress(index, sub)
                self.saved[address] = (
                    int(obj.decode_raw(raw)) if obj.data_type in cod.NUMBER_TYPES else bytes(raw)
                )
        for address, field in MODEL_PARAMETERS:
            self.saved[address] = int(getattr(self.model.params, field))
        self.saved[MODES_OF_OPERATION] = int(self.model.mode)

    def _restore_defaults(self, pdo_cob_ids_only: bool) -> None:
        """0x1011 = "load": the factory values return at the next reset (CiA 301)."""
        if pdo_cob_ids_only:
            for address in list(self.saved):
                is_pdo_comm = address.index in range(RPDO_COMM_BASE, RPDO_COMM_BASE + PDO_COUNT)
                is_pdo_comm |= address.index in range(TPDO_COMM_BASE, TPDO_COMM_BASE + PDO_COUNT)
                if is_pdo_comm and address.subindex == PDO_COB_ID_SUB:
                    del self.saved[address]
            return
        encoder = self.saved.get(ENCODER_PULSES)
        self.saved.clear()
        if encoder is not None:  # the encoder on the motor does not change with a restore
            self.saved[ENCODER_PULSES] = encoder

    def _reload_heartbeat(self) -> None:
        """The producer heartbeat time 0x1017, kept at hand for :meth:`step`."""
        address = PRODUCER_HEARTBEAT_TIME
        self._heartbeat_ms = self._int(address.index, address.subindex)

    # ---------------------------------------------------------- heartbeat consumer
    def _check_consumer_write(self, sub: int, value: int) -> None:
        node = (value >> 16) & 0x7F
        if not value & 0xFFFF or not node:
            return
        for other in range(1, CONSUMER_HEARTBEAT_ENTRIES + 1):
            if other == sub:
                continue
            current = self._int(CONSUMER_HEARTBEAT_TIME.index, other)
            if current & 0xFFFF and (current >> 16) & 0x7F == node:
                raise SdoAbortedError(ABORT_PARAMETER_INCOMPATIBLE)

    def _reload_consumers(self) -> None:
        """Watch the nodes 0x1016 names (monitoring starts with their first heartbeat)."""
        watched: Dict[int, _Consumer] = {}
        for sub in range(1, CONSUMER_HEARTBEAT_ENTRIES + 1):
            value = self._int(CONSUMER_HEARTBEAT_TIME.index, sub)
            node, ms = (value >> 16) & 0x7F, value & 0xFFFF
            if node and ms:
                watched[node] = _Consumer(node, ms / 1000.0)
        self._unsubscribe_consumers()
        self._consumers = watched
        if self.node.has_network():
            for node in watched:
                self.network.subscribe(HEARTBEAT_BASE + node, self._on_consumed_heartbeat)
                self._consumer_subscriptions.append(HEARTBEAT_BASE + node)

    def _unsubscribe_consumers(self) -> None:
        for cob_id in self._consumer_subscriptions:
            try:
                self.network.unsubscribe(cob_id, self._on_consumed_heartbeat)
            except (KeyError, ValueError):
                pass
        self._consumer_subscriptions = []

    def _watch_consumers(self) -> None:
        """A consumer heartbeat time passed without a heartbeat: EMCY 0x8130, fault reaction."""
        if self.nmt_state is NmtState.BOOTUP:
            return
        for consumer in self._consumers.values():
            if consumer.last is None or self.time - consumer.last <= consumer.timeout:
                continue
            consumer.last = None  # watch again from the next heartbeat
            self.heartbeat_events += 1
            logger.warning(
                "node %d: no heartbeat of node %d for %.3f s: heartbeat consumer timeout",
                self.node_id,
                consumer.node_id,
                consumer.timeout,
            )
            self.model.raise_fault(
                EmcyCode.CAN_LIFE_GUARD,
                int(ErrorRegisterBit.GENERIC | ErrorRegisterBit.COMMUNICATION),
                consumer.node_id.to_bytes(1, "little"),
            )

    # ------------------------------------------------------------------- PDOs
    @staticmethod
    def _pdo_indices(kind: str, number: int) -> Tuple[int, int]:
        """(communication, mapping) parameter index of PDO ``number`` of ``kind``."""
        if kind == "rpdo":
            return RPDO_COMM_BASE + number - 1, RPDO_MAPPING_BASE + number - 1
        return TPDO_COMM_BASE + number - 1, TPDO_MAPPING_BASE + number - 1

    @staticmethod
    def _pdo_kind(index: int) -> Tuple[str, str, int]:
        """(``rpdo``/``tpdo``, ``comm``/``map``, number) of a PDO parameter index."""
        for base, kind, part in (
            (RPDO_COMM_BASE, "rpdo", "comm"),
            (RPDO_MAPPING_BASE, "rpdo", "map"),
            (TPDO_COMM_BASE, "tpdo", "comm"),
            (TPDO_MAPPING_BASE, "tpdo", "map"),
        ):
            if base <= index < base + PDO_COUNT:
                return kind, part, index - base + 1
        raise SdoAbortedError(SDO_ABORT_OBJECT_DOES_NOT_EXIST)

    def _check_pdo_write(self, index: int, sub: int, value: int) -> None:
        kind, part, number = self._pdo_kind(index)
        comm_index, map_index = self._pdo_indices(kind, number)
        current_cob = self._int(comm_index, PDO_COB_ID_SUB)
        valid = not current_cob & PDO_INVALID
        if part == "comm":
            if sub == PDO_COB_ID_SUB:
                new_valid = not value & PDO_INVALID
                if valid and new_valid and (value & COB_ID_MASK) != (current_cob & COB_ID_MASK):
                    raise SdoAbortedError(SDO_ABORT_VALUE_RANGE)
            elif sub == PDO_TRANSMISSION_TYPE_SUB:
                allowed = set(TRANS_TYPE_SYNCHRONOUS) | set(
                    TRANS_TYPE_EVENT_DRIVEN
                    if kind == "rpdo"
                    else TRANS_TYPE_RTR_ONLY + TRANS_TYPE_EVENT_DRIVEN
                )
                if value not in allowed:
                    raise SdoAbortedError(SDO_ABORT_VALUE_RANGE)
            return
        # mapping parameter
        if valid:
            raise SdoAbortedError(ABORT_PARAMETER_INCOMPATIBLE)
        if sub == PDO_ENTRY_COUNT_SUB:
            if value > PDO_MAX_ENTRIES:
                raise SdoAbortedError(SDO_ABORT_VALUE_TOO_HIGH)
            total = 0
            for k in range(1, value + 1):
                _, _, bits = parse_mapping_word(self._int(map_index, k))
                total += bits
            if total > PDO_MAX_BITS:
                raise SdoAbortedError(ABORT_PDO_LENGTH)
            return
        if self._int(map_index, PDO_ENTRY_COUNT_SUB) != 0:
            raise SdoAbortedError(ABORT_PARAMETER_INCOMPATIBLE)
        if value == 0:
            return
        obj_index, obj_sub, bits = parse_mapping_word(value)
        target = self.node._lookup(obj_index, obj_sub)
        if not target.pdo_mappable:
            raise SdoAbortedError(ABORT_NOT_MAPPABLE)
        if kind == "rpdo" and not target.writable or kind == "tpdo" and not target.readable:
            raise SdoAbortedError(ABORT_NOT_MAPPABLE)
        if bits != len(target):
            raise SdoAbortedError(ABORT_PARAMETER_INCOMPATIBLE)

    def _read_pdo_config(self, kind: str, number: int) -> _PdoConfig:
        comm, mapping = self._pdo_indices(kind, number)
        cob = self._int(comm, PDO_COB_ID_SUB)
        entries = tuple(
            parse_mapping_word(self._int(mapping, k))
            for k in range(1, self._int(mapping, PDO_ENTRY_COUNT_SUB) + 1)
        )
        tpdo = kind == "tpdo"
        return _PdoConfig(
            number=number,
            cob_id=cob & COB_ID_MASK,
            valid=not cob & PDO_INVALID,
            trans_type=self._int(comm, PDO_TRANSMISSION_TYPE_SUB),
            inhibit_100us=self._int(comm, PDO_INHIBIT_TIME_SUB) if tpdo else 0,
            entries=tuple(e for e in entries if e[0]),
        )

    def _reload_pdos(self) -> None:
        self._rpdo_cfg = {n: self._read_pdo_config("rpdo", n) for n in range(1, PDO_COUNT + 1)}
        self._tpdo_cfg = {n: self._read_pdo_config("tpdo", n) for n in range(1, PDO_COUNT + 1)}
        self._tpdo_sync_count.clear()
        self._unsubscribe_rpdos()
        if self.node.has_network():
            for number, cfg in self._rpdo_cfg.items():
                if cfg.valid and cfg.entries:
                    self.network.subscribe(cfg.cob_id, self._on_rpdo)
                    self._rpdo_subscriptions[cfg.cob_id] = number

    def _unsubscribe_rpdos(self) -> None:
        for cob_id in list(self._rpdo_subscriptions):
            try:
                self.network.unsubscribe(cob_id, self._on_rpdo)
            except (KeyError, ValueError):
                pass
        self._rpdo_subscriptions.clear()

    def _tpdo_payload(self, cfg: _PdoConfig) -> bytes:
        out = bytearray()
        for index, subindex, bits in cfg.entries:
            obj = self.node._lookup(index, subindex)
            out += self._encode(obj, self._read_object(obj))[: bits // 8]
        return bytes(out)

    def _send_tpdo(self, number: int, cfg: _PdoConfig, payload: bytes) -> None:
        self._tpdo_last[number] = (payload, self.time)
        self._transmit(cfg.cob_id, payload)

    def _service_tpdos(self) -> None:
        """Event-driven TPDOs (254/255): sent when a mapped value changed, inhibit time kept."""
        if self._silent or self.nmt_state is not NmtState.OPERATIONAL:
            return
        for number, cfg in self._tpdo_cfg.items():
            if not cfg.valid or not cfg.entries or cfg.trans_type not in TRANS_TYPE_EVENT_DRIVEN:
                continue
            last = self._tpdo_last.get(number)
            if last is not None and self.time - last[1] + 1e-9 < cfg.inhibit_100us * 1e-4:
                continue  # inhibited: a change goes out once the inhibit time is over
            payload = self._tpdo_payload(cfg)
            if last is None or payload != last[0]:
                self._send_tpdo(number, cfg, payload)


class SimClock:
    """Steps a set of :class:`SimDrive` in real time from a background thread.

    A real drive runs in real time whatever the host does, so the clock does not lose time
    when its thread is held up (a loaded machine, the GIL): at every look at the wall clock it
    steps the drives until the simulated time is the wall time again, one step of ``dt`` when
    on time and one step per slice of at most ``max_catch_up`` simulated time when behind.
    A lag never accumulates: a clock that caught up only part of it per look would fall
    further behind at every look on a starved host, and the drives would consume their
    FIFOs late by as much (observed: 0.6 s behind after a 1 s stream). Nor may a catch-up
    cost CPU in proportion to the lag: stepping seven drives in 1 ms steps took more of the
    driver process's GIL than the clock's thread got during a stream, and the drives ran at
    0.5 to 0.7 times real time (2026-12-16: up to 1 s behind, the trajectory server's feedback
    40 mm off the plan). A slice is one step: the models integrate a step of any length
    exactly (segment ends included). Between two slices it gives the other threads a moment,
    so the frames that arrived meanwhile (the receive thread's) reach the drives before they
    are stepped past the frames' time. Only a gap longer than :data:`RESYNC_AFTER` (a
    suspended process) is skipped.

    Args:
        drives: The drives to step together (anything with ``step(dt)``).
        dt: Step size in seconds.
        max_catch_up: Most simulated time stepped without a pause for the other threads, s.
        fine_steps: also catch up in steps of ``dt`` (a slice is then several steps), for a
            probe that compares the drives at every step's end with what is due then (the
            driver benchmark's knot check); it costs CPU in proportion to the lag.

    Attributes:
        max_lag: The largest lag behind the wall time seen, s.

    Raises:
        ValueError: If ``dt`` is not positive or ``max_catch_up`` is below it.
    """

    #: A lag longer than this (s) is not caught up but skipped.
    RESYNC_AFTER = 1.0
    #: Pause (s) between two slices of a catch-up, for the receive threads.
    SLICE_PAUSE = 0.0002

    def __init__(
        self,
        drives: Sequence[SimDrive],
        dt: float = 0.001,
        max_catch_up: float = 0.01,
        fine_steps: bool = False,
    ):
        if dt <= 0 or max_catch_up < dt:
            raise ValueError("dt must be > 0 and max_catch_up >= dt")
        self.drives = list(drives)
        self.dt = dt
        self.max_catch_up = max_catch_up
        self.fine_steps = fine_steps
        self.max_lag = 0.0
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None

    def start(self) -> SimClock:
        """Start stepping (returns self).

        Raises:
            RuntimeError: If the clock is already running.
        """
        if self._thread is not None:
            raise RuntimeError("SimClock already running")
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="sim-clock", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop stepping and wait for the thread."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None

    def __enter__(self) -> SimClock:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _run(self) -> None:
        next_tick = time.monotonic()
        max_steps = max(1, int(round(self.max_catch_up / self.dt)))
        while not self._stop.is_set():
            lag = time.monotonic() - next_tick
            self.max_lag = max(self.max_lag, lag)
            if lag > self.RESYNC_AFTER:
                next_tick = time.monotonic()  # suspended: do not replay the gap
                continue
            steps = max(1, int(lag / self.dt) + 1)
            while steps > 0 and not self._stop.is_set():
                chunk = min(steps, max_steps)
                # one step over the slice (the models integrate any step exactly, segment
                # ends included, and a step costs the same whatever its length), unless
                # fine steps are asked for
                n, h = (chunk, self.dt) if self.fine_steps else (1, chunk * self.dt)
                for _ in range(n):
                    for drive in self.drives:
                        drive.step(h)
                next_tick += chunk * self.dt
                steps -= chunk
                if steps > 0:
                    time.sleep(self.SLICE_PAUSE)  # frames received meanwhile go in first
            delay = next_tick - time.monotonic()
            if delay > 0:
                self._stop.wait(delay)

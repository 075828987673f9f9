"""One EPOS2's object dictionary, read from the DCF of a real drive, and the named objects.

:func:`build_epos2_od` reads the DCF (:func:`.epos2_facts.load_dcf`, ``canopen.import_od``):
every object and sub-index a real EPOS2 24/2 has, and nothing else, with the drive's data
types, access, PDO mapping flags and ranges. The same dictionary serves the driver side
(``canopen.RemoteNode``: SDO/PDO type information; an object the drive does not have is not
even addressable) and the simulator (``canopen.LocalNode``, as the device's data store), so
both agree on every type and access right.

The defaults are the drive's power-on values after a factory reset (the DCF's DefaultValue,
else the value the DCF read from its drive, e.g. the identity), so the PDOs start with the
factory mapping (RPDO1 = controlword, TPDO1 = statusword, TPDO2..4 invalid). A simulated
drive that was commissioned with another layout stores that layout as its saved values
(:mod:`epos2_sim.sim_drive`); ``pdo_defaults`` replaces the PDO defaults here instead, for a
master that wants canopen's PDO objects to know a layout without reading it from the drive.

Besides the dictionary this module names every object the driver and the simulator address
(:class:`ObjectAddress` constants such as :data:`STATUSWORD`), the PDO parameter records and
their sub-indices (sub 3, the inhibit time, is the last one of a TPDO: the EPOS2 has no event
timer), and the CiA 301 transmission types.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Protocol, Sequence, Tuple, Union

from canopen.objectdictionary import ObjectDictionary, ODVariable

from .epos2_facts import load_dcf

__all__ = [
    "ObjectAddress",
    "PdoDefaults",
    "MAXON_VENDOR_ID",
    "FIFO_CAPACITY",
    "ERROR_HISTORY_DEPTH",
    "CONSUMER_HEARTBEAT_ENTRIES",
    "DEVICE_TYPE",
    "ERROR_REGISTER",
    "ERROR_HISTORY_COUNT",
    "COB_ID_SYNC",
    "MANUFACTURER_DEVICE_NAME",
    "STORE_ALL_PARAMETERS",
    "RESTORE_ALL_DEFAULTS",
    "RESTORE_FACTORY_DEFAULTS",
    "RESTORE_PDO_COB_IDS",
    "COB_ID_EMCY",
    "CONSUMER_HEARTBEAT_TIME",
    "PRODUCER_HEARTBEAT_TIME",
    "IDENTITY_VENDOR_ID",
    "IDENTITY_PRODUCT_CODE",
    "IDENTITY_REVISION",
    "IDENTITY_SERIAL",
    "SOFTWARE_VERSION",
    "HARDWARE_VERSION",
    "MISCELLANEOUS_CONFIGURATION",
    "ENCODER_PULSES",
    "POSITION_SENSOR_TYPE",
    "POSITION_SENSOR_POLARITY",
    "ABORT_CONNECTION_OPTION",
    "CONTROLWORD",
    "STATUSWORD",
    "SHUTDOWN_OPTION",
    "FAULT_REACTION_OPTION",
    "MODES_OF_OPERATION",
    "MODES_OF_OPERATION_DISPLAY",
    "POSITION_DEMAND_VALUE",
    "POSITION_ACTUAL_VALUE",
    "MAX_FOLLOWING_ERROR",
    "VELOCITY_SENSOR_ACTUAL",
    "VELOCITY_DEMAND_VALUE",
    "VELOCITY_ACTUAL_VALUE",
    "CURRENT_ACTUAL_VALUE",
    "TARGET_POSITION",
    "HOME_OFFSET",
    "HOMING_METHOD",
    "HOMING_SPEED_SWITCH",
    "HOMING_SPEED_ZERO",
    "HOMING_ACCELERATION",
    "HOMING_CURRENT_THRESHOLD",
    "HOME_POSITION",
    "MIN_POSITION_LIMIT",
    "MAX_POSITION_LIMIT",
    "MAX_PROFILE_VELOCITY",
    "PROFILE_VELOCITY",
    "PROFILE_ACCELERATION",
    "PROFILE_DECELERATION",
    "QUICK_STOP_DECELERATION",
    "MOTION_PROFILE_TYPE",
    "POSITION_NOTATION",
    "POSITION_DIMENSION",
    "VELOCITY_NOTATION",
    "VELOCITY_DIMENSION",
    "ACCELERATION_NOTATION",
    "ACCELERATION_DIMENSION",
    "INTERPOLATION_SUB_MODE",
    "MAX_ACCELERATION",
    "MOTOR_MAX_SPEED",
    "SUPPORTED_DRIVE_MODES",
    "INCREMENTAL_ENCODER_COUNTER",
    "VELOCITY_ACTUAL_AVERAGED",
    "CURRENT_ACTUAL_AVERAGED",
    "FOLLOWING_ERROR_ACTUAL",
    "INTERPOLATION_DATA_RECORD",
    "INTERPOLATION_BUFFER_STATUS",
    "INTERPOLATION_UNDERFLOW_WARNING",
    "INTERPOLATION_OVERFLOW_WARNING",
    "IP_MAX_BUFFER_SIZE",
    "IP_ACTUAL_BUFFER_SIZE",
    "IP_BUFFER_ORGANISATION",
    "IP_BUFFER_POSITION",
    "IP_SIZE_OF_DATA_RECORD",
    "IP_BUFFER_CLEAR",
    "COMMUNICATION_PROFILE_AREA",
    "PDO_PARAMETER_AREA",
    "RPDO_COMM_BASE",
    "RPDO_MAPPING_BASE",
    "TPDO_COMM_BASE",
    "TPDO_MAPPING_BASE",
    "PDO_COUNT",
    "PDO_MAX_ENTRIES",
    "PDO_MAX_BITS",
    "PDO_COB_ID_SUB",
    "PDO_TRANSMISSION_TYPE_SUB",
    "PDO_INHIBIT_TIME_SUB",
    "PDO_ENTRY_COUNT_SUB",
    "TRANS_TYPE_SYNCHRONOUS",
    "TRANS_TYPE_SYNC_ACYCLIC",
    "TRANS_TYPE_SYNC_CYCLIC",
    "TRANS_TYPE_RTR_ONLY",
    "TRANS_TYPE_EVENT_DRIVEN",
    "TRANS_TYPE_EVENT",
    "build_epos2_od",
]


@dataclass(frozen=True)
class ObjectAddress:
    """An object dictionary entry address ``index:subindex``.

    Attributes:
        index: Object index, 0x0000..0xFFFF.
        subindex: Sub-index, 0x00..0xFF (0 for a plain variable).
    """

    index: int
    subindex: int = 0

    def __str__(self) -> str:
        return f"0x{self.index:04X}:{self.subindex:02X}"


class PdoDefaults(Protocol):
    """What :func:`build_epos2_od` reads of a PDO's default configuration.

    :class:`.pdo_layout.PdoMapping` provides it (this module cannot import
    :mod:`.pdo_layout`, which names its objects with the addresses here).
    """

    @property
    def kind(self) -> str:
        """``"rpdo"`` or ``"tpdo"``."""

    @property
    def number(self) -> int:
        """PDO number, 1..:data:`PDO_COUNT`."""

    @property
    def trans_type(self) -> int:
        """Default transmission type (sub-index 2)."""

    @property
    def inhibit_time_100us(self) -> int:
        """Default TPDO inhibit time (sub-index 3), 100 us units."""

    def cob_id(self, node_id: int) -> int:
        """The valid COB-ID of this PDO for ``node_id``."""

    def mapping_words(self) -> Tuple[int, ...]:
        """The mapping words (sub-indices 1..n of the mapping record)."""


#: maxon motor ag CANopen vendor id (0x1018:01 of the DCF).
MAXON_VENDOR_ID = 0x000000FB
#: Length of the EPOS2 IPM FIFO in records ([AN IPM 2008] p. 8; 0x60C4:01 has no DCF value).
FIFO_CAPACITY = 64
#: Entries of the error history 0x1003 (sub-indices 1..5, newest first).
ERROR_HISTORY_DEPTH = 5
#: Entries of the consumer heartbeat time 0x1016 (sub-indices 1 and 2).
CONSUMER_HEARTBEAT_ENTRIES = 2

DEVICE_TYPE = ObjectAddress(0x1000)
ERROR_REGISTER = ObjectAddress(0x1001)
ERROR_HISTORY_COUNT = ObjectAddress(0x1003, 0)
COB_ID_SYNC = ObjectAddress(0x1005)
MANUFACTURER_DEVICE_NAME = ObjectAddress(0x1008)
STORE_ALL_PARAMETERS = ObjectAddress(0x1010, 1)
RESTORE_ALL_DEFAULTS = ObjectAddress(0x1011, 1)
RESTORE_FACTORY_DEFAULTS = ObjectAddress(0x1011, 4)
RESTORE_PDO_COB_IDS = ObjectAddress(0x1011, 5)
COB_ID_EMCY = ObjectAddress(0x1014)
#: Consumer heartbeat entry 1 (entry 2 is sub-index 2): node id << 16 | time in ms.
CONSUMER_HEARTBEAT_TIME = ObjectAddress(0x1016, 1)
PRODUCER_HEARTBEAT_TIME = ObjectAddress(0x1017)
IDENTITY_VENDOR_ID = ObjectAddress(0x1018, 1)
IDENTITY_PRODUCT_CODE = ObjectAddress(0x1018, 2)
IDENTITY_REVISION = ObjectAddress(0x1018, 3)
IDENTITY_SERIAL = ObjectAddress(0x1018, 4)
SOFTWARE_VERSION = ObjectAddress(0x2003, 1)
HARDWARE_VERSION = ObjectAddress(0x2003, 2)
MISCELLANEOUS_CONFIGURATION = ObjectAddress(0x2008)
INCREMENTAL_ENCODER_COUNTER = ObjectAddress(0x2020)
CURRENT_ACTUAL_AVERAGED = ObjectAddress(0x2027)
VELOCITY_ACTUAL_AVERAGED = ObjectAddress(0x2028)
FOLLOWING_ERROR_ACTUAL = ObjectAddress(0x20F4)
ENCODER_PULSES = ObjectAddress(0x2210, 1)
POSITION_SENSOR_TYPE = ObjectAddress(0x2210, 2)
POSITION_SENSOR_POLARITY = ObjectAddress(0x2210, 4)
ABORT_CONNECTION_OPTION = ObjectAddress(0x6007)
CONTROLWORD = ObjectAddress(0x6040)
STATUSWORD = ObjectAddress(0x6041)
SHUTDOWN_OPTION = ObjectAddress(0x605B)
FAULT_REACTION_OPTION = ObjectAddress(0x605E)
MODES_OF_OPERATION = ObjectAddress(0x6060)
MODES_OF_OPERATION_DISPLAY = ObjectAddress(0x6061)
POSITION_DEMAND_VALUE = ObjectAddress(0x6062)
POSITION_ACTUAL_VALUE = ObjectAddress(0x6064)
MAX_FOLLOWING_ERROR = ObjectAddress(0x6065)
VELOCITY_SENSOR_ACTUAL = ObjectAddress(0x6069)
VELOCITY_DEMAND_VALUE = ObjectAddress(0x606B)
VELOCITY_ACTUAL_VALUE = ObjectAddress(0x606C)
CURRENT_ACTUAL_VALUE = ObjectAddress(0x6078)
TARGET_POSITION = ObjectAddress(0x607A)
HOME_OFFSET = ObjectAddress(0x607C)
HOMING_METHOD = ObjectAddress(0x6098)
HOMING_SPEED_SWITCH = ObjectAddress(0x6099, 1)
HOMING_SPEED_ZERO = ObjectAddress(0x6099, 2)
HOMING_ACCELERATION = ObjectAddress(0x609A)
HOMING_CURRENT_THRESHOLD = ObjectAddress(0x2080)
HOME_POSITION = ObjectAddress(0x2081)
MIN_POSITION_LIMIT = ObjectAddress(0x607D, 1)
MAX_POSITION_LIMIT = ObjectAddress(0x607D, 2)
MAX_PROFILE_VELOCITY = ObjectAddress(0x607F)
PROFILE_VELOCITY = ObjectAddress(0x6081)
PROFILE_ACCELERATION = ObjectAddress(0x6083)
PROFILE_DECELERATION = ObjectAddress(0x6084)
QUICK_STOP_DECELERATION = ObjectAddress(0x6085)
MOTION_PROFILE_TYPE = ObjectAddress(0x6086)
POSITION_NOTATION = ObjectAddress(0x6089)
POSITION_DIMENSION = ObjectAddress(0x608A)
VELOCITY_NOTATION = ObjectAddress(0x608B)
VELOCITY_DIMENSION = ObjectAddress(0x608C)
ACCELERATION_NOTATION = ObjectAddress(0x608D)
ACCELERATION_DIMENSION = ObjectAddress(0x608E)
INTERPOLATION_SUB_MODE = ObjectAddress(0x60C0)
MAX_ACCELERATION = ObjectAddress(0x60C5)
MOTOR_MAX_SPEED = ObjectAddress(0x6410, 4)
SUPPORTED_DRIVE_MODES = ObjectAddress(0x6502)
INTERPOLATION_DATA_RECORD = ObjectAddress(0x20C1)
INTERPOLATION_BUFFER_STATUS = ObjectAddress(0x20C4, 1)
INTERPOLATION_UNDERFLOW_WARNING = ObjectAddress(0x20C4, 2)
INTERPOLATION_OVERFLOW_WARNING = ObjectAddress(0x20C4, 3)
IP_MAX_BUFFER_SIZE = ObjectAddress(0x60C4, 1)
IP_ACTUAL_BUFFER_SIZE = ObjectAddress(0x60C4, 2)
IP_BUFFER_ORGANISATION = ObjectAddress(0x60C4, 3)
IP_BUFFER_POSITION = ObjectAddress(0x60C4, 4)
IP_SIZE_OF_DATA_RECORD = ObjectAddress(0x60C4, 5)
IP_BUFFER_CLEAR = ObjectAddress(0x60C4, 6)

#: Communication / mapping parameter base indices (PDO n at base + n - 1).
RPDO_COMM_BASE = 0x1400
RPDO_MAPPING_BASE = 0x1600
TPDO_COMM_BASE = 0x1800
TPDO_MAPPING_BASE = 0x1A00
#: Indices of the CiA 301 communication profile.
COMMUNICATION_PROFILE_AREA = range(0x1000, 0x2000)
#: Indices of the PDO communication and mapping parameters (0x1400..0x1BFF).
PDO_PARAMETER_AREA = range(RPDO_COMM_BASE, TPDO_MAPPING_BASE + 0x200)
#: Number of RPDOs and of TPDOs of an EPOS2 (NrOfRXPDO = NrOfTXPDO = 4).
PDO_COUNT = 4
#: Mapping entries per PDO.
PDO_MAX_ENTRIES = 8
#: Mapped bits per PDO at most (8 data bytes).
PDO_MAX_BITS = 64
#: Sub-indices of a PDO communication parameter record (0x14xx: 0..2, 0x18xx: 0..3).
PDO_COB_ID_SUB = 1
PDO_TRANSMISSION_TYPE_SUB = 2
PDO_INHIBIT_TIME_SUB = 3  # TPDO only; there is no event timer (sub 5) on an EPOS2
#: Sub-index 0 of a PDO mapping parameter record (0x16xx / 0x1Axx): number of mapped objects.
PDO_ENTRY_COUNT_SUB = 0

#: Transmission types (0x14xx:02 / 0x18xx:02, CiA 301): synchronous (0 acyclic: on the
#: SYNC after a change; n = 1..240 every n-th SYNC), on remote request only (TPDO), event
#: driven (254 manufacturer specific, 255 device profile specific: a TPDO is sent when a
#: mapped value changes, at most once per inhibit time).
TRANS_TYPE_SYNCHRONOUS = range(0, 241)
TRANS_TYPE_SYNC_ACYCLIC = 0
TRANS_TYPE_SYNC_CYCLIC = range(1, 241)
TRANS_TYPE_RTR_ONLY = (252, 253)
TRANS_TYPE_EVENT_DRIVEN = (254, 255)
#: The event-driven type the driver uses on its RPDOs.
TRANS_TYPE_EVENT = 255


def _pdo_default_values(
    defaults: PdoDefaults, node_id: int
) -> Dict[Tuple[int, int], Union[int, str, None]]:
    """Default values of a PDO's communication and mapping records, by (index, sub)."""
    tpdo = defaults.kind == "tpdo"
    comm = (TPDO_COMM_BASE if tpdo else RPDO_COMM_BASE) + defaults.number - 1
    mapping = (TPDO_MAPPING_BASE if tpdo else RPDO_MAPPING_BASE) + defaults.number - 1
    words = defaults.mapping_words()
    values: Dict[Tuple[int, int], Union[int, str, None]] = {
        (comm, PDO_COB_ID_SUB): defaults.cob_id(node_id),
        (comm, PDO_TRANSMISSION_TYPE_SUB): defaults.trans_type,
        (mapping, PDO_ENTRY_COUNT_SUB): len(words),
    }
    if tpdo:
        values[(comm, PDO_INHIBIT_TIME_SUB)] = defaults.inhibit_time_100us
    for sub in range(1, PDO_MAX_ENTRIES + 1):
        values[(mapping, sub)] = words[sub - 1] if sub <= len(words) else 0
    return values


def build_epos2_od(node_id: int, pdo_defaults: Sequence[PdoDefaults] = ()) -> ObjectDictionary:
    """Build the object dictionary of an EPOS2 with node id ``node_id``.

    Every object of the EPOS2's DCF (plain variables, arrays and records with exactly the
    sub-indexes the drive has), with the factory power-on values as
    defaults; ``$NODEID`` values (COB-IDs, the node id) are resolved for ``node_id``.

    Args:
        node_id: CANopen node id, 1..127.
        pdo_defaults: PDOs whose defaults are another layout than the factory one (e.g.
            :data:`.pdo_layout.DRIVER_PDO_LAYOUT`); the others keep the factory mapping.

    Returns:
        The dictionary, with ``node_id`` set.

    Raises:
        ValueError: If ``node_id`` is out of range, or a PDO default names a PDO the drive
            does not have.
    """
    if isinstance(node_id, bool) or not isinstance(node_id, int) or not 1 <= node_id <= 127:
        raise ValueError(f"CANopen node id must be an integer 1..127, got {node_id!r}")
    overrides: Dict[Tuple[int, int], Union[int, str, None]] = {}
    for mapping in pdo_defaults:
        if not 1 <= mapping.number <= PDO_COUNT:
            raise ValueError(f"the EPOS2 has PDOs 1..{PDO_COUNT}, not {mapping.number}")
        overrides.update(_pdo_default_values(mapping, node_id))
    od = load_dcf(node_id)
    for obj in od.values():
        for var in [obj] if isinstance(obj, ODVariable) else obj.subindices.values():
            _apply_override(var, overrides)
    return od


_Values = Dict[Tuple[int, int], Union[int, str, None]]


def _set_default(var: ODVariable, value: Union[int, str, None]) -> None:
    # canopen annotates ``default`` as an int, but keeps strings for VISIBLE_STRING objects
    var.default = value  # type: ignore[assignment]


def _apply_override(var: ODVariable, overrides: _Values) -> None:
    value = overrides.get((var.index, var.subindex))
    if value is not None:
        _set_default(var, value)

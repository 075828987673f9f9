"""The drive's commissioning, as data: what the driver reads at configure and checks.

A real EPOS2 is commissioned with maxon's tools (EPOS Studio): encoder, motor data, the
limits the drive itself enforces and the ramps it stops with. Those are the drive's, not the
driver's: the driver never writes them unless a parameter says so explicitly
(:func:`parse_overrides`, the node parameter ``commissioning_overrides``). It reads them at
configure (:data:`COMMISSIONING_OBJECTS`, :class:`DriveCommissioning`), reports them, refuses
to activate when they do not fit the robot description or IPM (:func:`commissioning_problems`),
and checks every trajectory against the limits (:mod:`epos2_driver.drive_limits`).

What is read (``index:sub``, see :mod:`.epos2_facts` for types and ranges)::

    limits and ramps   0x6065 max following error     0x607D:01/02 software position limits
                       0x607F max profile velocity    0x6410:04 maximal motor speed
                       0x60C5 max acceleration        0x6081 / 0x6083 profile velocity / accel.
                       0x6084 profile deceleration (halt)   0x6085 quick stop deceleration
                       0x605E fault reaction option   0x6007 abort connection option
    units and sensor   0x2210:01 encoder pulses (lines)   0x2210:02 sensor type
                       0x2210:04 sensor polarity      0x2008 miscellaneous configuration
                       0x6089/0x608A position, 0x608B/0x608C velocity, 0x608D/0x608E
                       acceleration notation / dimension index
    identity           0x1018:01..04 vendor, product, revision, serial
                       0x2003:01/02 software (firmware) and hardware version

Checks that refuse activation (:func:`commissioning_problems`):

* firmware below :data:`.ipm.IPM_MIN_FIRMWARE` (0x2101, the application note's minimum);
* not a maxon drive (0x1018:01 != 0xFB);
* an incremental encoder (sensor type 1 or 2; the code table is not in the DCF, the DCF's
  drive has type 2 with 0x202C:01 = 4 x 0x2210:01) whose quadrature counts per revolution,
  4 x 0x2210:01, differ from the description's ``actuators.counts_per_rev``; any other
  sensor type, whose resolution the driver cannot check;
* position, velocity or acceleration units other than the factory ones (notation 0,
  dimensions 0xAC qc, 0xA4 rpm, 0xA4): the records carry qc and rpm and the limits are
  compared in rpm and rpm/s;
* (:func:`safety_problems`) a drive that would not stop when the master's heartbeat is lost
  (0x6007 = 0), or whose software position limits 0x607D, max profile velocity 0x607F or max
  acceleration 0x60C5 are still the factory values (unless ``accept_factory_values`` names
  the object).

The polarity words are reported only: the description's ``actuators.direction`` is the sign
between the joint and the counts as the drive counts them, so a polarity changed after the
description was written flips the joint.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, fields
from typing import Callable, Dict, List, NamedTuple, Optional, Sequence, Tuple

from canopen import objectdictionary as cod

from ..errors import ConfigError
from .epos2_facts import find_entry, power_on_value, type_size
from .ipm import IPM_MIN_FIRMWARE
from .od import (
    ABORT_CONNECTION_OPTION,
    ACCELERATION_DIMENSION,
    ACCELERATION_NOTATION,
    ENCODER_PULSES,
    FAULT_REACTION_OPTION,
    HARDWARE_VERSION,
    IDENTITY_PRODUCT_CODE,
    IDENTITY_REVISION,
    IDENTITY_SERIAL,
    IDENTITY_VENDOR_ID,
    MAX_ACCELERATION,
    MAX_FOLLOWING_ERROR,
    MAX_POSITION_LIMIT,
    MAX_PROFILE_VELOCITY,
    MAXON_VENDOR_ID,
    MIN_POSITION_LIMIT,
    MISCELLANEOUS_CONFIGURATION,
    MOTOR_MAX_SPEED,
    POSITION_DIMENSION,
    POSITION_NOTATION,
    POSITION_SENSOR_POLARITY,
    POSITION_SENSOR_TYPE,
    PROFILE_ACCELERATION,
    PROFILE_DECELERATION,
    PROFILE_VELOCITY,
    QUICK_STOP_DECELERATION,
    SOFTWARE_VERSION,
    VELOCITY_DIMENSION,
    VELOCITY_NOTATION,
    ObjectAddress,
)

__all__ = [
    "CommissioningObject",
    "COMMISSIONING_OBJECTS",
    "SAFETY_OBJECTS",
    "safety_problems",
    "parse_accepted_factory_values",
    "OVERRIDABLE",
    "INCREMENTAL_SENSOR_TYPES",
    "QC_PER_ENCODER_LINE",
    "STANDARD_UNITS",
    "DriveCommissioning",
    "CommissioningOverride",
    "commissioning_problems",
    "parse_overrides",
]


class CommissioningObject(NamedTuple):
    """One object of the drive's commissioning.

    Attributes:
        field: the :class:`DriveCommissioning` attribute.
        address: the object.
        description: what it is, for logs and diagnostics.
        unit: the unit of its value ("" for codes).
    """

    field: str
    address: ObjectAddress
    description: str
    unit: str


#: Every object read at configure, in reading order (:class:`DriveCommissioning` fields).
COMMISSIONING_OBJECTS: Tuple[CommissioningObject, ...] = (
    CommissioningObject("vendor_id", IDENTITY_VENDOR_ID, "vendor id", ""),
    CommissioningObject("product_code", IDENTITY_PRODUCT_CODE, "product code", ""),
    CommissioningObject("revision_number", IDENTITY_REVISION, "revision number", ""),
    CommissioningObject("serial_number", IDENTITY_SERIAL, "serial number", ""),
    CommissioningObject("firmware_version", SOFTWARE_VERSION, "software version", ""),
    CommissioningObject("hardware_version", HARDWARE_VERSION, "hardware version", ""),
    CommissioningObject("encoder_pulses", ENCODER_PULSES, "encoder pulses", "lines/rev"),
    CommissioningObject("position_sensor_type", POSITION_SENSOR_TYPE, "position sensor type", ""),
    CommissioningObject(
        "position_sensor_polarity", POSITION_SENSOR_POLARITY, "position sensor polarity", ""
    ),
    CommissioningObject(
        "miscellaneous_configuration", MISCELLANEOUS_CONFIGURATION, "misc. configuration", ""
    ),
    CommissioningObject("position_notation", POSITION_NOTATION, "position notation index", ""),
    CommissioningObject("position_dimension", POSITION_DIMENSION, "position dimension index", ""),
    CommissioningObject("velocity_notation", VELOCITY_NOTATION, "velocity notation index", ""),
    CommissioningObject("velocity_dimension", VELOCITY_DIMENSION, "velocity dimension index", ""),
    CommissioningObject(
        "acceleration_notation", ACCELERATION_NOTATION, "acceleration notation index", ""
    ),
    CommissioningObject(
        "acceleration_dimension", ACCELERATION_DIMENSION, "acceleration dimension index", ""
    ),
    CommissioningObject("max_following_error", MAX_FOLLOWING_ERROR, "max following error", "qc"),
    CommissioningObject("min_position_limit", MIN_POSITION_LIMIT, "min position limit", "qc"),
    CommissioningObject("max_position_limit", MAX_POSITION_LIMIT, "max position limit", "qc"),
    CommissioningObject(
        "max_profile_velocity", MAX_PROFILE_VELOCITY, "max profile velocity", "rpm"
    ),
    CommissioningObject("motor_max_speed", MOTOR_MAX_SPEED, "maximal motor speed", "rpm"),
    CommissioningObject("max_acceleration", MAX_ACCELERATION, "max acceleration", "rpm/s"),
    CommissioningObject("profile_velocity", PROFILE_VELOCITY, "profile velocity", "rpm"),
    CommissioningObject(
        "profile_acceleration", PROFILE_ACCELERATION, "profile acceleration", "rpm/s"
    ),
    CommissioningObject(
        "profile_deceleration", PROFILE_DECELERATION, "profile deceleration (halt)", "rpm/s"
    ),
    CommissioningObject(
        "quick_stop_deceleration", QUICK_STOP_DECELERATION, "quick stop deceleration", "rpm/s"
    ),
    CommissioningObject(
        "fault_reaction_option", FAULT_REACTION_OPTION, "fault reaction option code", ""
    ),
    CommissioningObject(
        "abort_connection_option", ABORT_CONNECTION_OPTION, "abort connection option code", ""
    ),
)

#: The objects ``commissioning_overrides`` may write: the limits and ramps (not identity,
#: sensor or units, which must be right on the drive itself).
OVERRIDABLE: Tuple[ObjectAddress, ...] = (
    MAX_FOLLOWING_ERROR,
    MIN_POSITION_LIMIT,
    MAX_POSITION_LIMIT,
    MAX_PROFILE_VELOCITY,
    MOTOR_MAX_SPEED,
    MAX_ACCELERATION,
    PROFILE_VELOCITY,
    PROFILE_ACCELERATION,
    PROFILE_DECELERATION,
    QUICK_STOP_DECELERATION,
    FAULT_REACTION_OPTION,
    ABORT_CONNECTION_OPTION,
)

#: Position sensor types (0x2210:02) taken for incremental encoders: 1 (the DCF's default)
#: and 2 (its drive's, whose 0x202C:01 resolution is 4 x the pulses). UNCONFIRMED codes.
INCREMENTAL_SENSOR_TYPES = (1, 2)
#: Quadrature counts per encoder line (pulse) of an incremental encoder.
QC_PER_ENCODER_LINE = 4
#: Notation / dimension indexes the driver's units need (the factory values of the DCF):
#: positions in qc, velocities in rpm, accelerations in rpm/s.
STANDARD_UNITS: Tuple[Tuple[str, int], ...] = (
    ("position_notation", 0),
    ("position_dimension", 0xAC),
    ("velocity_notation", 0),
    ("velocity_dimension", 0xA4),
    ("acceleration_notation", 0),
    ("acceleration_dimension", 0xA4),
)

_BY_FIELD: Dict[str, CommissioningObject] = {o.field: o for o in COMMISSIONING_OBJECTS}
_BY_ADDRESS: Dict[ObjectAddress, CommissioningObject] = {
    o.address: o for o in COMMISSIONING_OBJECTS
}


@dataclass(frozen=True)
class DriveCommissioning:
    """The commissioning of one drive as read at configure (device units).

    Attributes: one per :data:`COMMISSIONING_OBJECTS` entry, named by its ``field``.
    """

    vendor_id: int
    product_code: int
    revision_number: int
    serial_number: int
    firmware_version: int
    hardware_version: int
    encoder_pulses: int
    position_sensor_type: int
    position_sensor_polarity: int
    miscellaneous_configuration: int
    position_notation: int
    position_dimension: int
    velocity_notation: int
    velocity_dimension: int
    acceleration_notation: int
    acceleration_dimension: int
    max_following_error: int
    min_position_limit: int
    max_position_limit: int
    max_profile_velocity: int
    motor_max_speed: int
    max_acceleration: int
    profile_velocity: int
    profile_acceleration: int
    profile_deceleration: int
    quick_stop_deceleration: int
    fault_reaction_option: int
    abort_connection_option: int

    @classmethod
    def read(cls, read: Callable[[ObjectAddress], int]) -> "DriveCommissioning":
        """Read every object with ``read`` (e.g. :meth:`~epos2_driver.master.Epos2Axis.read`).

        Raises:
            whatever ``read`` raises (an SDO abort or timeout).
        """
        return cls(**{o.field: int(read(o.address)) for o in COMMISSIONING_OBJECTS})

    @property
    def counts_per_rev(self) -> Optional[int]:
        """Quadrature counts per motor revolution, ``None`` for a non-incremental sensor."""
        if self.position_sensor_type not in INCREMENTAL_SENSOR_TYPES:
            return None
        return QC_PER_ENCODER_LINE * self.encoder_pulses

    @property
    def max_velocity(self) -> int:
        """The speed the drive accepts in IPM, rpm: min(0x607F, 0x6410:04)."""
        return min(self.max_profile_velocity, self.motor_max_speed)

    def items(self) -> List[Tuple[CommissioningObject, int]]:
        """``(object, value)`` for every field, in reading order."""
        return [(o, getattr(self, o.field)) for o in COMMISSIONING_OBJECTS]

    def summary(self) -> str:
        """One line for the log: firmware, encoder, limits and ramps."""
        return (
            f"firmware 0x{self.firmware_version:04X}, encoder {self.encoder_pulses} lines "
            f"(sensor type {self.position_sensor_type}, polarity "
            f"0x{self.position_sensor_polarity:04X}), following error "
            f"{self.max_following_error} qc, position limits [{self.min_position_limit}, "
            f"{self.max_position_limit}] qc, max profile velocity {self.max_profile_velocity} "
            f"rpm, motor max speed {self.motor_max_speed} rpm, max acceleration "
            f"{self.max_acceleration} rpm/s, halt deceleration {self.profile_deceleration} "
            f"rpm/s, quick stop deceleration {self.quick_stop_deceleration} rpm/s, fault "
            f"reaction {self.fault_reaction_option}"
        )


assert [f.name for f in fields(DriveCommissioning)] == [o.field for o in COMMISSIONING_OBJECTS]


def commissioning_problems(c: DriveCommissioning, counts_per_rev: int) -> List[str]:
    """Why a drive commissioned as ``c`` must not run the description's axis (empty: fine).

    Args:
        c: what the drive reported.
        counts_per_rev: the description's ``actuators.counts_per_rev`` of the axis.

    Returns:
        One sentence per problem (the module docstring lists the checks).
    """
    problems: List[str] = []
    if c.vendor_id != MAXON_VENDOR_ID:
        problems.append(
            f"vendor id 0x1018:01 is 0x{c.vendor_id:08X}, not maxon's 0x{MAXON_VENDOR_ID:08X}"
        )
    if c.firmware_version < IPM_MIN_FIRMWARE:
        problems.append(
            f"firmware 0x2003:01 = 0x{c.firmware_version:04X} is below 0x{IPM_MIN_FIRMWARE:04X}, "
            "the minimum for interpolated position mode (maxon application note)"
        )
    qc = c.counts_per_rev
    if qc is None:
        problems.append(
            f"position sensor type 0x2210:02 = {c.position_sensor_type} is not an incremental "
            f"encoder {INCREMENTAL_SENSOR_TYPES}: the driver cannot check its resolution"
        )
    elif qc != counts_per_rev:
        problems.append(
            f"encoder: the drive counts {QC_PER_ENCODER_LINE} x {c.encoder_pulses} = {qc} qc "
            f"per motor revolution (0x2210:01 = {c.encoder_pulses} lines), the robot "
            f"description says {counts_per_rev} (actuators.counts_per_rev)"
        )
    for name, wanted in STANDARD_UNITS:
        value = getattr(c, name)
        if value != wanted:
            obj = _BY_FIELD[name]
            problems.append(
                f"{obj.description} {obj.address} = {value} (0x{value & 0xFF:02X}), the driver "
                f"needs {wanted} (0x{wanted:02X}): records are sent in qc and rpm and the "
                "limits compared in rpm and rpm/s"
            )
    return problems


#: The safety objects that must not be at their factory values (:func:`safety_problems`):
#: what bounds an axis when the host fails. Each can be accepted at its factory value by the
#: parameter ``accept_factory_values``.
SAFETY_OBJECTS: Tuple[ObjectAddress, ...] = (
    MIN_POSITION_LIMIT,
    MAX_POSITION_LIMIT,
    MAX_PROFILE_VELOCITY,
    MAX_ACCELERATION,
)


def _factory_value(address: ObjectAddress) -> int:
    entry = find_entry(address.index, address.subindex)
    value = power_on_value(entry) if entry is not None else None
    assert isinstance(value, int), address
    return value


def safety_problems(c: DriveCommissioning, accepted: Sequence[ObjectAddress] = ()) -> List[str]:
    """What would leave the axis unbounded if the host failed (empty: fine).

    * 0x6007 (abort connection option) 0: the drive takes no action when the master's
      heartbeat (its consumer heartbeat 0x1016) is lost, so a hung or dead host does not stop
      it. Never accepted.
    * 0x607D:01/02 software position limits, 0x607F max profile velocity, 0x60C5 max
      acceleration at their factory values (the DCF's: the int32 range, 25000 rpm,
      4294967295 rpm/s): the drive itself bounds nothing. Accepted per object by
      ``accepted`` (the node parameter ``accept_factory_values``).
    """
    problems: List[str] = []
    if c.abort_connection_option == 0:
        problems.append(
            f"{ABORT_CONNECTION_OPTION} abort connection option is 0 (no action): the drive "
            "would not stop when the master's heartbeat is lost; commission 1..3"
        )
    for address in SAFETY_OBJECTS:
        obj = _BY_ADDRESS[address]
        value = getattr(c, obj.field)
        if address not in accepted and value == _factory_value(address):
            problems.append(
                f"{obj.description} {address} = {value} {obj.unit} is the factory value: the "
                "drive bounds nothing itself; commission it (or accept it: "
                f"accept_factory_values {address})"
            )
    return problems


def parse_accepted_factory_values(text: str) -> Tuple[ObjectAddress, ...]:
    """Parse ``accept_factory_values``: objects of :data:`SAFETY_OBJECTS`, comma separated.

    ``0xINDEX[:SUB]``; ``0x607D`` stands for both sub-indexes.

    Raises:
        ConfigError: another object, or a malformed item.
    """
    out: List[ObjectAddress] = []
    allowed = ", ".join(str(a) for a in SAFETY_OBJECTS)
    for raw in re.split(r"[,;\s]+", text.strip()):
        if not raw:
            continue
        m = re.match(r"^0[xX]([0-9A-Fa-f]{4})(?::(?:0[xX])?([0-9A-Fa-f]{1,2}))?$", raw)
        index = int(m[1], 16) if m else -1
        subs = [a for a in SAFETY_OBJECTS if a.index == index]
        if m and m[2] is not None:
            subs = [a for a in subs if a.subindex == int(m[2], 16)]
        if not subs:
            raise ConfigError(
                "accept_factory_values",
                f"accept_factory_values item {raw!r} is not one of {allowed}",
            )
        out.extend(a for a in subs if a not in out)
    return tuple(out)


@dataclass(frozen=True)
class CommissioningOverride:
    """An explicit write of a commissioning object, from ``commissioning_overrides``.

    Attributes:
        address: the object (one of :data:`OVERRIDABLE`).
        value: the value to write (signed where the type is).
        node_id: the drive, ``None`` for every drive.
    """

    address: ObjectAddress
    value: int
    node_id: Optional[int] = None

    @property
    def data_type(self) -> int:
        """The object's data type code."""
        entry = find_entry(self.address.index, self.address.subindex)
        assert entry is not None and entry.data_type is not None
        return entry.data_type

    def applies_to(self, node_id: int) -> bool:
        """True for ``node_id``'s drive."""
        return self.node_id is None or self.node_id == node_id

    def __str__(self) -> str:
        who = f"drive {self.node_id}" if self.node_id is not None else "every drive"
        return f"{self.address} = {self.value} on {who}"


_TOKEN = re.compile(
    r"^(?:(?P<node>\d+):)?(?P<index>0[xX][0-9A-Fa-f]{1,4})"
    r"(?::(?:0[xX])?(?P<sub>[0-9A-Fa-f]{1,2}))?"
    r"=(?P<value>[-+]?(?:0[xX][0-9A-Fa-f]+|\d+))$"
)


def parse_overrides(text: str, node_ids: Sequence[int] = ()) -> Tuple[CommissioningOverride, ...]:
    """Parse ``commissioning_overrides``: ``[node:]0xINDEX[:SUB]=VALUE``, comma separated.

    ``SUB`` is hexadecimal (``0x607D:02``), ``VALUE`` decimal or ``0x`` hexadecimal.

    >>> [str(o) for o in parse_overrides("0x6065=5000, 3:0x607D:02=8000")]
    ['0x6065:00 = 5000 on every drive', '0x607D:02 = 8000 on drive 3']

    Args:
        text: the parameter value; empty (the default) for no override.
        node_ids: the configured node ids (a node prefix must be one of them), empty to skip
            that check.

    Returns:
        The overrides, in the order given.

    Raises:
        ConfigError: a malformed item, an object that may not be overridden (only the limits
            and ramps of :data:`OVERRIDABLE`), a value outside the object's type or range, or
            an unknown node id.
    """
    out: List[CommissioningOverride] = []
    allowed = ", ".join(str(a) for a in OVERRIDABLE)
    for raw in re.split(r"[,;\s]+", text.strip()):
        if not raw:
            continue
        m = _TOKEN.match(raw)
        if m is None:
            raise ConfigError(
                "commissioning_overrides",
                f"commissioning_overrides item {raw!r} is not [node:]0xINDEX[:SUB]=VALUE "
                "(e.g. 0x6065=5000 or 3:0x607D:02=8000)",
            )
        sub = int(m["sub"], 16) if m["sub"] else 0
        address = ObjectAddress(int(m["index"], 16), sub)
        if address not in OVERRIDABLE:
            raise ConfigError(
                "commissioning_overrides",
                f"commissioning_overrides: {address} may not be overridden; only the limits "
                f"and ramps may: {allowed}",
            )
        entry = find_entry(address.index, address.subindex)
        assert entry is not None and entry.data_type is not None
        value = int(m["value"], 0)
        size = type_size(entry.data_type)
        assert size is not None
        low, high = entry.min, entry.max
        type_low, type_high = _type_range(entry.data_type, size)
        lo = type_low if low is None else max(low, type_low)
        hi = type_high if high is None else min(high, type_high)
        if not lo <= value <= hi:
            raise ConfigError(
                "commissioning_overrides",
                f"commissioning_overrides: {address} ({entry.name}) = {value} is outside "
                f"[{lo}, {hi}]",
            )
        node = int(m["node"]) if m["node"] else None
        if node is not None and node_ids and node not in node_ids:
            raise ConfigError(
                "commissioning_overrides",
                f"commissioning_overrides: {raw!r} names drive {node}, not one of "
                f"{list(node_ids)}",
            )
        out.append(CommissioningOverride(address, value, node))
    return tuple(out)


def _type_range(data_type: int, size: int) -> Tuple[int, int]:
    if data_type in (cod.INTEGER8, cod.INTEGER16, cod.INTEGER32):
        return -(1 << (8 * size - 1)), (1 << (8 * size - 1)) - 1
    return 0, (1 << (8 * size)) - 1

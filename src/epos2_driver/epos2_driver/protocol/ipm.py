"""The EPOS2 Interpolated Position Mode command sequence, as data.

Typical sequence (maxon application note, notes §1.6 and §7 fact 3):

1. ``0x6060 = 7`` (interpolated position mode; selecting it clears the FIFO); the master
   reads 0x6061 back (it must show 7 before the enable: in profile position mode, the
   power-on mode, the same controlword bit 4 moves the axis to 0x607A),
2. the FIFO warning levels (:class:`IpmParameters`); the application note also lists the
   limits (0x6065, 0x607D, 0x607F, 0x60C5, 0x6081..0x6085) here, but those are the drive's
   commissioning: the driver reads and checks them (:mod:`.commissioning`), it does not
   write them,
3. controlword ``0x0006`` (shutdown) then ``0x000F`` (switch on + enable),
4. buffer clear: ``0x60C4:06 = 0`` (clear and disable access) then ``= 1``
   (enable access),
5. at least :data:`MIN_POINTS_BEFORE_START` (2) PVT records,
6. controlword ``0x001F`` (enable ip mode: interpolation starts),
7. keep feeding records as the buffer status asks (:mod:`epos2_driver.flow`),
8. a record with time = 0 (:func:`.pvt.end_record`) to finish without error.

Stopping: :func:`halt_writes` (``0x010F``, decelerates with 0x6084).

After a fault (or a halt) the interpolation can only restart by a
re-synchronisation: fault reset, enable, clear the buffer, refill at least two
points, ``0x001F`` (:func:`resynchronisation_writes` covers everything up to
the refill).

:data:`PARAMETER_OBJECTS` names the object of every :class:`IpmParameters`
field. :data:`IPM_MIN_FIRMWARE` is the firmware the application note requires.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import List, NamedTuple, Tuple

from canopen import objectdictionary as cod

from .cia402 import Controlword, fault_reset_sequence
from .commands import SdoWrite
from .epos2_facts import find_entry, power_on_value
from .od import (
    CONTROLWORD,
    FIFO_CAPACITY,
    INTERPOLATION_OVERFLOW_WARNING,
    INTERPOLATION_UNDERFLOW_WARNING,
    IP_BUFFER_CLEAR,
    MODES_OF_OPERATION,
    ObjectAddress,
)

__all__ = [
    "MODE_INTERPOLATED_POSITION",
    "MODE_PROFILE_POSITION",
    "IPM_MIN_FIRMWARE",
    "MIN_POINTS_BEFORE_START",
    "DRIVE_UNDERFLOW_WARNING",
    "DRIVE_OVERFLOW_WARNING",
    "IpmParameters",
    "ParameterObject",
    "PARAMETER_OBJECTS",
    "mode_writes",
    "parameter_writes",
    "enable_writes",
    "buffer_clear_writes",
    "setup_writes",
    "start_writes",
    "halt_writes",
    "resynchronisation_writes",
    "controlword_write",
]

#: 0x6060 value of interpolated position mode.
MODE_INTERPOLATED_POSITION = 7
#: 0x6060 value of profile position mode (the EPOS2's factory power-on mode).
MODE_PROFILE_POSITION = 1
#: Lowest firmware (0x2003:01) with interpolated position mode: the application note is for
#: "firmware 2101h or higher" ([AN IPM 2008], notes S1).
IPM_MIN_FIRMWARE = 0x2101
#: Records that must be in the FIFO before 0x001F (and while active).
MIN_POINTS_BEFORE_START = 2

_U8, _U16, _I8 = cod.UNSIGNED8, cod.UNSIGNED16, cod.INTEGER8


def _drive_default(address: ObjectAddress) -> int:
    entry = find_entry(address.index, address.subindex)
    assert entry is not None
    value = power_on_value(entry)
    assert isinstance(value, int)
    return value


#: The drive's default underflow warning level 0x20C4:02, records (its power-on value).
DRIVE_UNDERFLOW_WARNING = _drive_default(INTERPOLATION_UNDERFLOW_WARNING)
#: The drive's default overflow warning level 0x20C4:03, records (its power-on value).
DRIVE_OVERFLOW_WARNING = _drive_default(INTERPOLATION_OVERFLOW_WARNING)


class ParameterObject(NamedTuple):
    """The object behind one :class:`IpmParameters` field.

    Attributes:
        field: The :class:`IpmParameters` attribute.
        address: The object it is written to.
        data_type: canopen data type code of the object.
        description: What the write is for (logs, error messages).
    """

    field: str
    address: ObjectAddress
    data_type: int
    description: str


#: Every :class:`IpmParameters` field with its object, in the order they are written.
PARAMETER_OBJECTS: Tuple[ParameterObject, ...] = (
    ParameterObject(
        "underflow_warning", INTERPOLATION_UNDERFLOW_WARNING, _U16, "underflow warning level"
    ),
    ParameterObject(
        "overflow_warning", INTERPOLATION_OVERFLOW_WARNING, _U16, "overflow warning level"
    ),
)


@dataclass(frozen=True)
class IpmParameters:
    """What the driver writes to a drive before interpolation starts: the FIFO warning levels.

    These belong to the driver's flow control (:mod:`epos2_driver.flow`), so the driver sets
    them; the defaults are the drive's own (0x20C4:02 = 4, 0x20C4:03 = 60). The drive's
    limits and ramps are its commissioning and are not written (:mod:`.commissioning`).

    Attributes:
        underflow_warning: 0x20C4:02, records (0..63).
        overflow_warning: 0x20C4:03, records (1..64).

    Raises:
        TypeError: If a value is not an ``int``.
        ValueError: If a level is out of its range or the levels are not ordered.
    """

    underflow_warning: int = DRIVE_UNDERFLOW_WARNING
    overflow_warning: int = DRIVE_OVERFLOW_WARNING

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int):
                raise TypeError(f"IpmParameters.{f.name} must be an int, got {value!r}")
        if not 0 <= self.underflow_warning <= FIFO_CAPACITY - 1:
            raise ValueError(
                f"IpmParameters.underflow_warning {self.underflow_warning} "
                f"not in 0..{FIFO_CAPACITY - 1}"
            )
        if not 1 <= self.overflow_warning <= FIFO_CAPACITY:
            raise ValueError(
                f"IpmParameters.overflow_warning {self.overflow_warning} not in 1..{FIFO_CAPACITY}"
            )
        if self.underflow_warning >= self.overflow_warning:
            raise ValueError(
                f"IpmParameters.underflow_warning {self.underflow_warning} must be below "
                f"overflow_warning {self.overflow_warning}"
            )


def _w(addr: ObjectAddress, value: int, dtype: int, what: str) -> SdoWrite:
    return SdoWrite(addr.index, addr.subindex, int(value), dtype, what)


def controlword_write(value: int, what: str = "") -> SdoWrite:
    """An SDO write of ``value`` to the controlword 0x6040.

    Args:
        value: The controlword (:class:`.cia402.Controlword`).
        what: Description for logs; default ``"controlword 0x...."``.
    """
    return _w(CONTROLWORD, value, _U16, what or f"controlword 0x{value:04X}")


def mode_writes() -> List[SdoWrite]:
    """``0x6060 = 7`` (this also clears the FIFO)."""
    return [_w(MODES_OF_OPERATION, MODE_INTERPOLATED_POSITION, _I8, "interpolated position mode")]


def parameter_writes(params: IpmParameters) -> List[SdoWrite]:
    """The FIFO warning levels of ``params`` (:data:`PARAMETER_OBJECTS`)."""
    return [
        _w(p.address, getattr(params, p.field), p.data_type, p.description)
        for p in PARAMETER_OBJECTS
    ]


def enable_writes() -> List[SdoWrite]:
    """Controlword ``0x0006`` (shutdown) then ``0x000F`` (switch on + enable operation)."""
    return [
        controlword_write(Controlword.SHUTDOWN, "shutdown"),
        controlword_write(Controlword.ENABLE_OPERATION, "switch on + enable operation"),
    ]


def buffer_clear_writes() -> List[SdoWrite]:
    """``0x60C4:06 = 0`` (clear, disable access) then ``= 1`` (enable access)."""
    return [
        _w(IP_BUFFER_CLEAR, 0, _U8, "clear IPM buffer"),
        _w(IP_BUFFER_CLEAR, 1, _U8, "enable IPM buffer"),
    ]


def setup_writes(params: IpmParameters = IpmParameters()) -> List[SdoWrite]:
    """Steps 1-4 of the sequence: mode, warning levels, enable, buffer clear.

    After these the master sends at least two records, then :func:`start_writes`. (The
    master's :meth:`~epos2_driver.master.Epos2Axis.prepare_ipm` also reads 0x6061 back
    between the mode and the enable.)
    """
    return mode_writes() + parameter_writes(params) + enable_writes() + buffer_clear_writes()


def start_writes() -> List[SdoWrite]:
    """Controlword ``0x001F``: enable ip mode, interpolation starts."""
    return [controlword_write(Controlword.IPM_START, "start interpolation")]


def halt_writes() -> List[SdoWrite]:
    """Controlword ``0x010F``: halt, decelerate with the profile deceleration 0x6084."""
    return [controlword_write(Controlword.IPM_HALT, "halt")]


def resynchronisation_writes(params: IpmParameters = IpmParameters()) -> List[SdoWrite]:
    """Everything before the refill when restarting after a fault or halt.

    Fault reset (``0x0000`` then ``0x0080``), then :func:`setup_writes`. The
    master then refills at least two records and writes :func:`start_writes`.
    """
    reset = [
        controlword_write(cw, "fault reset" if cw else "fault reset (bit 7 low)")
        for cw in fault_reset_sequence()
    ]
    return reset + setup_writes(params)

"""Exception hierarchy of the EPOS2 driver core.

Every error raised on purpose by this package derives from :class:`Epos2Error`,
so a caller can catch the whole family with one ``except`` clause. Errors that
are caused by a bad argument also derive from :class:`ValueError` (or
:class:`TypeError`), errors of the bus from :class:`OSError`, and timeouts from
:class:`TimeoutError`, so code that only knows the built-in categories still
handles them correctly.

Each exception keeps the facts it reports as attributes (field, value, node id,
EMCY code, ...), and its message names them, so a log line alone says what was
wrong.

Families: configuration (:class:`ConfigError`, :class:`DrivesNotResponding`,
:class:`CommissioningMismatch`), data (:class:`PvtRangeError`, :class:`UnitRangeError`,
:class:`TrajectoryRejected`, :class:`StatuswordError`), drive and bus
(:class:`StateTransitionError`, :class:`ModeError`, :class:`DriveFault`,
:class:`DriveTimeout`, :class:`DriveLost`, :class:`SdoError`, :class:`ObjectNotOnDrive`,
:class:`BusUnavailableError`, :class:`TransmitQueueFull`), homing (:class:`HomingError`,
:class:`HomingTimeout`), streaming (:class:`FlowControlError`) and use
(:class:`DriverStateError`, :class:`AxesNotReferenced`).
"""

from __future__ import annotations

from typing import Optional, Sequence, Tuple

__all__ = [
    "Epos2Error",
    "ConfigError",
    "DriverStateError",
    "AxesNotReferenced",
    "DrivesNotResponding",
    "CommissioningMismatch",
    "DriveLost",
    "PvtRangeError",
    "UnitRangeError",
    "TrajectoryRejected",
    "StatuswordError",
    "StateTransitionError",
    "ModeError",
    "DriveFault",
    "DriveTimeout",
    "SdoError",
    "ObjectNotOnDrive",
    "FlowControlError",
    "HomingError",
    "HomingTimeout",
    "BusUnavailableError",
    "TransmitQueueFull",
    "VCAN_HINT",
]

#: How to get a CAN interface on a development machine, quoted by
#: :class:`BusUnavailableError`.
VCAN_HINT = (
    "To use a virtual SocketCAN interface, create it with "
    "'ip link add dev vcan0 type vcan; ip link set up vcan0' (needs a kernel "
    "with the vcan module), or select python-can's in-process bus with "
    "interface='virtual' (only nodes inside the same Python process see it)."
)


class Epos2Error(Exception):
    """Base class of every error raised by the ``epos2_driver`` package."""


class ConfigError(Epos2Error, ValueError):
    """A driver setting (node parameter or :class:`~.driver.DriverConfig` field) is invalid.

    Problems of the robot description itself are :class:`hybrid_description.DescriptionError`.

    Args:
        key: name of the offending setting, e.g. ``node_ids``.
        message: the whole explanation (it names the setting); also the exception message.

    Attributes:
        key: as given.
    """

    def __init__(self, key: str, message: str):
        self.key = key
        super().__init__(message)


class DriverStateError(Epos2Error):
    """The request does not fit the driver's state (not active, moving, faulted...)."""


class AxesNotReferenced(DriverStateError):
    """A trajectory would move axes whose position is not referenced (not homed).

    After power-up the count of an incremental encoder is arbitrary: joint limits and the
    kinematics mean nothing until the axis is homed (``~/home``) or declared referenced by
    other means (parameter ``referenced_externally``).

    Args:
        joints: the joints concerned.
        message: the whole explanation; also the exception message.

    Attributes:
        joints: as given.
    """

    def __init__(self, joints: Sequence[str], message: str):
        self.joints = list(joints)
        super().__init__(message)


class DrivesNotResponding(Epos2Error):
    """Drives did not answer during configuration or recovery.

    Args:
        failures: ``(node id, joint, why)`` of every silent drive.

    Attributes:
        node_ids: the silent drives.
    """

    def __init__(self, failures: Sequence[Tuple[int, str, str]]):
        self.node_ids = [n for n, _, _ in failures]
        parts = [f"drive {n} ({joint}): {why}" for n, joint, why in failures]
        super().__init__("drives not responding: " + "; ".join(parts))


class CommissioningMismatch(Epos2Error):
    """Drives whose commissioning does not fit the robot description or IPM: not activated.

    Raised by activate when the values read at configure (firmware, encoder, units) say the
    drives would not run the description's axes correctly.

    Args:
        problems: ``(node id, joint, why)`` of every problem found.

    Attributes:
        node_ids: the drives concerned (each once).
        problems: as given.
    """

    def __init__(self, problems: Sequence[Tuple[int, str, str]]):
        self.problems = list(problems)
        self.node_ids = sorted({n for n, _, _ in problems})
        parts = [f"drive {n} ({joint}): {why}" for n, joint, why in problems]
        super().__init__(
            "drives not activated, their commissioning does not fit: " + "; ".join(parts)
        )


class DriveLost(Epos2Error):
    """A drive stopped answering (heartbeat or status TPDO too old) while supervised.

    Args:
        node_id: CANopen node id of the drive.
        why: what was missed, e.g. ``stopped answering: heartbeat lost (...)``; the message.

    Attributes:
        node_id: as given.
    """

    def __init__(self, node_id: int, why: str):
        self.node_id = node_id
        super().__init__(why)


class DriveLeftOperation(Epos2Error):
    """A supervised drive left Operation enabled, or stopped interpolating, with no EMCY.

    An enable input, a safety circuit or a lost EMCY frame does this; the status PDO is the
    only sign of it.

    Args:
        node_id: CANopen node id of the drive.
        why: what the status PDO showed; the message.

    Attributes:
        node_id: as given.
    """

    def __init__(self, node_id: int, why: str):
        self.node_id = node_id
        super().__init__(why)


class PvtRangeError(Epos2Error, ValueError):
    """A PVT record field does not fit its on-wire integer type.

    Args:
        field: ``"position"``, ``"velocity"`` or ``"time"``.
        value: the rejected value.
        low: smallest allowed value (inclusive).
        high: largest allowed value (inclusive).
    """

    def __init__(self, field: str, value: object, low: int, high: int):
        self.field = field
        self.value = value
        self.low = low
        self.high = high
        super().__init__(f"PVT {field} {value!r} is outside the allowed range [{low}, {high}]")


class UnitRangeError(Epos2Error, ValueError):
    """A joint value cannot be converted to device units of an axis.

    Raised for non-finite inputs and for results that do not fit the device
    integer type (int32 counts, int24 rpm).

    Args:
        axis: joint name of the axis.
        quantity: ``"position"`` or ``"velocity"``.
        value: the rejected SI value.
        reason: why it was rejected.
    """

    def __init__(self, axis: str, quantity: str, value: float, reason: str):
        self.axis = axis
        self.quantity = quantity
        self.value = value
        super().__init__(f"axis {axis!r}: {quantity} {value!r} {reason}")


class TrajectoryRejected(Epos2Error, ValueError):
    """A trajectory failed validation before any frame was sent.

    Args:
        reason: human-readable explanation (also the exception message).
        joint: joint name the problem belongs to, if any.
        index: point index (0-based) the problem belongs to, if any.
        value: offending value, if any.
    """

    def __init__(
        self,
        reason: str,
        *,
        joint: Optional[str] = None,
        index: Optional[int] = None,
        value: object = None,
    ):
        self.reason = reason
        self.joint = joint
        self.index = index
        self.value = value
        super().__init__(reason)


class StatuswordError(Epos2Error, ValueError):
    """A CiA 402 statusword matches none of the defined device states."""

    def __init__(self, statusword: int):
        self.statusword = statusword
        super().__init__(f"statusword 0x{statusword:04X} does not encode a CiA 402 state")


class StateTransitionError(Epos2Error):
    """The drive did not reach the requested CiA 402 state.

    Args:
        node_id: CANopen node id of the drive.
        target: name of the wanted state.
        actual: name of the state the drive is in.
        detail: extra explanation.
    """

    def __init__(self, node_id: int, target: str, actual: str, detail: str = ""):
        self.node_id = node_id
        self.target = target
        self.actual = actual
        msg = f"node {node_id}: could not reach {target}, drive is in {actual}"
        super().__init__(f"{msg}: {detail}" if detail else msg)


class ModeError(Epos2Error):
    """The drive's modes of operation display 0x6061 is not the mode the driver selected.

    Args:
        node_id: CANopen node id of the drive.
        wanted: the mode written to 0x6060.
        actual: the mode 0x6061 reads back.
    """

    def __init__(self, node_id: int, wanted: int, actual: int):
        self.node_id = node_id
        self.wanted = wanted
        self.actual = actual
        super().__init__(
            f"node {node_id}: modes of operation display 0x6061 reads {actual}, not {wanted} "
            f"after writing 0x6060 = {wanted}; the drive is not enabled (in mode {actual} the "
            "start bit 4 would mean something else)"
        )


class DriveFault(Epos2Error):
    """A drive reported a fault with an EMCY (or is found in the Fault state).

    Args:
        node_id: CANopen node id of the drive.
        emcy_code: the 16-bit EMCY error code (0 if unknown).
        register: the error register 0x1001 sent with the EMCY.
        description: text for the code, e.g. ``"following error"``.
        received_at: ``time.monotonic()`` when the master received the EMCY (``None``:
            unknown, e.g. a fault found by reading the statusword).
    """

    def __init__(
        self,
        node_id: int,
        emcy_code: int,
        register: int = 0,
        description: str = "",
        received_at: Optional[float] = None,
    ):
        self.node_id = node_id
        self.emcy_code = emcy_code
        self.register = register
        self.description = description
        self.received_at = received_at
        text = f"node {node_id}: drive fault EMCY 0x{emcy_code:04X}"
        if description:
            text += f" ({description})"
        text += f", error register 0x{register:02X}"
        super().__init__(text)


class DriveTimeout(Epos2Error, TimeoutError):
    """A drive did not answer in time (no heartbeat, no SDO response, no TPDO).

    Args:
        node_id: CANopen node id of the drive (0 when no single drive is meant).
        what: what was awaited.
        timeout: the time waited, in seconds.
    """

    def __init__(self, node_id: int, what: str, timeout: float):
        self.node_id = node_id
        self.what = what
        self.timeout = timeout
        super().__init__(f"node {node_id}: no {what} within {timeout:.3f} s")


class SdoError(Epos2Error):
    """An SDO transfer to a drive was aborted or failed.

    Args:
        node_id: CANopen node id of the drive.
        index: object index.
        subindex: object sub-index.
        abort_code: the 32-bit SDO abort code, or ``None`` for a timeout /
            communication failure.
        detail: text of the abort code or of the failure.
    """

    def __init__(
        self,
        node_id: int,
        index: int,
        subindex: int,
        abort_code: Optional[int],
        detail: str = "",
    ):
        self.node_id = node_id
        self.index = index
        self.subindex = subindex
        self.abort_code = abort_code
        where = f"node {node_id}: SDO 0x{index:04X}:{subindex:02X}"
        if abort_code is None:
            text = f"{where} failed"
        else:
            text = f"{where} aborted with code 0x{abort_code:08X}"
        super().__init__(f"{text} ({detail})" if detail else text)


class ObjectNotOnDrive(Epos2Error, ValueError):
    """The master was about to write an object or sub-index the EPOS2 does not have.

    Raised before any frame is sent (:func:`~.protocol.epos2_facts.check_write`): a missing
    object or sub-index, a read-only entry, or a value of another length.

    Args:
        node_id: CANopen node id of the drive.
        index: object index.
        subindex: object sub-index.
        why: what is wrong, e.g. ``the EPOS2 object 0x1800 ... has no sub-index 05``.
    """

    def __init__(self, node_id: int, index: int, subindex: int, why: str):
        self.node_id = node_id
        self.index = index
        self.subindex = subindex
        super().__init__(f"node {node_id}: not written: {why}")


class FlowControlError(Epos2Error):
    """PVT streaming can no longer keep every FIFO within its safe band.

    Raised when a report shows a drive FIFO below the minimum while points are
    still to be sent (underflow imminent), or above the capacity, and when the
    streaming loop falls so far behind the motion that the drives are about to
    run dry (:meth:`~.master.IpmStreamer.check_keeping_up`).
    """


class HomingError(Epos2Error):
    """A drive did not home: homing error (statusword bit 13), refusal, or interruption.

    Args:
        node_id: CANopen node id of the drive.
        joint: its joint name.
        why: what happened (the message names the drive, the joint and this).

    Attributes:
        node_id: as given.
        joint: as given.
        why: as given.
    """

    def __init__(self, node_id: int, joint: str, why: str):
        self.node_id = node_id
        self.joint = joint
        self.why = why
        super().__init__(f"drive {node_id} ({joint}): {why}")


class HomingTimeout(HomingError, TimeoutError):
    """A drive had not finished homing when the homing timeout ran out (it was halted).

    Args:
        node_id: CANopen node id of the drive.
        joint: its joint name.
        timeout: the time allowed, s.
        detail: what the drive showed last (statusword, position).

    Attributes:
        timeout: as given.
    """

    def __init__(self, node_id: int, joint: str, timeout: float, detail: str = ""):
        self.timeout = timeout
        why = f"homing not attained within homing_timeout {timeout:.1f} s (halted)"
        super().__init__(node_id, joint, f"{why}; {detail}" if detail else why)


class BusUnavailableError(Epos2Error, OSError):
    """The CAN interface could not be opened.

    The message always contains :data:`VCAN_HINT`, which says how to create a
    ``vcan0`` interface or select python-can's ``virtual`` bus instead.

    Args:
        interface: python-can interface name that failed, e.g. ``socketcan``.
        channel: channel that failed, e.g. ``can0``.
        cause: the underlying error text.
    """

    def __init__(self, interface: str, channel: object, cause: str):
        self.interface = interface
        self.channel = channel
        super().__init__(
            f"cannot open CAN interface {interface!r} channel {channel!r}: {cause}. {VCAN_HINT}"
        )


class TransmitQueueFull(Epos2Error, OSError):
    """The CAN interface kept refusing a frame: its transmit queue stayed full.

    A SocketCAN interface answers a send with ``ENOBUFS`` ("No buffer space available") while
    its transmit queue (``txqueuelen`` frames, 10 by default) is full. The master's pacer
    (:mod:`~.pacing`) retries for a bounded time; when the queue does not drain within it,
    frames are not leaving the interface at all (bus off, no other node acknowledging, a
    cable), or the bus is busier than the pacing assumes. The frame was not sent.

    Args:
        channel: the interface, e.g. ``can0`` (empty when unknown).
        can_id: the frame's identifier.
        waited: seconds spent retrying.
        attempts: sends tried.
        cause: the last error's text.

    Attributes:
        channel, can_id, waited, attempts: as given.
        node_id: 0 (no single drive is meant).
    """

    def __init__(self, channel: str, can_id: int, waited: float, attempts: int, cause: str):
        self.channel = channel
        self.can_id = can_id
        self.waited = waited
        self.attempts = attempts
        self.node_id = 0
        where = f"CAN interface {channel!r}" if channel else "the CAN interface"
        super().__init__(
            f"{where} kept its transmit queue full: frame 0x{can_id:03X} not sent after "
            f"{waited:.3f} s and {attempts} attempts ({cause}); frames are not leaving the "
            "interface (bus off, no drive acknowledging, cable) or its txqueuelen is too "
            "short (docs/driver.md, commissioning)"
        )

"""What the node publishes on ``/diagnostics`` (no rclpy: plain entries the node converts).

One entry for the driver and one per drive, named after the node's fully qualified name so
that two robots on one ``/diagnostics`` stay apart (``/robot1/epos2_driver: driver``,
``/robot1/epos2_driver: leg_a (node 1)``).

Driver entry: ERROR with the configure/activate error or the FAULT reason, WARN with the
REJECTED reason or, while configured, with the joints that are not referenced (motion of
them is refused until they are homed), else OK with the lifecycle state; it also counts the
frames sent, the ENOBUFS answers retried and the frames given up (:func:`bus_values`), and
says the master's CAN controller state (``can_state``: ``active``, ``passive`` makes the entry
WARN, ``bus-off`` ERROR; :mod:`.can_controller`). Drive
entry: ERROR when the drive is lost or in fault (or its EMCY caused the FAULT), when its
commissioning does not fit (the reason activation is refused), or when its last homing
failed; WARN before its first status TPDO and while it is not referenced; else OK with its
CiA 402 state. Its values say whether it is referenced, how (or why not), and how its last
homing ended. The drive entry also carries the commissioning read at configure: firmware, encoder,
units, the limits the drive enforces and the ramps it stops with
(:mod:`.protocol.commissioning`).

``~/recover`` clears what it recovered from: the driver forgets the lost marks and the FAULT
(the status becomes IDLE "recovered"); the EMCYs received before the recovery are dropped from
``last_emcy`` and ``error_history`` by :func:`since_recover`, with the count of each drive's
history taken at the recovery (the driver keeps every EMCY since configure).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Optional, Sequence, Tuple

from .driver import DriveReport
from .motion import MotionState, MotionStatus
from .pacing import BusPacer
from .protocol.cia402 import State402

__all__ = [
    "OK",
    "WARN",
    "ERROR",
    "DiagnosticEntry",
    "since_recover",
    "drive_entry",
    "driver_entry",
    "bus_values",
]

#: diagnostic_msgs/DiagnosticStatus levels.
OK, WARN, ERROR = 0, 1, 2


@dataclass(frozen=True)
class DiagnosticEntry:
    """One ``diagnostic_msgs/DiagnosticStatus``.

    Attributes:
        name: status name.
        hardware_id: the drive (``epos2 node 3``) or the bus (``socketcan:can0``).
        level: :data:`OK`, :data:`WARN` or :data:`ERROR`.
        message: one line.
        values: ``(key, value)`` pairs.
    """

    name: str
    hardware_id: str
    level: int
    message: str
    values: Tuple[Tuple[str, str], ...]


def _text(value: Optional[object], fmt: str) -> str:
    """``fmt.format(value)``, or the empty string for ``None``."""
    return "" if value is None else fmt.format(value)


def since_recover(report: DriveReport, acknowledged: int) -> DriveReport:
    """``report`` without the first ``acknowledged`` EMCYs of its history.

    Args:
        report: the driver's report of one drive.
        acknowledged: the length of its EMCY history at the last successful ``~/recover``.
    """
    history = report.emcy_history[acknowledged:]
    return replace(report, emcy_history=history, last_emcy=history[-1] if history else None)


#: Commissioning codes shown in decimal (signed option codes and notation indexes); the other
#: unitless values (identity, versions, sensor words) are shown in hex.
_DECIMAL_CODES = (
    "fault_reaction_option",
    "abort_connection_option",
    "position_notation",
    "velocity_notation",
    "acceleration_notation",
    "position_sensor_type",
)


def _commissioning_values(report: DriveReport) -> Tuple[Tuple[str, str], ...]:
    """The drive's commissioning as ``(key, value)`` pairs, keys the field names.

    Each value names its object, e.g. ``max_profile_velocity``: ``25000 rpm (0x607F:00)``.
    """
    c = report.commissioning
    if c is None:
        return ()
    out = []
    for obj, value in c.items():
        hex_code = obj.unit == "" and obj.field not in _DECIMAL_CODES
        text = f"0x{value:X}" if hex_code else f"{value} {obj.unit}".strip()
        out.append((obj.field, f"{text} ({obj.address})"))
    return tuple(out)


def drive_entry(
    report: DriveReport, prefix: str, motion: Optional[MotionStatus]
) -> DiagnosticEntry:
    """The entry of one drive.

    Args:
        report: the drive's report (after :func:`since_recover`).
        prefix: the node's fully qualified name.
        motion: the driver's motion status.
    """
    r = report
    state = "unknown" if r.state is None else str(r.state)
    caused_fault = (
        motion is not None and motion.state == MotionState.FAULT and motion.node_id == r.node_id
    )
    if r.lost:
        level = ERROR
        message = (
            f"lost: {motion.reason}"
            if caused_fault and motion is not None
            else "lost: no heartbeat or status TPDO within the timeouts"
        )
    elif r.state is State402.FAULT or (r.last_emcy is not None and caused_fault):
        level, message = ERROR, str(r.last_emcy) if r.last_emcy else state
    elif r.problems:
        level, message = ERROR, "commissioning does not fit: " + "; ".join(r.problems)
    elif r.homing_failed and not r.referenced:
        level, message = ERROR, f"homing failed: {r.homing}"
    elif r.state is None:
        level, message = WARN, "no status received yet"
    elif not r.referenced:
        level, message = WARN, f"not referenced: {r.reference}"
    else:
        level, message = OK, state
    values = (
        ("cia402_state", state),
        ("statusword", _text(r.statusword, "0x{:04X}")),
        ("buffer_status", _text(r.buffer_status, "0x{:04X}")),
        ("buffer_fill", r.fill),
        ("position", _text(r.position, "{:.6f}")),
        ("heartbeat_age", _text(r.heartbeat_age, "{:.3f}")),
        ("lost", "true" if r.lost else "false"),
        ("last_emcy", str(r.last_emcy) if r.last_emcy else ""),
        ("error_history", ", ".join(f"0x{f.emcy_code:04X}" for f in r.emcy_history)),
        ("commissioning_problems", "; ".join(r.problems)),
        ("referenced", "true" if r.referenced else "false"),
        ("reference", r.reference),
        ("homing", r.homing),
    ) + _commissioning_values(r)
    return DiagnosticEntry(
        f"{prefix}: {r.joint} (node {r.node_id})",
        f"epos2 node {r.node_id}",
        level,
        message,
        values,
    )


def driver_entry(
    prefix: str,
    hardware_id: str,
    lifecycle_state: str,
    last_error: str,
    motion: Optional[MotionStatus],
    *,
    unreferenced: Optional[Sequence[str]] = None,
    homing: bool = False,
    bus: Sequence[Tuple[str, str]] = (),
    can_state: str = "",
) -> DiagnosticEntry:
    """The entry of the driver as a whole.

    Args:
        prefix: the node's fully qualified name.
        hardware_id: ``interface:channel``.
        lifecycle_state: the node's lifecycle state label.
        last_error: the last configure/activate error, empty once configured.
        motion: the driver's motion status, ``None`` while unconfigured.
        unreferenced: the joints that are not referenced (``None``: not configured).
        homing: a homing is in progress.
        bus: further ``(key, value)`` pairs about the bus (:func:`bus_values`).
        can_state: the master's CAN controller state (``active``, ``passive``, ``bus-off``;
            empty: not configured): passive makes the entry WARN, bus-off ERROR.
    """
    level, message = OK, lifecycle_state
    if unreferenced:
        level = WARN
        message = (
            f"homing: {', '.join(unreferenced)} not referenced yet"
            if homing
            else f"not referenced: {', '.join(unreferenced)}; motion of them is refused until "
            "they are homed (~/home)"
        )
    if can_state == "passive" and level < WARN:
        level, message = WARN, f"CAN controller error passive on {hardware_id}"
    elif can_state == "bus-off":
        level, message = ERROR, f"CAN controller bus-off on {hardware_id}"
    if last_error:
        level, message = ERROR, last_error
    if motion is not None:
        if motion.state == MotionState.FAULT:
            level, message = ERROR, motion.reason
        elif motion.state == MotionState.REJECTED:
            level, message = max(level, WARN), motion.reason
    values = (
        ("lifecycle_state", lifecycle_state),
        ("motion_state", motion.state.name if motion else "IDLE"),
        ("motion_reason", motion.reason if motion else ""),
        ("unreferenced", "" if unreferenced is None else ", ".join(unreferenced)),
        ("homing", "true" if homing else "false"),
        ("can_state", can_state),
    ) + tuple(bus)
    return DiagnosticEntry(f"{prefix}: driver", hardware_id, level, message, values)


def bus_values(pacer: Optional[BusPacer]) -> Tuple[Tuple[str, str], ...]:
    """What the driver entry says about the pacing of the bus (:mod:`.pacing`).

    The frames sent, those the interface answered ENOBUFS (retried) and those given up, the
    interface's txqueuelen and the pacing; empty without a pacer.
    """
    if pacer is None:
        return ()
    stats = pacer.stats
    return (
        ("can_frames_sent", str(stats.frames)),
        ("can_enobufs_retried", str(stats.queue_full)),
        ("can_send_failures", str(stats.failures)),
        (
            "can_tx_queue_length",
            "" if pacer.tx_queue_length is None else str(pacer.tx_queue_length),
        ),
        ("can_pacing", pacer.describe()),
    )

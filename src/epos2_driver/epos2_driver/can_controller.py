"""The master's CAN controller state (error active, error passive, bus-off) and what it means.

python-can 4.6's ``socketcan`` interface does not report its controller's state: its
``bus.state`` is :class:`can.BusABC`'s constant ``BusState.ACTIVE``. The kernel says it in
error frames instead (``linux/can/error.h``; python-can enables them, canopen ignores them):
class ``CAN_ERR_CRTL`` (0x004) with ``data[1]`` ``CAN_ERR_CRTL_RX/TX_PASSIVE`` (0x10/0x20) on
entering error passive, ``CAN_ERR_CRTL_ACTIVE`` (0x40) or only the warning bits (0x04/0x08)
on falling back; ``CAN_ERR_BUSOFF`` (0x040) on bus-off; ``CAN_ERR_RESTARTED`` (0x100) when
the controller restarted (error active again). :class:`ControllerStateWatch` is a listener
of the network's notifier that follows those frames; for an interface whose bus class does
report ``state`` (pcan, ixxat, ...) it reads ``bus.state`` instead.

:func:`state_action` is what the driver's supervision does on a change: bus-off is a FAULT
(the master can no longer send: no SYNC, no heartbeat, no halt), error passive a warning.
"""

from __future__ import annotations

import enum
import logging
from typing import NamedTuple, Optional

import can

from .errors import Epos2Error

__all__ = [
    "ControllerBusOff",
    "ControllerState",
    "ControllerStateWatch",
    "StateAction",
    "state_from_error_frame",
    "state_action",
]

CAN_ERR_CRTL = 0x004
CAN_ERR_BUSOFF = 0x040
CAN_ERR_RESTARTED = 0x100
CAN_ERR_CRTL_WARNING = 0x04 | 0x08
CAN_ERR_CRTL_PASSIVE = 0x10 | 0x20
CAN_ERR_CRTL_ACTIVE = 0x40


class ControllerState(enum.StrEnum):
    """The controller's error state, as /diagnostics says it (``can_state``)."""

    ACTIVE = "active"
    PASSIVE = "passive"
    BUS_OFF = "bus-off"


_FROM_BUS_STATE = {
    can.BusState.ACTIVE: ControllerState.ACTIVE,
    can.BusState.PASSIVE: ControllerState.PASSIVE,
    can.BusState.ERROR: ControllerState.BUS_OFF,
}


def state_from_error_frame(msg: can.Message, current: ControllerState) -> ControllerState:
    """The state after SocketCAN error frame ``msg`` (``current`` if it says nothing of it)."""
    if not msg.is_error_frame:
        return current
    err = msg.arbitration_id
    if err & CAN_ERR_BUSOFF:
        return ControllerState.BUS_OFF
    if err & CAN_ERR_RESTARTED:
        return ControllerState.ACTIVE
    if err & CAN_ERR_CRTL and len(msg.data) > 1:
        crtl = msg.data[1]
        if crtl & CAN_ERR_CRTL_PASSIVE:
            return ControllerState.PASSIVE
        if crtl & (CAN_ERR_CRTL_ACTIVE | CAN_ERR_CRTL_WARNING):
            return ControllerState.ACTIVE  # error warning is still error active
    return current


class ControllerStateWatch(can.Listener):
    """The controller state of ``bus``, a listener of the network's notifier.

    ``bus.state`` where the bus's class reports it, else the state the error frames this
    listener receives say (SocketCAN). Reading :attr:`state` costs an attribute read (the
    supervision reads it every cycle).
    """

    def __init__(self, bus: can.BusABC) -> None:
        self._bus = bus
        self._reports = type(bus).state is not can.BusABC.state
        self._from_frames = ControllerState.ACTIVE

    @property
    def state(self) -> ControllerState:
        """The controller state now."""
        if self._reports:
            try:
                return _FROM_BUS_STATE.get(self._bus.state, ControllerState.ACTIVE)
            except Exception:  # a closed or failing interface: keep what the frames said
                pass
        return self._from_frames

    def on_message_received(self, msg: can.Message) -> None:
        """Follow an error frame (other frames are ignored)."""
        if msg.is_error_frame:
            self._from_frames = state_from_error_frame(msg, self._from_frames)


class ControllerBusOff(Epos2Error):
    """The master's CAN controller is bus-off (no drive named: ``node_id`` 0)."""

    node_id = 0


class StateAction(NamedTuple):
    """What the supervision does about the controller state.

    Attributes:
        fault: halt what can be halted and report FAULT with ``message`` as the reason
            (while bus-off, every cycle: a ``~/recover`` on a bus-off controller faults again).
        level: log ``message`` at this level (``None``: nothing to log, the state did not
            change).
        message: one line naming the interface.
    """

    fault: bool
    level: Optional[int]
    message: str


def state_action(
    previous: ControllerState, current: ControllerState, bus_name: str
) -> Optional[StateAction]:
    """The action for ``previous`` -> ``current`` on ``bus_name`` (``None``: nothing to do)."""
    changed = current is not previous
    if current is ControllerState.BUS_OFF:
        return StateAction(
            True,
            logging.ERROR if changed else None,
            f"CAN controller bus-off on {bus_name}: the master cannot send (SYNC, heartbeat, "
            "halt); the drives stop on losing its heartbeat; check wiring and termination, "
            "then restart the interface",
        )
    if not changed:
        return None
    if current is ControllerState.PASSIVE:
        return StateAction(
            False,
            logging.WARNING,
            f"CAN controller error passive on {bus_name}: many transmit or receive errors "
            "(wiring, termination, bit rate?)",
        )
    return StateAction(False, logging.INFO, f"CAN controller error active again on {bus_name}")

"""The master's CAN controller state: SocketCAN's error frames read, and what a change does."""

import logging

import can
import pytest
from can.interfaces.virtual import VirtualBus

from epos2_driver.can_controller import (
    ControllerState,
    ControllerStateWatch,
    state_action,
    state_from_error_frame,
)
from epos2_driver.diagnostics import ERROR, OK, WARN, driver_entry

A, P, OFF = ControllerState.ACTIVE, ControllerState.PASSIVE, ControllerState.BUS_OFF


def _err(can_id, crtl=0):
    return can.Message(
        arbitration_id=can_id,
        is_extended_id=False,
        is_error_frame=True,
        data=bytes([0, crtl, 0, 0, 0, 0, 0, 0]),
    )


@pytest.mark.parametrize(
    "frame, current, expected",
    [
        (_err(0x204, 0x20), A, P),  # CAN_ERR_CRTL|CNT, TX_PASSIVE
        (_err(0x004, 0x10), A, P),  # RX_PASSIVE
        (_err(0x204, 0x40), P, A),  # CAN_ERR_CRTL_ACTIVE
        (_err(0x004, 0x08), P, A),  # back to error warning: still error active
        (_err(0x040), P, OFF),  # CAN_ERR_BUSOFF
        (_err(0x100), OFF, A),  # CAN_ERR_RESTARTED
        (_err(0x004, 0x01), P, P),  # rx overflow: no state in it
        (_err(0x008), P, P),  # a protocol violation: no state in it
        (can.Message(arbitration_id=0x040, data=b"\0"), A, A),  # a CANopen frame, not an error
    ],
)
def test_socketcan_error_frames_give_the_controller_state(frame, current, expected):
    assert state_from_error_frame(frame, current) is expected


def test_the_watch_follows_error_frames_on_a_bus_that_does_not_report_its_state():
    bus = can.Bus(interface="virtual", channel="can-state-unit")
    try:
        assert type(bus).state is can.BusABC.state  # as python-can's socketcan interface
        watch = ControllerStateWatch(bus)
        assert watch.state is A
        watch.on_message_received(_err(0x204, 0x20))
        assert watch.state is P
        watch.on_message_received(_err(0x040))
        assert watch.state is OFF
    finally:
        bus.shutdown()


def test_the_watch_reads_bus_state_where_the_interface_reports_it():
    class Reporting(VirtualBus):  # as pcan or ixxat: the state read from the interface
        @property
        def state(self):
            return can.BusState.ERROR

    bus = Reporting(channel="can-state-unit-2")
    try:
        watch = ControllerStateWatch(bus)
        watch.on_message_received(_err(0x204, 0x40))  # frames do not override a reported state
        assert watch.state is OFF
    finally:
        bus.shutdown()


def test_passive_warns_once_and_active_again_is_said_once():
    act = state_action(A, P, "socketcan:can0")
    assert act is not None and not act.fault and act.level == logging.WARNING
    assert "error passive on socketcan:can0" in act.message
    assert state_action(P, P, "socketcan:can0") is None
    back = state_action(P, A, "socketcan:can0")
    assert back is not None and not back.fault and back.level == logging.INFO
    assert state_action(A, A, "socketcan:can0") is None


def test_bus_off_faults_every_cycle_but_is_logged_once():
    first = state_action(P, OFF, "sim_socketcan:x")
    assert first is not None and first.fault and first.level == logging.ERROR
    assert first.message.startswith("CAN controller bus-off on sim_socketcan:x: ")
    again = state_action(OFF, OFF, "sim_socketcan:x")
    assert again is not None and again.fault and again.level is None  # a recover faults again


@pytest.mark.parametrize("state, level", [("active", OK), ("passive", WARN), ("bus-off", ERROR)])
def test_the_driver_entry_says_the_can_state(state, level):
    entry = driver_entry("/epos2_driver", "socketcan:can0", "active", "", None, can_state=state)
    assert entry.level == level and dict(entry.values)["can_state"] == state
    if state != "active":
        assert "socketcan:can0" in entry.message

"""The simulated EPOS2 on python-can's virtual bus, driven by a canopen RemoteNode."""

import struct
import time

import canopen
import pytest
from canopen import objectdictionary as cod
from canopen.sdo import SdoAbortedError
from epos2_helpers import pvt_move_points, send_record_by_sdo, start_ipm_by_sdo

from epos2_driver.errors import DriveFault, DriveTimeout, ObjectNotOnDrive, SdoError
from epos2_driver.master import Epos2Axis
from epos2_driver.protocol.cia402 import State402, decode_statusword
from epos2_driver.protocol.commands import NmtCommand, NmtState, SdoWrite
from epos2_driver.protocol.emcy_codes import BufferStatusBit as B
from epos2_driver.protocol.emcy_codes import EmcyCode
from epos2_driver.protocol.ipm import setup_writes
from epos2_driver.protocol.od import POSITION_ACTUAL_VALUE, STATUSWORD, build_epos2_od
from epos2_driver.protocol.pdo_layout import (
    DRIVER_PDO_LAYOUT,
    PdoEntry,
    PdoMapping,
    pdo_configuration_writes,
)
from epos2_driver.protocol.pvt import PvtPoint, encode_pvt, end_record
from epos2_sim.sim_drive import LOAD_SIGNATURE, SAVE_SIGNATURE, SimClock, SimDrive


def wait_for(predicate, timeout=1.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.001)
    return predicate()


def barrier(axis):
    """One SDO round trip: everything sent before it has been processed by the drive."""
    axis.read(0x1000)


def step(sim, ms):
    for _ in range(ms):
        sim.step(0.001)


POINTS = [*pvt_move_points(), PvtPoint(1200, 0, 0)]


def test_boot_up_and_heartbeat(bus_pair):
    master, device = bus_pair
    sim = SimDrive(device, 1)
    assert wait_for(lambda: master.log.with_id(0x701) == [b"\x00"])  # boot-up
    axis = Epos2Axis(master, 1)
    axis.set_heartbeat(10)
    step(sim, 10)
    assert wait_for(lambda: len(master.log.with_id(0x701)) == 2)
    assert master.log.with_id(0x701)[1] == bytes([NmtState.PRE_OPERATIONAL])
    axis.nmt(NmtCommand.START)
    barrier(axis)
    step(sim, 10)
    assert wait_for(lambda: master.log.with_id(0x701)[-1:] == [bytes([NmtState.OPERATIONAL])])


def test_heartbeat_loss_is_detected(bus_pair):
    master, device = bus_pair
    axis = Epos2Axis(master, 1)
    sim = SimDrive(device, 1, heartbeat_ms=5)
    assert wait_for(lambda: master.log.with_id(0x701))  # boot-up seen (and not the answer below)
    with SimClock([sim]):
        assert axis.wait_for_heartbeat(0.5) is NmtState.PRE_OPERATIONAL
        sim.set_silent()
        with pytest.raises(DriveTimeout, match="node 1: no heartbeat"):
            axis.wait_for_heartbeat(0.05)
        sim.set_silent(False)
        assert axis.wait_for_heartbeat(0.5) is NmtState.PRE_OPERATIONAL


class _CostlyDrive:
    """A drive whose every step costs ``cost`` s of CPU, whatever its length."""

    def __init__(self, cost):
        self.cost, self.time, self.steps = cost, 0.0, 0

    def step(self, dt):
        end = time.perf_counter() + self.cost
        while time.perf_counter() < end:
            pass
        self.time += dt
        self.steps += 1


def test_the_clock_keeps_real_time_when_stepping_costs_more_than_the_step():
    # Seven drives at 0.3 ms a step: 1 ms steps would need 2.1 s of CPU per second, and the
    # drives fell behind the wall clock (2026-12-16: the driver process's seven simulated
    # drives ran at 0.5 to 0.7 times real time during a stream, up to 1 s behind). A slice
    # of lag is one step, so the simulated time keeps up with the wall time.
    drives = [_CostlyDrive(0.0003) for _ in range(7)]
    clock = SimClock(drives, dt=0.001, max_catch_up=0.01)
    begun = time.monotonic()
    clock.start()
    time.sleep(0.5)
    clock.stop()
    wall = time.monotonic() - begun
    assert all(d.time == pytest.approx(drives[0].time) for d in drives)
    assert wall - 0.05 <= drives[0].time <= wall + 0.02, (wall, drives[0].time)
    assert drives[0].steps < 0.5 * drives[0].time / 0.001  # slices, not 1 ms steps


def test_state_machine_by_sdo_and_by_rpdo(bus_pair):
    master, device = bus_pair
    sim = SimDrive(device, 1)
    axis = Epos2Axis(master, 1)
    assert axis.state() is State402.SWITCH_ON_DISABLED
    axis.enable()
    assert axis.state() is State402.OPERATION_ENABLED
    axis.configure_pdos()  # the factory RPDO2 is controlword + mode (3 bytes)
    axis.nmt(NmtCommand.START)
    axis.send_controlword_pdo(0x0000)  # disable voltage by RPDO2
    barrier(axis)
    assert sim.model.state is State402.SWITCH_ON_DISABLED
    for cw in (0x0006, 0x000F):
        axis.send_controlword_pdo(cw)
    barrier(axis)
    assert axis.state() is State402.OPERATION_ENABLED


def test_rpdos_are_ignored_unless_operational(bus_pair):
    master, device = bus_pair
    sim = SimDrive(device, 1, pdo_layout=DRIVER_PDO_LAYOUT)
    axis = Epos2Axis(master, 1)
    axis.run(setup_writes())
    axis.send_record(encode_pvt(0, 0, 10))
    barrier(axis)
    assert sim.model.fill_level == 0  # pre-operational: PDOs are not processed
    axis.nmt(NmtCommand.START)
    axis.send_record(encode_pvt(0, 0, 10))
    barrier(axis)
    assert sim.model.fill_level == 1 and axis.fill_level() == 1


def sync_steps(master, sim, ms, every=10):
    """Step the drive ``ms`` ms, with a SYNC every ``every`` ms (the master's)."""
    for k in range(ms):
        sim.step(0.001)
        if k % every == every - 1:
            master.send_message(0x080, b"")


def test_fifo_by_rpdo_and_status_by_tpdo(bus_pair):
    master, device = bus_pair
    sim = SimDrive(device, 1, counts_per_rev=2000, pdo_layout=DRIVER_PDO_LAYOUT)
    node = canopen.RemoteNode(1, build_epos2_od(1, pdo_defaults=DRIVER_PDO_LAYOUT))
    master.add_node(node)
    node.tpdo.read(from_od=True)  # the driver's TPDO layout, saved on the simulated drive
    for w in setup_writes():
        node.sdo.download(w.index, w.subindex, w.data)
    node.nmt.state = "OPERATIONAL"
    for p in POINTS:
        master.send_message(0x201, p.encode())
    assert node.sdo[0x60C4][4].raw == len(POINTS)
    master.send_message(0x301, struct.pack("<H", 0x001F))  # start by RPDO2
    assert node.sdo[0x6041].raw & 0x1000  # ip mode active
    sync_steps(master, sim, 25)
    assert node.tpdo[1].wait_for_reception(1.0) is not None
    sync_steps(master, sim, 30)

    def at_end():
        tp = node.tpdo[1]
        return tp["Position Actual Value"].raw == 1200 and not tp["Statusword"].raw & 0x1000

    assert wait_for(at_end)
    tp = node.tpdo[1]
    assert decode_statusword(tp["Statusword"].raw) is State402.OPERATION_ENABLED
    assert tp["Statusword"].raw & 0x0400  # target reached
    assert tp["Interpolation Buffer.Interpolation Buffer Status"].raw & B.BUFFER_ENABLED
    assert sim.model.min_fill_while_active >= 2


def test_sdo_aborts_name_object_and_code(bus_pair):
    master, device = bus_pair
    SimDrive(device, 1)
    axis = Epos2Axis(master, 1)
    with pytest.raises(SdoError) as info:
        axis.write(SdoWrite(0x20C4, 2, 64, cod.UNSIGNED16))  # underflow level is 0..63
    assert info.value.abort_code == 0x06090031 and "0x20C4:02" in str(info.value)
    with pytest.raises(SdoAbortedError) as raw:
        axis.node.sdo.upload(0x20C1, 0)
    assert raw.value.code == 0x06010001  # write-only
    with pytest.raises(SdoAbortedError) as raw:
        axis.node.sdo.upload(0x2222, 0)
    assert raw.value.code == 0x06020000
    # the master refuses by itself what the drive does not have (nothing is sent)
    frames = len(device.log.with_id(0x601))
    with pytest.raises(ObjectNotOnDrive, match="0x6041:00 .Statusword. is ro"):
        axis.write(SdoWrite(0x6041, 0, 6, cod.UNSIGNED16, "statusword"))
    with pytest.raises(ObjectNotOnDrive, match="no sub-index 05"):
        axis.write(SdoWrite(0x1800, 5, 10, cod.UNSIGNED16, "event timer"))
    assert len(device.log.with_id(0x601)) == frames


U8, U16, U32 = cod.UNSIGNED8, cod.UNSIGNED16, cod.UNSIGNED32


@pytest.mark.parametrize(
    "index, sub, data, code",
    [
        (0x1800, 5, struct.pack("<H", 10), 0x06090011),  # the event timer an EPOS2 lacks
        (0x1400, 3, struct.pack("<H", 10), 0x06090011),
        (0x1016, 3, struct.pack("<I", 0), 0x06090011),
        (0x6040, 1, struct.pack("<H", 6), 0x06090011),  # a VAR has only sub 0
        (0x1804, 1, struct.pack("<I", 0x185), 0x06020000),
        (0x1A04, 0, b"\x00", 0x06020000),
        (0x6041, 0, struct.pack("<H", 6), 0x06010002),
        (0x1018, 1, struct.pack("<I", 0xFB), 0x06010002),
        (0x2003, 1, struct.pack("<H", 0x2200), 0x06010002),  # firmware: read-only
        (0x6060, 0, struct.pack("<h", 7), 0x06070010),  # INTEGER8 is 1 byte
        (0x1017, 0, b"\x64", 0x06070010),
        (0x20C4, 2, struct.pack("<H", 64), 0x06090031),
        (0x20C4, 3, struct.pack("<H", 0), 0x06090032),
        (0x607F, 0, struct.pack("<I", 30000), 0x06090031),
        (0x1005, 0, struct.pack("<I", 0x40000080), 0x06090031),  # SYNC: consumer only
        (0x60C0, 0, struct.pack("<h", 0), 0x06090031),  # fixed -1
        (0x60C4, 5, b"\x04", 0x06090032),  # fixed 8
        (0x1600, 0, b"\x09", 0x06090031),
        (0x1003, 0, b"\x01", 0x06090030),  # only 0 clears the history
        (0x6098, 0, struct.pack("<b", 37), 0x06090030),  # CiA 402's method 37: not an EPOS2's
        (0x6098, 0, struct.pack("<b", 3), 0x06090030),  # nor 3..6
        (0x6098, 0, struct.pack("<h", 35), 0x06070010),  # INTEGER8
        (0x1010, 1, struct.pack("<I", 0x12345678), 0x08000020),
        (0x1011, 1, struct.pack("<I", SAVE_SIGNATURE), 0x08000020),
    ],
)
def test_the_drive_refuses_what_a_real_epos2_refuses(bus_pair, index, sub, data, code):
    master, device = bus_pair
    SimDrive(device, 1)
    node = canopen.RemoteNode(1, build_epos2_od(1))
    node.sdo.RESPONSE_TIMEOUT = 0.5
    master.add_node(node)
    with pytest.raises(SdoAbortedError) as raw:
        node.sdo.download(index, sub, data)
    assert raw.value.code == code


def test_a_segmented_write_of_a_const_object_aborts_at_once(bus_pair):
    master, device = bus_pair
    SimDrive(device, 1)
    node = canopen.RemoteNode(1, build_epos2_od(1))
    master.add_node(node)
    with pytest.raises(SdoAbortedError) as raw:
        node.sdo.download(0x1008, 0, b"NOT AN EPOS", force_segment=True)
    assert raw.value.code == 0x06010002
    assert node.sdo.upload(0x1008, 0) == b"EPOS2"


def test_power_on_values_are_the_factory_ones(bus_pair):
    master, device = bus_pair
    SimDrive(device, 3, counts_per_rev=8000)
    axis = Epos2Axis(master, 3)
    assert axis.read(0x6060) == 1 and axis.mode_display() == 1  # profile position mode
    assert axis.read(0x6065) == 2000 and axis.read(0x607F) == 25000
    assert axis.read(0x60C0) == -1 and axis.read(0x60C2, 2) == -3
    assert axis.read(0x1018, 1) == 0xFB and axis.read(0x2003, 1) == 0x2126
    assert axis.read(0x2210, 1) == 2000  # encoder lines: a quarter of 8000 qc
    assert axis.read(0x1014) == 0x83 and axis.read(0x1800, 1) == 0x40000183
    assert axis.read(0x1801, 1) == 0xC0000283  # TPDO2..4 not valid
    assert axis.read(0x1600, 0) == 1 and axis.read(0x1600, 1) == 0x60400010
    assert axis.read(0x1016, 0) == 2 and axis.read(0x1016, 1) == 0
    assert axis.state() is State402.SWITCH_ON_DISABLED


def test_a_pvt_record_sent_to_the_factory_mapping_lands_in_the_controlword(bus_pair):
    """Factory RPDO1 is the controlword: a master that skips the PDO set-up writes garbage."""
    master, device = bus_pair
    sim = SimDrive(device, 1)
    axis = Epos2Axis(master, 1)
    axis.run(setup_writes())
    axis.nmt(NmtCommand.START)
    axis.send_record(encode_pvt(0x0006, 0, 10))  # position 6: low bytes 06 00 = shutdown
    barrier(axis)
    assert sim.model.fill_level == 0
    assert sim.model.controlword == 0x0006 and sim.model.state is State402.READY_TO_SWITCH_ON


def test_store_and_restore(bus_pair):
    master, device = bus_pair
    SimDrive(device, 1)
    axis = Epos2Axis(master, 1)
    axis.write(SdoWrite(0x6065, 0, 1234, U32))
    axis.write(SdoWrite(0x1017, 0, 20, U16))
    axis.write(SdoWrite(0x1010, 1, SAVE_SIGNATURE, U32, "save"))
    axis.write(SdoWrite(0x6065, 0, 999, U32))  # not saved
    axis.nmt(NmtCommand.RESET_NODE)
    assert wait_for(lambda: len(master.log.with_id(0x701)) == 2)
    assert axis.read(0x6065) == 1234 and axis.read(0x1017) == 20
    axis.write(SdoWrite(0x1011, 1, LOAD_SIGNATURE, U32, "restore"))
    assert axis.read(0x6065) == 1234  # until the next reset
    axis.nmt(NmtCommand.RESET_NODE)
    assert wait_for(lambda: len(master.log.with_id(0x701)) >= 3)
    assert axis.read(0x6065) == 2000 and axis.read(0x1017) == 0


def test_an_event_tpdo_is_sent_on_change_only(bus_pair):
    """Type 255 and no event timer: an idle drive is silent."""
    master, device = bus_pair
    sim = SimDrive(device, 1)
    axis = Epos2Axis(master, 1)
    event = PdoMapping("tpdo", 3, (PdoEntry(STATUSWORD, 16),), 255, inhibit_time_100us=50)
    axis.run(pdo_configuration_writes(event, 1))
    axis.nmt(NmtCommand.START)
    barrier(axis)
    assert wait_for(lambda: len(master.log.with_id(0x381)) == 1)  # the first, on start
    step(sim, 200)
    time.sleep(0.05)
    assert len(master.log.with_id(0x381)) == 1  # nothing changed: nothing sent
    axis.write(SdoWrite(0x6040, 0, 0x06, U16))  # statusword changes
    axis.write(SdoWrite(0x6040, 0, 0x0F, U16))  # ... twice within the 5 ms inhibit time
    assert wait_for(lambda: len(master.log.with_id(0x381)) == 2)
    step(sim, 6)  # once the inhibit time is over, the latest value goes out
    assert wait_for(lambda: len(master.log.with_id(0x381)) == 3)
    assert master.log.with_id(0x381)[-1] == struct.pack("<H", sim.model.statusword)


def test_a_sync_tpdo_reports_on_every_sync_while_idle(bus_pair):
    master, device = bus_pair
    sim = SimDrive(device, 1)
    axis = Epos2Axis(master, 1)
    axis.configure_pdos()  # the driver's layout: status TPDO1 on every SYNC
    axis.nmt(NmtCommand.START)
    barrier(axis)
    sync_steps(master, sim, 100)  # ten SYNCs, nothing changes
    assert wait_for(lambda: len(master.log.with_id(0x181)) == 10)
    assert len(set(master.log.with_id(0x181))) == 1
    assert len(master.log.with_id(0x281)) == 1  # TPDO2: every 10th SYNC


def test_consumer_heartbeat_expiry_stops_the_drive(bus_pair):
    """0x1016 watches node 127; without its heartbeat the drive quick-stops and faults."""
    master, device = bus_pair
    sim = SimDrive(device, 1, pdo_layout=DRIVER_PDO_LAYOUT)
    axis = Epos2Axis(master, 1)
    axis.set_consumer_heartbeat(127, 50)
    assert axis.read(0x1016, 1) == (127 << 16) | 50
    step(sim, 200)
    assert sim.model.state is State402.SWITCH_ON_DISABLED  # not started: no heartbeat yet
    axis.enable()
    for _ in range(10):  # the master's heartbeat, every 10 ms
        master.send_message(0x77F, b"\x05")
        barrier(axis)
        step(sim, 10)
    assert sim.heartbeat_events == 0 and sim.model.state is State402.OPERATION_ENABLED
    step(sim, 60)  # silence for longer than 50 ms
    assert sim.heartbeat_events == 1
    assert wait_for(lambda: axis.faults())
    assert axis.faults()[0].emcy_code == 0x8130
    assert sim.model.state is State402.FAULT
    with pytest.raises(SdoError) as info:  # two entries for one node: refused
        axis.write(SdoWrite(0x1016, 2, (127 << 16) | 80, U32))
    assert info.value.abort_code == 0x06040043


def test_consumer_heartbeat_expiry_mid_motion_ramps_down_with_0x6085(bus_pair):
    master, device = bus_pair
    sim = SimDrive(device, 1, pdo_layout=DRIVER_PDO_LAYOUT)
    axis = Epos2Axis(master, 1)
    axis.set_consumer_heartbeat(127, 30)
    axis.run(setup_writes())
    axis.nmt(NmtCommand.START)
    ramp = [PvtPoint(0, 0, 10)] + [PvtPoint(600 * k - 300, 1800, 10) for k in range(1, 30)]
    for p in ramp:
        axis.send_record(p.encode())
    master.send_message(0x77F, b"\x05")
    barrier(axis)
    start_ipm_by_sdo(axis)
    for _ in range(60):  # heartbeat stops: 30 ms later the fault reaction starts
        step(sim, 1)
        if sim.model.state is not State402.OPERATION_ENABLED:
            break
    assert sim.model.state is State402.FAULT_REACTION_ACTIVE
    at = sim.model.position_demand
    step(sim, 250)
    assert sim.model.state is State402.FAULT
    assert 3000 < sim.model.position_demand - at < 6000  # 1800 rpm to 0 at 10000 rpm/s: 5400 qc


def test_profile_position_mode_moves_on_the_ipm_start_bit(bus_pair):
    """Mode 1 (power-on): 0x001F moves the axis to 0x607A, so a forgotten 0x6060 = 7 shows."""
    master, device = bus_pair
    sim = SimDrive(device, 1)
    axis = Epos2Axis(master, 1)
    axis.write(SdoWrite(0x607A, 0, 3000, cod.INTEGER32))
    axis.enable()
    start_ipm_by_sdo(axis)  # 0x001F
    step(sim, 2000)
    assert axis.read(0x6064) == 3000 and axis.statusword() & 0x0400


def test_ignored_mode_writes_keep_the_display(bus_pair):
    master, device = bus_pair
    sim = SimDrive(device, 1)
    axis = Epos2Axis(master, 1)
    sim.ignore_mode_writes()
    axis.run(setup_writes()[:1])  # 0x6060 = 7, acknowledged
    assert axis.mode_display() == 1


def test_injected_sdo_refusal(bus_pair):
    master, device = bus_pair
    sim = SimDrive(device, 1)
    axis = Epos2Axis(master, 1)
    sim.refuse_sdo(0x6060, abort_code=0x0F00FFC0, count=1)
    with pytest.raises(SdoError) as info:
        axis.run(setup_writes())
    assert info.value.abort_code == 0x0F00FFC0 and info.value.index == 0x6060
    axis.run(setup_writes())  # refused once only
    assert sim.model.mode == 7


def test_silent_and_delayed_drive(bus_pair):
    master, device = bus_pair
    sim = SimDrive(device, 1)
    fast = Epos2Axis(master, 1, sdo_timeout=0.05)
    sim.set_silent()
    with pytest.raises(SdoError, match="No SDO response") as info:
        fast.read(0x6041)
    assert info.value.abort_code is None
    sim.set_silent(False)
    sim.delay_frames(0.15)
    with pytest.raises(SdoError):
        fast.read(0x6041)
    time.sleep(0.2)  # let the late answer pass
    fast.node.sdo.RESPONSE_TIMEOUT = 0.6
    start = time.monotonic()
    assert fast.read(0x6041) == 0x0040
    assert time.monotonic() - start >= 0.15


def test_emcy_and_recovery(bus_pair):
    master, device = bus_pair
    sim = SimDrive(device, 1)
    axis = Epos2Axis(master, 1)
    axis.enable()
    sim.inject_emcy(EmcyCode.FOLLOWING_ERROR)
    assert wait_for(lambda: axis.faults())
    fault = axis.faults()[0]
    assert (fault.node_id, fault.emcy_code, fault.description) == (1, 0x8611, "following error")
    with pytest.raises(DriveFault, match="0x8611"):
        axis.raise_if_faulted()
    assert axis.state() is State402.FAULT
    assert axis.read(0x1003, 1) == 0x8611 and axis.read(0x1001) & 0x01
    axis.enable()  # fault reset edge + enable
    assert axis.state() is State402.OPERATION_ENABLED
    assert wait_for(lambda: axis.node.emcy.log[-1].code == 0)  # error reset EMCY


def test_start_without_records_raises_ipm_emcy(bus_pair):
    master, device = bus_pair
    SimDrive(device, 1)
    axis = Epos2Axis(master, 1)
    axis.run(setup_writes())
    send_record_by_sdo(axis, encode_pvt(0, 0, 10))  # only one record
    start_ipm_by_sdo(axis)
    assert wait_for(lambda: axis.faults())
    entry = axis.node.emcy.log[-1]
    assert entry.code == 0xFF0C
    assert int.from_bytes(entry.data[:2], "little") & B.UNDERFLOW_ERROR
    assert axis.buffer_status() & B.UNDERFLOW_ERROR


def test_master_configures_the_factory_pdos(bus_pair):
    master, device = bus_pair
    sim = SimDrive(device, 1)
    axis = Epos2Axis(master, 1)
    axis.run(setup_writes())
    axis.configure_pdos()
    # the unused PDOs are switched off (the factory RPDO4 would take velocity frames);
    # RPDO3 is the synchronous controlword of the start
    assert axis.read(0x1402, 1) == 0x401 and axis.read(0x1402, 2) == 1
    assert axis.read(0x1602, 0) == 2 and axis.read(0x1602, 1) == 0x60400010
    assert axis.read(0x1602, 2) == 0x60840020
    assert axis.read(0x1403, 1) == 0x80000501
    assert axis.read(0x1802, 1) == 0xC0000381 and axis.read(0x1803, 1) == 0xC0000481
    axis.nmt(NmtCommand.START)
    axis.send_record(encode_pvt(0, 0, 10))
    barrier(axis)
    assert sim.model.fill_level == 1
    master.send_message(0x080, b"")  # the status TPDO comes with the SYNC
    assert wait_for(lambda: axis.status is not None)
    assert (
        axis.status.state is State402.OPERATION_ENABLED
        and axis.status.buffer_status & B.BUFFER_ENABLED
    )


def test_pdo_mapping_rules_are_enforced(bus_pair):
    master, device = bus_pair
    SimDrive(device, 1)
    axis = Epos2Axis(master, 1)
    with pytest.raises(SdoError) as info:  # mapping change while the PDO is valid
        axis.write(SdoWrite(0x1A00, 0, 0, cod.UNSIGNED8))
    assert info.value.abort_code == 0x06040043
    with pytest.raises(SdoError) as info:  # COB-ID change while valid
        axis.write(SdoWrite(0x1800, 1, 0x190, cod.UNSIGNED32))
    assert info.value.abort_code == 0x06090030
    axis.write(SdoWrite(0x1800, 1, 0x80000181, cod.UNSIGNED32))
    axis.write(SdoWrite(0x1A00, 0, 0, cod.UNSIGNED8))
    with pytest.raises(SdoError) as info:  # 0x607F is not mappable (0x6065 is, on EPOS2)
        axis.write(SdoWrite(0x1A00, 1, 0x607F0020, cod.UNSIGNED32))
    assert info.value.abort_code == 0x06040041
    axis.write(SdoWrite(0x1A00, 1, 0x60650020, cod.UNSIGNED32))


def test_synchronous_tpdo_on_every_second_sync(bus_pair):
    master, device = bus_pair
    sim = SimDrive(device, 1, initial_position=4242)
    axis = Epos2Axis(master, 1)
    sync_pdo = PdoMapping(
        "tpdo", 2, (PdoEntry(STATUSWORD, 16), PdoEntry(POSITION_ACTUAL_VALUE, 32)), trans_type=2
    )
    axis.run(pdo_configuration_writes(sync_pdo, 1))
    axis.nmt(NmtCommand.START)
    barrier(axis)
    for _ in range(6):
        master.send_message(0x080, b"")
    barrier(axis)
    assert wait_for(lambda: len(master.log.with_id(0x281)) == 3)
    assert master.log.with_id(0x281)[0] == struct.pack("<Hi", sim.model.statusword, 4242)


def test_reset_node_restores_defaults_and_boots(bus_pair):
    master, device = bus_pair
    SimDrive(device, 1)
    axis = Epos2Axis(master, 1)
    axis.write(SdoWrite(0x6065, 0, 123, cod.UNSIGNED32))
    assert axis.read(0x6065) == 123
    axis.nmt(NmtCommand.RESET_NODE)
    assert wait_for(lambda: len(master.log.with_id(0x701)) == 2)  # second boot-up
    assert axis.read(0x6065) == 2000


def test_end_record_written_by_sdo_finishes_without_error(bus_pair):
    master, device = bus_pair
    sim = SimDrive(device, 1)
    axis = Epos2Axis(master, 1)
    axis.run(setup_writes())
    for p in POINTS[:-1]:
        send_record_by_sdo(axis, p.encode())
    send_record_by_sdo(axis, end_record(1200))
    start_ipm_by_sdo(axis)
    step(sim, 60)
    assert axis.read(0x6064) == 1200 and axis.state() is State402.OPERATION_ENABLED
    assert axis.faults() == []


def test_resynchronisation_after_an_ipm_fault(bus_pair):
    from epos2_driver.protocol.ipm import resynchronisation_writes, start_writes

    master, device = bus_pair
    sim = SimDrive(device, 1, pdo_layout=DRIVER_PDO_LAYOUT)
    axis = Epos2Axis(master, 1)
    axis.run(setup_writes())
    axis.nmt(NmtCommand.START)
    for p in POINTS[:3]:  # no end record: runs dry after two segments, at 1800 rpm
        axis.send_record(p.encode())
    start_ipm_by_sdo(axis)
    step(sim, 30)
    assert axis.state() is State402.FAULT_REACTION_ACTIVE  # the quick stop ramp (0x605E = 2)
    step(sim, 250)
    assert axis.state() is State402.FAULT and axis.buffer_status() & B.UNDERFLOW_ERROR
    stopped_at = axis.read(0x6064)
    axis.run(resynchronisation_writes())
    assert axis.state() is State402.OPERATION_ENABLED
    status = axis.buffer_status()
    assert status & B.BUFFER_ENABLED and not status & (B.UNDERFLOW_ERROR | B.IP_MODE_ACTIVE)
    back = [
        PvtPoint(stopped_at, 0, 10),
        PvtPoint(stopped_at - 300, -900, 20),
        PvtPoint(stopped_at - 600, 0, 20),
        PvtPoint(stopped_at - 600, 0, 0),
    ]
    for p in back:
        axis.send_record(p.encode())
    axis.run(start_writes())
    step(sim, 50)
    assert axis.read(0x6064) == stopped_at - 600
    assert axis.state() is State402.OPERATION_ENABLED

"""Master side: streaming a trajectory to seven simulated drives, and the bus helper."""

import time
from dataclasses import replace

import pytest
from epos2_helpers import smooth_move

from epos2_driver.bus import connect_network, open_bus
from epos2_driver.errors import VCAN_HINT, BusUnavailableError, DriveFault
from epos2_driver.master import STREAM_IPM_PARAMETERS, BusProducers, Epos2Axis, IpmStreamer
from epos2_driver.protocol.cia402 import State402
from epos2_driver.protocol.od import MAX_FOLLOWING_ERROR
from epos2_driver.protocol.pdo_layout import DRIVER_PDO_LAYOUT
from epos2_driver.trajectory_check import validate_trajectory
from epos2_sim.sim_drive import SimClock, SimDrive

#: Sleep between two cycles of the streaming loop (2 ms, as these tests always used).
LOOP_PERIOD = 0.002


def make_rig(master, device, axes, enc, following_error=2000):
    """Drives commissioned with the driver's PDO layout, and the master's SYNC (10 ms)."""
    sims = [
        SimDrive(
            device,
            j + 1,
            counts_per_rev=a.counts_per_rev,
            initial_position=int(enc.counts[0, j]),
            following_time_constant=0.002,
            pdo_layout=DRIVER_PDO_LAYOUT,
            commissioning={MAX_FOLLOWING_ERROR: following_error},
        )
        for j, a in enumerate(axes)
    ]
    drives = [Epos2Axis(master, j + 1) for j in range(len(axes))]
    BusProducers(master, 127, sync_period=0.01, heartbeat_period=0).start()
    return sims, drives


def test_stream_seven_axes_in_lockstep(bus_pair, axes, joint_limits):
    master, device = bus_pair
    names, t, pos, vel = smooth_move(duration_s=1.0, step_ms=5)
    enc = validate_trajectory(names, t, pos, vel, axes, joint_limits)
    assert enc.n_records > 3 * 60  # needs several refills
    sims, drives = make_rig(master, device, axes, enc, following_error=5000)
    streamer = IpmStreamer(
        drives, STREAM_IPM_PARAMETERS, counts_per_rev=[a.counts_per_rev for a in axes]
    )
    with SimClock(sims):
        assert streamer.run(enc, loop_period=LOOP_PERIOD)
    for j, (sim, drive) in enumerate(zip(sims, drives)):
        m = sim.model
        assert drive.faults() == []
        assert m.state is State402.OPERATION_ENABLED and m.target_reached
        assert m.records_received == enc.n_records
        assert m.min_fill_while_active >= 2 and m.max_fill <= 60
        assert m.position_demand == enc.counts[-1, j]
        assert abs(m.position_actual - enc.counts[-1, j]) <= 2  # 2 ms following lag
        assert m.segments_completed == enc.n_points - 1
    assert streamer.flow.violations == []


def test_stream_stops_with_the_drive_fault(bus_pair, axes, joint_limits):
    master, device = bus_pair
    names, t, pos, vel = smooth_move(duration_s=0.8, step_ms=5)
    full = validate_trajectory(names, t, pos, vel, axes, joint_limits)
    enc = replace(
        full,
        joint_names=full.joint_names[:2],
        records=full.records[:2],
        counts=full.counts[:, :2],
        rpm=full.rpm[:, :2],
    )  # legs a and b only
    sims, drives = make_rig(master, device, axes[:2], enc, following_error=200)
    sims[1].set_jammed()  # leg_b cannot move: following error
    streamer = IpmStreamer(
        drives, STREAM_IPM_PARAMETERS, counts_per_rev=[a.counts_per_rev for a in axes]
    )
    with SimClock(sims):
        with pytest.raises(DriveFault) as info:
            streamer.run(enc, loop_period=LOOP_PERIOD)
        deadline = time.monotonic() + 1.0  # the fault reaction ramp, then Fault
        while sims[1].model.state is not State402.FAULT and time.monotonic() < deadline:
            time.sleep(0.01)
    assert info.value.node_id == 2 and info.value.emcy_code == 0x8611
    assert sims[1].model.state is State402.FAULT


def test_enable_recovers_from_fault(bus_pair):
    master, device = bus_pair
    sim = SimDrive(device, 3)
    axis = Epos2Axis(master, 3)
    sim.inject_emcy(0x2310)  # over-current
    assert axis.state() is State402.FAULT
    axis.enable()
    assert axis.state() is State402.OPERATION_ENABLED


def test_socketcan_without_kernel_support_gives_the_vcan_hint():
    try:
        bus = open_bus("socketcan", "vcan0")
    except BusUnavailableError as exc:
        assert "ip link add dev vcan0 type vcan; ip link set up vcan0" in str(exc)
        assert "interface='virtual'" in str(exc)
        assert isinstance(exc, OSError) and exc.interface == "socketcan"
        assert VCAN_HINT in str(exc)
    else:  # a machine with vcan0: nothing to check
        bus.shutdown()
        pytest.skip("vcan0 exists on this machine")


def test_unknown_interface_and_forbidden_multicast():
    with pytest.raises(BusUnavailableError, match="nosuch"):
        open_bus("nosuch", "x")
    with pytest.raises(ValueError, match="udp_multicast"):
        open_bus("udp_multicast", "239.74.163.2")


def test_connect_network_on_the_virtual_bus():
    a = connect_network("virtual", "epos2-master-net")
    b = connect_network("virtual", "epos2-master-net")
    try:
        got = []
        b.subscribe(0x123, lambda cob, data, ts: got.append(bytes(data)))
        a.send_message(0x123, b"\x01\x02")
        deadline = time.monotonic() + 1.0
        while not got and time.monotonic() < deadline:
            time.sleep(0.001)
        assert got == [b"\x01\x02"]
    finally:
        for net in (a, b):
            net.notifier.stop(0.1)
            net.bus.shutdown()


def test_pvt_rpdo_golden_frame_on_the_wire(bus_pair):
    """A PVT point goes out as one RPDO1 frame 0x200 + node id holding the 8 record bytes."""
    from epos2_driver.protocol.pvt import encode_pvt

    master, device = bus_pair
    axis = Epos2Axis(master, 3)
    axis.send_record(encode_pvt(-1000, -300, 10))
    axis.send_controlword_pdo(0x001F)
    deadline = time.monotonic() + 2.0
    while len(device.log.frames) < 2 and time.monotonic() < deadline:
        time.sleep(0.005)
    assert device.log.frames[0] == (0x203, bytes.fromhex("18 FC FF FF D4 FE FF 0A"))
    assert device.log.frames[1] == (0x303, bytes.fromhex("1F 00"))  # RPDO2: controlword 0x001F

"""A hung control loop stops SYNC and the master's heartbeat, and so the drives.

SYNC and the heartbeat come from a thread of the driver's process that the driver's monitor
loop keeps alive (:class:`epos2_driver.master.BusProducers`); the kernel's broadcast manager,
which ``send_periodic`` uses on SocketCAN, went on sending both for a process that no longer
ran, and the drives never noticed. Here the monitor loop is made to hang: within the
drives' consumer heartbeat time plus half of it, every simulated drive hears no master
heartbeat, signals EMCY 0x8130 and runs its fault reaction.
"""

import threading
import time

import can
from epos2_rig import active_rig

from epos2_driver.master import BusProducers
from epos2_driver.protocol.cia402 import State402
from epos2_driver.protocol.commands import SYNC_COB_ID
from epos2_driver.protocol.emcy_codes import EmcyCode
from hybrid_kinematics import load_robot

robot = load_robot()


class _Bus:
    """Where a BusProducers sends: the frames, with their time."""

    def __init__(self):
        self.sent = []

    def send(self, msg, timeout=None):
        self.sent.append((time.monotonic(), msg.arbitration_id))


class _Network:
    def __init__(self):
        self.bus = _Bus()


def _count(bus, can_id, since, until):
    return sum(1 for t, i in bus.sent if i == can_id and since <= t < until)


def test_the_producers_stop_when_the_control_loop_stops_kicking():
    net = _Network()
    producers = BusProducers(net, 127, 0.01, 0.05, stall_timeout=0.1)
    producers.start()
    try:
        time.sleep(0.2)  # not armed yet: no kick, no watch
        t0 = time.monotonic()
        assert _count(net.bus, SYNC_COB_ID, t0 - 0.2, t0) >= 10
        end = t0 + 0.3
        while time.monotonic() < end:  # the loop runs: kicks every 10 ms
            producers.kick()
            time.sleep(0.01)
        t1 = time.monotonic()
        assert _count(net.bus, SYNC_COB_ID, t0, t1) >= 20
        assert _count(net.bus, 0x77F, t0, t1) >= 4
        time.sleep(0.5)  # the loop hangs
        t2 = time.monotonic()
        assert producers.stalled
        assert _count(net.bus, SYNC_COB_ID, t1 + 0.15, t2) == 0
        assert _count(net.bus, 0x77F, t1 + 0.15, t2) == 0
        producers.kick()  # it runs again
        time.sleep(0.1)
        assert not producers.stalled
        assert _count(net.bus, SYNC_COB_ID, t2, time.monotonic()) >= 5
    finally:
        producers.stop()
    assert not producers.running


def test_a_full_queue_drops_a_periodic_frame_and_counts_it():
    class Full(_Bus):
        def send(self, msg, timeout=None):
            raise can.CanOperationError("Failed to transmit: No buffer space available", 105)

    net = _Network()
    net.bus = Full()
    producers = BusProducers(net, 127, 0.01, 0.0)
    producers.start()
    time.sleep(0.1)
    producers.stop()
    assert producers.dropped >= 5


def test_a_hung_monitor_loop_stops_the_drives(axes, joint_limits, request):
    rig = active_rig(axes, joint_limits, request, robot.home_joints, master_heartbeat_timeout=0.3)
    d = rig.driver
    time.sleep(0.3)
    assert all(s.model.state is State402.OPERATION_ENABLED for s in rig.sims.drives.values())
    hang = threading.Event()
    original = d._check_health

    def hung():
        hang.wait(5.0)  # the control loop hangs (e.g. a deadlock in the host)
        original()

    d._check_health = hung
    request.addfinalizer(hang.set)
    t_hang = time.monotonic()
    deadline = t_hang + 2.0
    while time.monotonic() < deadline and not all(
        s.model.state in (State402.FAULT, State402.FAULT_REACTION_ACTIVE)
        for s in rig.sims.drives.values()
    ):
        time.sleep(0.01)
    stopped_after = time.monotonic() - t_hang
    print(f"\nall drives stopped {stopped_after:.3f} s after the monitor loop hung")
    for n, sim in rig.sims.drives.items():
        assert sim.model.state in (State402.FAULT, State402.FAULT_REACTION_ACTIVE), (
            n,
            stopped_after,
        )
        assert EmcyCode.CAN_LIFE_GUARD in sim.model.error_history, (n, sim.model.error_history)
    # the stall watch (0.15 s) plus the drives' heartbeat time (0.3 s), and the monitor period
    assert stopped_after < 0.3 + 0.15 + 0.3, stopped_after

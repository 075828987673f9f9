"""The bus as the driver uses it: admission before the first frame, pacing, a stuck queue.

The driver (epos2_rig.Rig) sends through the simulated SocketCAN interface
(epos2_sim.sim_bus.SimSocketcanBus: a bounded transmit queue drained at the bit rate,
ENOBUFS when full, the drives' TPDOs holding the wire) with its pacer, to seven strict
simulated drives.
"""

import time

import numpy as np
import pytest
from epos2_rig import RELAXED, Rig, move

from epos2_driver.errors import TrajectoryRejected
from epos2_driver.motion import MotionState
from epos2_driver.pacing import pacer_backlog
from epos2_driver.protocol.cia402 import State402


@pytest.fixture
def make_rig(axes, joint_limits):
    rigs = []

    def make(**kw):
        config = dict(RELAXED)
        config.update(kw)
        rig = Rig(axes, joint_limits, **config)
        rigs.append(rig)
        rig.driver.configure()
        rig.driver.activate()
        return rig

    yield make
    for rig in rigs:
        rig.bus.resume()
        rig.close()


def _positions(rig):
    return np.array([s.model.position_demand for s in rig.sims.drives.values()])


def _wait_stopped(rig, timeout=3.0):
    """Every drive at rest and no longer interpolating; returns the states."""
    deadline = time.monotonic() + timeout
    p0 = _positions(rig)
    while True:
        time.sleep(0.15)
        p1 = _positions(rig)
        moving = [k + 1 for k in range(7) if p1[k] != p0[k]]
        idle = all(not s.model.ip_active for s in rig.sims.drives.values())
        if not moving and idle:
            return [s.model.state for s in rig.sims.drives.values()]
        assert time.monotonic() < deadline, f"drives {moving} still moving"
        p0 = p1


def test_at_1_mbit_a_1_ms_input_becomes_5_ms_knots_the_bus_carries(make_rig):
    """The driver's knots are at least 5 ms apart (resample.MIN_STEP_MS): 30.4 % of the bus."""
    rig = make_rig()
    d = rig.driver
    enc = d.validate(*move(step_ms=1, scale=0.5))  # plan and validate, no frame
    assert int(enc.segment_ms[1:].min()) == 5
    admission = d.config.bus_budget.assess(enc.segment_ms[1:])
    assert admission.admitted and admission.load.percent == pytest.approx(30.365)


def test_at_250_kbit_short_knots_are_refused_before_the_first_frame(make_rig):
    rig = make_rig(bitrate=250_000)
    d = rig.driver
    assert rig.bus.bitrate == 250_000 and rig.network.pacer.bitrate == 250_000
    before = len(rig.pvt_frames())
    with pytest.raises(TrajectoryRejected) as info:
        d.submit(*move(step_ms=10))  # trajectory_server's default knots
    status = d.motion_status
    assert status.state == MotionState.REJECTED and str(info.value) in status.reason
    for part in (
        "trajectory rejected: the CAN bus cannot carry it",
        "7 drives need 83.7 % of the 250 kbit/s bus",
        "1,650 frames/s",
        "at most 80 % of the bus is admitted",
        "the shortest segment period that fits is 12 ms",
    ):
        assert part in status.reason, status.reason
    with pytest.raises(TrajectoryRejected, match="121.5 % of the 250 kbit/s bus"):
        d.submit(*move(step_ms=1, scale=0.5))  # 5 ms knots
    time.sleep(0.05)
    assert len(rig.pvt_frames()) == before, "a rejected trajectory sent a PVT frame"
    # the period the reason names is admitted; a longer one (63 % of the bus, leaving the
    # pacer room for the refills on a loaded test machine) streams at the simulated 250 kbit/s
    assert d.validate(*move(duration=0.96, step_ms=12)).n_points == 81
    d.submit(*move(duration=1.0, step_ms=20))
    status = d.wait(10)
    assert status.state == MotionState.FINISHED, status.reason
    assert rig.network.pacer.stats.failures == 0


@pytest.mark.parametrize("tx_queue_length", [10, 128])
def test_the_paced_driver_streams_seven_drives(make_rig, tx_queue_length):
    rig = make_rig(tx_queue_length=tx_queue_length)
    pacer = rig.network.pacer
    assert pacer.backlog == pacer_backlog(tx_queue_length, 1_000_000)
    names, t, pos, vel = move(duration=1.5, step_ms=10)
    rig.driver.submit(names, t, pos, vel)
    status = rig.driver.wait(15)
    assert status.state == MotionState.FINISHED, status.reason
    n_records = len(t) + 1  # the knots and the end record
    for sim in rig.sims.drives.values():
        assert sim.model.records_received == n_records
        assert sim.model.min_fill_while_active >= 2
    stats, queue = pacer.stats, rig.bus.stats
    assert stats.failures == 0 and queue.peak <= tx_queue_length
    # every ENOBUFS the interface answered was retried and the frame then accepted
    assert stats.queue_full == queue.refused
    if tx_queue_length >= pacer.quiet_tx_queue_length:
        # the commissioned queue never fills: no ENOBUFS, every SYNC and heartbeat sent
        assert queue.refused == 0 and queue.periodic_dropped == 0, queue
    else:
        # SocketCAN's default of 10: while the drives' TPDOs hold the wire the queue can fill;
        # a periodic frame that finds it full is dropped (as the kernel's broadcast manager
        # drops it), rarely: the drives skip one status report
        assert queue.periodic_dropped <= max(2, queue.periodic // 50), queue


def test_the_prefill_leaves_at_the_paced_rate(make_rig):
    rig = make_rig()
    names, t, pos, vel = move(duration=2.0, step_ms=10)
    start = len(rig.pvt_frames())
    rig.driver.submit(names, t, pos, vel)
    deadline = time.monotonic() + 5.0
    while len(rig.pvt_frames()) < start + 420 and time.monotonic() < deadline:
        time.sleep(0.01)
    prefill = rig.pvt_frames()[start : start + 420]
    assert len(prefill) == 420
    span = prefill[-1][2] - prefill[0][2]
    backlog = rig.network.pacer.backlog
    # no faster than the pacer lets frames go: (420 - backlog - 1) x 135 us / share
    share = rig.network.pacer.share
    assert share == pytest.approx(0.95 - rig.driver.config.bus_budget.background_fraction)
    assert span >= (420 - backlog - 1) * 135e-6 / share * 0.98, span
    assert rig.driver.wait(10).state == MotionState.FINISHED


def test_a_queue_that_never_drains_ends_in_a_fault_and_the_drives_stop(make_rig):
    rig = make_rig(tx_queue_length=10)
    d = rig.driver
    names, t, pos, vel = move(duration=3.0, step_ms=10)
    d.submit(names, t, pos, vel)
    deadline = time.monotonic() + 5.0
    while d.motion_status.points_sent < 80 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert d.motion_status.state == MotionState.MOVING, (
        d.motion_status.reason,
        rig.network.pacer.stats,
        rig.bus.stats,
    )
    rig.bus.stall()  # nothing leaves the interface any more (as on a bus nobody acknowledges)
    deadline = time.monotonic() + 3.0
    while d.motion_status.state == MotionState.MOVING and time.monotonic() < deadline:
        time.sleep(0.01)
    status = d.motion_status
    assert status.state == MotionState.FAULT, status
    assert "transmit queue" in status.reason and "ENOBUFS" in status.reason, status.reason
    assert status.points_sent < status.points_total
    assert rig.network.pacer.stats.failures >= 1
    # the drives stop on their own: no records (FIFO underflow) and no master heartbeat
    states = _wait_stopped(rig)
    assert all(s is not State402.OPERATION_ENABLED for s in states), states
    # once the interface sends again (and the frames it held went out), the drives recover
    rig.bus.resume()
    time.sleep(0.5)
    d.recover()
    assert d.motion_status.state == MotionState.IDLE
    d.submit(*move(home=d.positions()))
    assert d.wait(10).state == MotionState.FINISHED


def test_a_queue_stuck_before_the_start_fails_the_motion_naming_the_queue(make_rig):
    rig = make_rig(tx_queue_length=10)
    d = rig.driver
    rig.bus.stall()
    started = time.monotonic()
    d.submit(*move())  # validated and accepted: the set-up's first SDO cannot leave
    status = d.wait(5)
    assert status.state == MotionState.FAULT, status
    assert status.node_id == 0 and status.points_sent == 0
    assert status.reason.startswith(f"CAN interface '{rig.channel}' kept its transmit queue full")
    assert "No buffer space available [Error Code 105]" in status.reason
    assert "halt failed for drive(s) [1, 2, 3, 4, 5, 6, 7]" in status.reason
    assert time.monotonic() - started < 2.0  # 0.1 s of retries, then 7 x 5 ms for the halts
    # the SDO request, the seven coordinated halts (RPDO3) and their SYNC; no RPDO2 fallback
    assert rig.network.pacer.stats.failures == 9
    rig.bus.resume()
    # the frames the stuck queue held (the SDO request among them) go out now, as a kernel
    # queue's would: let the stale answer arrive before recover's first SDO (canopen drops it)
    time.sleep(0.5)
    d.recover()
    d.submit(*move())
    assert d.wait(10).state == MotionState.FINISHED

"""The device-driver layer (epos2_driver.driver) against seven simulated drives.

Faults: a drive that stops answering, an EMCY, a buffer underflow during a motion, a stream
while not active; each stops every drive, names the drive and the reason, sends no further
points, and ~recover brings the drives back.
"""

import time

import numpy as np
import pytest
from epos2_helpers import smooth_move
from epos2_rig import HOME, RELAXED, Rig, move

from epos2_driver.errors import DriverStateError, DrivesNotResponding, TrajectoryRejected
from epos2_driver.motion import MotionState
from epos2_driver.protocol.cia402 import State402


@pytest.fixture
def rig(axes, joint_limits):
    r = Rig(axes, joint_limits, **RELAXED)
    yield r
    r.close()


@pytest.fixture
def strict_rig(axes, joint_limits):
    r = Rig(axes, joint_limits)
    yield r
    r.close()


def test_stream_tracks_the_commanded_points(rig):
    d = rig.driver
    d.configure()
    d.activate()
    assert d.lifecycle_state == "active"
    assert np.allclose(d.positions(), HOME, atol=1e-5)
    names, t, pos, vel = move()
    d.submit(names, t, pos, vel)
    status = d.wait(10)
    assert status.state == MotionState.FINISHED, status.reason
    assert status.points_sent == status.points_total == len(t)
    time.sleep(0.05)
    assert np.allclose(d.positions(), pos[-1], atol=2e-5)
    for sim in rig.sims.drives.values():
        assert sim.model.min_fill_while_active >= 2 and sim.model.max_fill <= 64
    # A second motion back, from where the first ended.
    names, t, pos2, vel = move(home=pos[-1], sign=-1.0)
    d.submit(names, t, pos2, vel)
    assert d.wait(10).state == MotionState.FINISHED
    assert d.trajectories_done == 2


def test_rejected_trajectory_sends_no_frame(rig):
    d = rig.driver
    d.configure()
    d.activate()
    names, t, pos, vel = move()
    before = len(rig.pvt_frames())
    bad = pos.copy()
    bad[5, 1] = 0.5  # leg_b beyond 0.390 m
    with pytest.raises(TrajectoryRejected):
        d.submit(names, t, bad, vel)
    assert d.motion_status.state == MotionState.REJECTED and "leg_b" in d.motion_status.reason
    far = np.array(pos) + np.array(
        [0.02, 0, 0, 0, 0, 0, 0]
    )  # does not start at the current position
    with pytest.raises(TrajectoryRejected, match="leg_a"):
        d.submit(names, t, far, vel)
    time.sleep(0.05)
    assert len(rig.pvt_frames()) == before, (
        "a rejected trajectory must not put a single PVT frame on the bus"
    )


def test_stream_refused_when_not_active(rig):
    d = rig.driver
    names, t, pos, vel = move()
    with pytest.raises(DriverStateError, match="unconfigured"):
        d.submit(names, t, pos, vel)
    d.configure()
    with pytest.raises(DriverStateError, match="inactive"):
        d.submit(names, t, pos, vel)
    assert d.motion_status.state == MotionState.REJECTED
    assert rig.pvt_frames() == []


def test_configure_names_every_silent_drive(axes, joint_limits):
    r = Rig(axes, joint_limits, sdo_timeout=0.05)
    try:
        r.sims.drives[2].set_silent()
        r.sims.drives[6].set_silent()
        with pytest.raises(DrivesNotResponding) as info:
            r.driver.configure()
        assert info.value.node_ids == [2, 6]
        assert "drive 2 (leg_b)" in str(info.value) and "drive 6 (wrist_3)" in str(info.value)
        assert r.driver.lifecycle_state == "unconfigured"
    finally:
        r.close()


def _stop_positions(rig):
    return np.array([s.model.position_demand for s in rig.sims.drives.values()])


def _assert_stopped(rig, skip=()):
    """No further PVT frame goes out, and every drive decelerates to rest (halt ramp)."""
    n = len(rig.pvt_frames())
    deadline = time.monotonic() + 2.0
    p0 = _stop_positions(rig)
    while True:
        time.sleep(0.15)
        p1 = _stop_positions(rig)
        moving = [k + 1 for k in range(7) if k + 1 not in skip and p1[k] != p0[k]]
        if not moving:
            break
        assert time.monotonic() < deadline, f"drives {moving} still moving 2 s after the fault"
        p0 = p1
    assert len(rig.pvt_frames()) == n, "points were sent after the fault"
    for node_id, sim in rig.sims.drives.items():
        if node_id not in skip:
            assert not sim.model.ip_active, f"drive {node_id} still interpolating"


def test_heartbeat_loss_halts_every_drive_and_recover(strict_rig):
    rig = strict_rig
    d = rig.driver
    d.configure()
    d.activate()
    names, t, pos, vel = move(duration=2.0)
    d.submit(names, t, pos, vel)
    time.sleep(0.4)
    rig.sims.drives[3].set_silent()
    status = d.wait(5)
    assert status.state == MotionState.FAULT
    assert status.node_id == 3 and status.joint == "leg_c"
    assert "stopped answering" in status.reason and "all drives halted" in status.reason
    _assert_stopped(rig, skip=(3,))
    with pytest.raises(DriverStateError, match="recover"):
        d.submit(*move(home=d.positions()))
    with pytest.raises(DrivesNotResponding, match="drive 3"):
        d.recover()
    rig.sims.drives[3].set_silent(False)
    d.recover()
    assert d.motion_status.state == MotionState.IDLE
    for sim in rig.sims.drives.values():
        assert sim.model.state is State402.OPERATION_ENABLED
    # and it moves again, from where it stopped
    names, t, pos, vel = move(home=d.positions())
    d.submit(names, t, pos, vel)
    assert d.wait(10).state == MotionState.FINISHED


def test_emcy_halts_every_drive(rig):
    d = rig.driver
    d.configure()
    d.activate()
    d.submit(*move(duration=2.0))
    time.sleep(0.3)
    rig.sims.drives[5].inject_emcy(0x4210)  # over-temperature
    status = d.wait(5)
    assert status.state == MotionState.FAULT
    assert status.node_id == 5 and "0x4210" in status.reason
    _assert_stopped(rig, skip=(5,))
    reports = {r.node_id: r for r in d.reports()}
    assert reports[5].last_emcy is not None and reports[5].last_emcy.emcy_code == 0x4210
    d.recover()
    assert rig.sims.drives[5].model.state is State402.OPERATION_ENABLED


def test_buffer_underflow_during_motion_halts_every_drive(rig, monkeypatch):
    """Frames to one drive are lost: its FIFO runs dry, it raises 0xFF0C, everything stops."""
    d = rig.driver
    d.configure()
    d.activate()
    axis4 = d.axes[3]
    sent = {"n": 0}
    original = axis4.send_record

    def lossy(record):
        sent["n"] += 1
        if sent["n"] <= 70:
            original(record)

    monkeypatch.setattr(axis4, "send_record", lossy)
    d.submit(*move(duration=2.0))
    status = d.wait(6)
    assert status.state == MotionState.FAULT, status
    assert status.node_id == 4 and "0xFF0C" in status.reason, status.reason
    _assert_stopped(rig, skip=(4,))
    monkeypatch.setattr(axis4, "send_record", original)
    d.recover()
    assert d.motion_status.state == MotionState.IDLE


def test_halt_stops_motion(rig):
    d = rig.driver
    d.configure()
    d.activate()
    d.submit(*move(duration=2.0))
    time.sleep(0.3)
    d.halt()
    assert d.motion_status.state == MotionState.HALTED
    _assert_stopped(rig)
    d.recover()
    d.submit(*move(home=d.positions()))
    assert d.wait(10).state == MotionState.FINISHED


@pytest.mark.parametrize("n_points", [2, 3, 10, 14])
def test_short_trajectories_start_and_finish(rig, n_points):
    """Fewer points than the underflow warning level: the exact prefill still allows the start."""
    d = rig.driver
    d.configure()
    d.activate()
    names, t, pos, vel = smooth_move(
        (n_points - 1) * 0.1,
        100,
        home=HOME,
        amplitude=np.array((1e-4, -1e-4, 1e-4, 2e-3, 2e-3, -2e-3, 2e-3)),
    )
    assert len(t) == n_points
    d.submit(names, t, pos, vel)
    status = d.wait(10)
    assert status.state == MotionState.FINISHED, status.reason
    time.sleep(0.05)
    assert np.allclose(d.positions(), pos[-1], atol=2e-5)


def test_driver_that_falls_behind_stops_the_axes(rig, monkeypatch):
    """A stalled dispatch loop is detected from the clock and every drive is halted."""
    from epos2_driver.master import IpmStreamer

    d = rig.driver
    d.configure()
    d.activate()
    calls = {"n": 0}
    original = IpmStreamer.service

    def stalling(self):
        calls["n"] += 1
        if calls["n"] == 40:
            time.sleep(0.9)  # longer than the ~0.45 s of records still queued
        return original(self)

    monkeypatch.setattr(IpmStreamer, "service", stalling)
    d.submit(*move(duration=2.0))
    status = d.wait(8)
    assert status.state == MotionState.FAULT, status
    assert "cannot keep up" in status.reason, status.reason
    _assert_stopped(rig, skip=())


def test_recover_after_a_drive_reboot(rig):
    """A drive that lost power comes back with default heartbeat and PDOs: recover rewrites it."""
    d = rig.driver
    d.configure()
    d.activate()
    rig.sims.drives[2].boot()  # power cycle: heartbeat 0x1017 back to 0, pre-operational
    deadline = time.monotonic() + 3.0
    while d.motion_status.state != MotionState.FAULT:
        assert time.monotonic() < deadline, "the reboot went unnoticed"
        time.sleep(0.02)
    assert d.motion_status.node_id == 2
    d.recover()
    time.sleep(1.2)  # longer than the heartbeat timeout: the drive must keep answering
    assert d.motion_status.state == MotionState.IDLE, d.motion_status
    d.submit(*move(home=d.positions()))
    assert d.wait(10).state == MotionState.FINISHED


def test_cleanup_switches_the_power_stage_off(rig):
    d = rig.driver
    d.configure()
    d.activate()
    d.cleanup()
    time.sleep(0.05)
    for sim in rig.sims.drives.values():
        assert sim.model.state is State402.READY_TO_SWITCH_ON


def test_driver_rejects_a_trajectory_beyond_the_acceleration_limits(rig):
    d = rig.driver
    d.configure()
    d.activate()
    names, t, pos, vel = smooth_move(
        0.5, 10, home=HOME, amplitude=np.array((0, 0, 0, 0, 0, 0.3, 0))
    )
    with pytest.raises(TrajectoryRejected, match="wrist_3.*acceleration limit"):
        d.submit(names, t, pos, vel)
    assert d.motion_status.state == MotionState.REJECTED
    time.sleep(0.05)
    assert rig.pvt_frames() == []


def _one_smooth_motion(rig):
    """Every simulated drive ran one motion without an underflow or a fault."""
    for node_id, sim in rig.sims.drives.items():
        m = sim.model
        assert m.error_history == [], (node_id, m.error_history)
        assert m.min_fill_while_active is not None and m.min_fill_while_active >= 2
        assert m.state is State402.OPERATION_ENABLED and not m.ip_active


def test_a_new_trajectory_replaces_the_running_one_from_the_splice(rig):
    """JTC semantics: the new trajectory takes over where the drives are, in the same stream."""
    d = rig.driver
    d.configure()
    d.activate()
    names, t, pos, vel = move(duration=3.0, step_ms=20)
    d.submit(names, t, pos, vel)
    first = d.motion_status.seq
    time.sleep(0.8)
    # positions only, first point 1.6 s ahead: back to the start. The splice is reserved
    # three planning times ahead, so on a loaded machine the segment to the first point is
    # shorter; 1.6 s keeps it inside the acceleration limits (1.2 s reached 0.105 > 0.1 m/s^2).
    names, tb, pb, _ = smooth_move(1.5, 20, home=pos[100], amplitude=np.array(HOME) - pos[100])
    plan = d.submit(names, tb + 1.6, pb, None)
    assert plan is not None and plan.velocities_derived
    second = d.motion_status.seq if d.motion_status.seq != first else first + 1
    status = d.wait(10)
    assert status.state == MotionState.FINISHED and status.seq == second, status
    replaced = [s for s in rig.statuses if s.state == MotionState.REPLACED]
    assert [(s.seq, s.active_seq) for s in replaced] == [(first, second)]
    time.sleep(0.05)
    assert np.allclose(d.positions(), HOME, atol=2e-5)
    _one_smooth_motion(rig)
    ends = [f for f in rig.pvt_frames() if f[0] == 0x201 and f[1][7] == 0]
    assert len(ends) == 1, "the replacement was not spliced into the running stream"


def test_an_empty_trajectory_stops_the_running_one_smoothly(rig):
    d = rig.driver
    d.configure()
    d.activate()
    names, t, pos, vel = move(duration=3.0, step_ms=20)
    d.submit(names, t, pos, vel)
    time.sleep(1.2)
    d.submit(names, [], np.zeros((0, 7)), None)
    status = d.wait(10)
    assert status.state == MotionState.FINISHED and "stopped (empty trajectory)" in status.reason
    time.sleep(0.05)  # the simulated axes follow with a 2 ms lag
    here = d.positions()
    assert not np.allclose(here, pos[-1], atol=1e-3)
    time.sleep(0.2)
    assert np.allclose(d.positions(), here, atol=1e-9)
    _one_smooth_motion(rig)
    # idle: nothing to stop
    assert d.submit(names, [], np.zeros((0, 7)), None) is None
    assert "no motion to stop" in d.motion_status.reason


def test_a_late_start_of_a_stamped_trajectory_is_in_its_moving_status(axes, joint_limits):
    # No latency allowed for the set-up: the driver means to start at once (holding the start
    # until the stamp, 0.3 s ahead) but the drives' set-up comes first, and the MOVING statuses
    # say how late, so that a client can follow the drives' time line
    # (stamp + start_late); the final status keeps it too.
    r = Rig(axes, joint_limits, start_latency=0.0, **RELAXED)
    try:
        d = r.driver
        d.configure()
        d.activate()
        names, t, pos, vel = move()
        d.submit(names, t, pos, vel, start_delay=0.3)
        assert d.wait(10).state == MotionState.FINISHED
        moving = [s for s in r.statuses if s.state == MotionState.MOVING]
        assert moving[0].start_late == 0.0  # before the start: not known yet
        late = {s.start_late for s in moving[1:]}
        assert len(late) == 1 and 0.0 < late.pop() < 1.0
        # on time: a stamp far enough ahead
        n = len(r.statuses)
        names, t, pos2, vel = move(home=pos[-1], sign=-1.0)
        d.submit(names, t, pos2, vel, start_delay=1.0)
        assert d.wait(10).state == MotionState.FINISHED
        moving = [s for s in r.statuses[n:] if s.state == MotionState.MOVING]
        assert moving and max(s.start_late for s in moving) < 0.05
    finally:
        r.close()

"""The driver on drives as strict as real EPOS2s (issue 9, items 1, 2, 3, 7 and 8).

Each test runs the driver against seven simulated drives that have only what a real EPOS2
has (the facts table), start with the factory values and refuse what a real drive refuses.
"""

import time

import numpy as np
import pytest
from epos2_helpers import smooth_move
from epos2_rig import HOME, RELAXED, Rig, move, sdo_writes

from epos2_driver.diagnostics import ERROR, drive_entry
from epos2_driver.errors import (
    CommissioningMismatch,
    ConfigError,
    DriverStateError,
    ModeError,
    TrajectoryRejected,
)
from epos2_driver.motion import MotionState
from epos2_driver.protocol.cia402 import State402
from epos2_driver.protocol.commissioning import parse_overrides
from epos2_driver.protocol.od import (
    ENCODER_PULSES,
    MAX_ACCELERATION,
    MAX_PROFILE_VELOCITY,
    MOTOR_MAX_SPEED,
    SOFTWARE_VERSION,
    VELOCITY_NOTATION,
)

#: Objects of the drives' commissioning the driver must never write (without an override).
COMMISSIONING = {
    (0x6065, 0),
    (0x607D, 1),
    (0x607D, 2),
    (0x607F, 0),
    (0x60C5, 0),
    (0x6081, 0),
    (0x6083, 0),
    (0x6084, 0),
    (0x6085, 0),
    (0x605E, 0),
    (0x6007, 0),
    (0x6410, 4),
    (0x2210, 1),
    (0x608B, 0),
}


@pytest.fixture
def rig(axes, joint_limits):
    r = Rig(axes, joint_limits, **RELAXED)
    yield r
    r.close()


def _rig(request, axes, joint_limits, commissioning=None, **config):
    r = Rig(axes, joint_limits, commissioning=commissioning, **{**RELAXED, **config})
    request.addfinalizer(r.close)
    return r


def _written(rig):
    return {node: sdo_writes(rig.frames, node) for node in range(1, 8)}


# ----------------------------------------------------------------------- 1. PDO configuration
def test_pdo_configuration_writes_only_what_the_drive_has(rig):
    d = rig.driver
    d.configure()  # would abort 0x06090011 on the first TPDO if sub-index 5 were written
    for node, writes in _written(rig).items():
        subs = {(i, s) for i, s, _ in writes}
        for comm in range(0x1800, 0x1804):
            assert (comm, 5) not in subs and (comm, 4) not in subs, node
        for comm in range(0x1400, 0x1404):
            assert not {(comm, 3), (comm, 5)} & subs, node
        # unused PDOs switched off, the status TPDO on every SYNC
        values = {(i, s): v for i, s, v in writes}
        assert values[(0x1403, 1)] & 1 << 31 and not values[(0x1402, 1)] & 1 << 31
        assert values[(0x1402, 2)] == 1  # RPDO3, the start's controlword, on the next SYNC
        assert values[(0x1802, 1)] & 1 << 31 and values[(0x1803, 1)] & 1 << 31
        assert values[(0x1800, 2)] == 1
    sim = rig.sims.drives[1]
    assert sim.node.sdo.upload(0x1800, 0) == b"\x03"  # sub 0: 3, as the DCF says


# ----------------------------------------------------------------------- 2. supervision
def test_an_idle_healthy_driver_stays_healthy_and_a_silent_drive_is_detected(axes, joint_limits):
    r = Rig(axes, joint_limits)  # the default timeouts: 0.15 s status, 0.35 s heartbeat
    try:
        d = r.driver
        d.configure()
        d.activate()
        t0 = time.monotonic()
        time.sleep(3.0)  # nothing moves: event TPDOs would be silent, SYNC ones are not
        assert d.motion_status.state == MotionState.IDLE, d.motion_status.reason
        assert all(not rep.lost for rep in d.reports())
        syncs = [f for f in r.frames if f[0] == 0x080 and f[2] > t0]
        assert 250 <= len(syncs) <= 320  # 10 ms SYNC
        for axis in d.axes:
            assert time.monotonic() - axis.status.time < 0.1  # a status TPDO every SYNC
        r.sims.drives[4].set_silent()
        silent = time.monotonic()
        deadline = silent + 1.0
        while d.motion_status.state != MotionState.FAULT:
            assert time.monotonic() < deadline, "the silent drive went unnoticed"
            time.sleep(0.01)
        assert time.monotonic() - silent < 0.5
        status = d.motion_status
        assert status.node_id == 4 and "no status TPDO" in status.reason, status.reason
    finally:
        r.close()


# ----------------------------------------------------------------------- 3. commissioning
def test_the_drives_commissioning_is_read_reported_and_never_written(rig):
    d = rig.driver
    d.configure()
    d.activate()
    d.submit(*move())
    assert d.wait(10).state == MotionState.FINISHED
    for node, writes in _written(rig).items():
        touched = {(i, s) for i, s, _ in writes} & COMMISSIONING
        assert not touched, f"drive {node} got commissioning writes {touched}"
    leg_a, wrist_1 = d.commissioning[0], d.commissioning[3]
    assert leg_a.max_following_error == 2000 and leg_a.quick_stop_deceleration == 10000
    assert leg_a.max_profile_velocity == 5670 and leg_a.max_acceleration == 16200
    assert wrist_1.encoder_pulses == 2000 and wrist_1.firmware_version == 0x2126
    assert (leg_a.min_position_limit, leg_a.max_position_limit) == (-350000, 8000)
    report = d.reports()[0]
    values = dict(drive_entry(report, "/epos2_driver", d.motion_status).values)
    assert values["max_profile_velocity"] == "5670 rpm (0x607F:00)"
    assert values["firmware_version"] == "0x2126 (0x2003:01)"
    assert values["quick_stop_deceleration"] == "10000 rpm/s (0x6085:00)"
    assert values["commissioning_problems"] == ""


@pytest.mark.parametrize(
    "values, match",
    [
        ({MAX_PROFILE_VELOCITY: 400}, r"wrist_1.*above the max profile velocity 0x607F = 400 rpm"),
        ({MOTOR_MAX_SPEED: 400}, r"wrist_1.*maximal motor speed 0x6410:04 = 400 rpm of drive 4"),
        ({MAX_ACCELERATION: 1000}, r"wrist_1.*max acceleration 0x60C5 = 1000 rpm/s of drive 4"),
    ],
)
def test_a_trajectory_beyond_a_drives_own_limits_is_rejected_before_streaming(
    request, axes, joint_limits, values, match
):
    """wrist_1 peaks at 0.55 rad/s (525 rpm) and 1.73 rad/s^2 (1650 rpm/s) in this move: within
    the joint limits (1 rad/s, 2 rad/s^2), beyond the lowered commissioning of drive 4."""
    r = _rig(request, axes, joint_limits, commissioning={4: values})
    d = r.driver
    d.configure()
    d.activate()
    fast = smooth_move(1.0, 10, home=HOME, amplitude=np.array((0, 0, 0, 0.35, 0, 0, 0)))
    with pytest.raises(TrajectoryRejected, match=match):
        d.submit(*fast)
    assert d.motion_status.state == MotionState.REJECTED
    time.sleep(0.05)
    assert r.pvt_frames() == []


def test_overrides_are_written_only_when_asked_and_logged(request, axes, joint_limits, caplog):
    overrides = parse_overrides("0x6065=5000, 3:0x607F=3000", node_ids=range(1, 8))
    r = _rig(request, axes, joint_limits, overrides=overrides)
    r.driver.configure()
    written = _written(r)
    assert (0x6065, 0, 5000) in written[1] and (0x6065, 0, 5000) in written[7]
    assert (0x607F, 0, 3000) in written[3] and not any(w[0] == 0x607F for w in written[2])
    assert r.driver.commissioning[2].max_profile_velocity == 3000
    assert r.sims.drives[1].model.params.max_following_error == 5000
    assert "commissioning override 0x6065:00 = 5000 (the drive had 2000" in caplog.text


@pytest.mark.parametrize(
    "text, match",
    [
        ("0x6065", "is not"),
        ("0x1017=5", "may not be overridden"),
        ("0x2210:01=100", "may not be overridden"),
        ("0x607F=30000", r"outside \[0, 25000\]"),
        ("9:0x6065=10", "names drive 9"),
    ],
)
def test_bad_overrides_are_refused_with_the_reason(text, match):
    with pytest.raises(ConfigError, match=match):
        parse_overrides(text, node_ids=range(1, 8))


# ----------------------------------------------------------------------- 7. mode and units
def test_a_drive_slow_to_show_its_new_mode_is_waited_for(request, axes, joint_limits):
    """0x6061 may lag the 0x6060 write: it is polled (up to 0.5 s), not read once."""
    r = _rig(request, axes, joint_limits)
    r.sims.drives[3].delay_mode_switch(0.1)  # 0x6061 shows mode 7 only 100 ms after the write
    d = r.driver
    d.configure()
    d.activate()  # before: ModeError "0x6061 reads 1"
    assert d.lifecycle_state == "active"
    assert r.sims.drives[3].model.state is State402.OPERATION_ENABLED


def test_a_drive_not_showing_mode_7_is_not_enabled(request, axes, joint_limits):
    r = _rig(request, axes, joint_limits)
    r.sims.drives[3].ignore_mode_writes()  # 0x6060 = 7 acknowledged, 0x6061 stays 1
    d = r.driver
    d.configure()
    with pytest.raises(ModeError, match="node 3: modes of operation display 0x6061 reads 1"):
        d.activate()
    assert d.lifecycle_state == "inactive"
    for sim in r.sims.drives.values():  # nothing was enabled, nothing moved
        assert sim.model.state is State402.SWITCH_ON_DISABLED and not sim.model.moving_profile


@pytest.mark.parametrize(
    "values, match",
    [
        ({3: {SOFTWARE_VERSION: 0x2100}}, r"drive 3 \(leg_c\): firmware 0x2003:01 = 0x2100"),
        ({5: {ENCODER_PULSES: 1000}}, r"drive 5 \(wrist_2\): encoder.*4 x 1000 = 4000 qc.*16384"),
        ({2: {VELOCITY_NOTATION: -1}}, r"drive 2 \(leg_b\): velocity notation index 0x608B"),
    ],
)
def test_activation_is_refused_on_a_commissioning_mismatch(
    request, axes, joint_limits, values, match
):
    r = _rig(request, axes, joint_limits, commissioning=values)
    d = r.driver
    d.configure()  # succeeds: the mismatch is reported
    with pytest.raises(CommissioningMismatch, match=match) as info:
        d.activate()
    assert info.value.node_ids == list(values)
    node = next(iter(values))
    report = d.reports()[node - 1]
    assert report.problems
    assert drive_entry(report, "/epos2_driver", d.motion_status).level == ERROR
    with pytest.raises(DriverStateError, match="inactive"):
        d.submit(*move())
    for sim in r.sims.drives.values():
        assert sim.model.state is State402.SWITCH_ON_DISABLED


# ----------------------------------------------------------------------- 8. a dead host
def test_the_drives_stop_when_the_masters_heartbeat_stops(request, axes, joint_limits):
    r = _rig(request, axes, joint_limits, master_heartbeat_timeout=0.3)
    d = r.driver
    d.configure()
    d.activate()
    values = {w[2] for w in sdo_writes(r.frames, 5) if w[:2] == (0x1016, 1)}
    assert values == {(127 << 16) | 300}  # node 127, 300 ms
    d.submit(*move(duration=2.0))
    time.sleep(0.5)
    assert d.motion_status.state == MotionState.MOVING
    d.producers.stop_heartbeat()  # the host "dies": no more heartbeat (SYNC goes on here)
    stopped = time.monotonic()
    deadline = stopped + 2.0
    while not all(s.model.state is State402.FAULT for s in r.sims.drives.values()):
        assert time.monotonic() < deadline, [s.model.state for s in r.sims.drives.values()]
        time.sleep(0.01)
    for sim in r.sims.drives.values():
        assert sim.heartbeat_events == 1 and sim.model.error_history[0] == 0x8130
    status = d.wait(5)
    assert status.state == MotionState.FAULT and "0x8130" in status.reason, status.reason


def test_a_deliberate_cleanup_switches_the_watch_off_first(request, axes, joint_limits):
    r = _rig(request, axes, joint_limits, master_heartbeat_timeout=0.2)
    d = r.driver
    d.configure()
    d.activate()
    d.cleanup()  # 0x1016:01 = 0, then the heartbeat stops
    time.sleep(0.5)
    for sim in r.sims.drives.values():
        assert sim.heartbeat_events == 0 and sim.model.state is State402.READY_TO_SWITCH_ON


# ----------------------------------------------------------------------- 9. one start
def test_all_axes_start_on_one_sync(rig):
    """0x001F goes to every drive by the synchronous RPDO3, then one SYNC starts them all."""
    d = rig.driver
    d.configure()
    d.activate()
    names, t, pos, vel = move()
    d.submit(names, t, pos, vel)
    status = d.wait(10)
    assert status.state == MotionState.FINISHED, status
    frames = rig.frames
    starts = [i for i, f in enumerate(frames) if 0x401 <= f[0] <= 0x407]
    # controlword 0x001F, and the drive's own profile deceleration (factory 10000 rpm/s)
    assert len(starts) == 7
    assert {frames[i][1] for i in starts} == {
        bytes.fromhex("1F00") + (10000).to_bytes(4, "little")
    }
    # no 0x001F by the asynchronous RPDO2 (that would start the axis on receipt)
    assert not [f for f in frames if 0x301 <= f[0] <= 0x307 and f[1] == b"\x1f\x00"]
    # the first SYNC after the last start frame is the master's at-once SYNC, and no SYNC
    # falls between the seven start frames
    between = [f for f in frames[starts[0] : starts[-1]] if f[0] == 0x080]
    assert between == []
    sync = next(f for f in frames[starts[-1] :] if f[0] == 0x080)
    assert sync[2] - frames[starts[-1]][2] < 0.005
    started = [sim.model.ip_started_at for sim in rig.sims.drives.values()]
    assert None not in started
    # every axis took its 0x001F on the same frame (the SYNC), none on its own RPDO
    assert len(set(started)) == 1, [t - min(started) for t in started]

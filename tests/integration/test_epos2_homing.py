"""Reference before motion, against seven strict simulated drives (driver layer).

The simulated drives power up unreferenced (statusword bit 15 clear) with an arbitrary count
(``count_offsets``), as incremental encoders do: the driver refuses a trajectory that moves
such an axis (REJECTED, naming the joints, no PVT frame on the bus) until it is homed; homing
(method 35 where the axes stand, or -4 into the hard stop and back by the home offset) puts
every axis at its home position; a reference that is not found (bit 13) and a search that
does not end (homing timeout) are reported per axis; a drive still referenced since its
power-up counts as referenced at configure, one that was reset does not;
``referenced_externally`` takes the counts as they are.
"""

import threading
import time

import numpy as np
import pytest
from epos2_rig import HOME, RELAXED, Rig, move

from epos2_driver.diagnostics import ERROR, WARN, drive_entry, driver_entry
from epos2_driver.errors import AxesNotReferenced, DriverStateError, HomingError, HomingTimeout
from epos2_driver.motion import MotionState
from epos2_driver.protocol.homing import is_referenced
from epos2_driver.referencing import JointHoming
from epos2_sim.drive_model import HomingFeatures
from epos2_sim.sim_group import robot_homing_features

#: Arbitrary power-on counts: what an incremental encoder shows after power-up.
OFFSETS = {1: 31337, 2: -27000, 3: 5000, 4: 123456, 5: -77777, 6: 424242, 7: -1000000}
NAMES = ["leg_a", "leg_b", "leg_c", "wrist_1", "wrist_2", "wrist_3", "tool_roll"]


def here(axes):
    """Method 35 on every joint, home position = the pose the simulated drives stand in."""
    return [JointHoming(35, h) for h in HOME]


def strict_rig(axes, joint_limits, homing=None, **kw):
    """A rig whose driver trusts no count (nothing referenced externally)."""
    kw.setdefault("count_offsets", OFFSETS)
    config = {**RELAXED, "referenced_externally": (), **kw.pop("config", {})}
    return Rig(axes, joint_limits, homing=homing or here(axes), **kw, **config)


@pytest.fixture
def rig(axes, joint_limits):
    r = strict_rig(axes, joint_limits)
    yield r
    r.close()


def physical_counts(rig):
    return np.array([s.model.physical_position for s in rig.sims.drives.values()])


def home_counts(axes):
    return np.array([a.position_to_counts(h) for a, h in zip(axes, HOME)], dtype=float)


def test_motion_is_refused_on_unreferenced_axes_with_the_reason_and_no_frame(rig, axes):
    d = rig.driver
    d.configure()
    d.activate()
    assert not any(r.referenced for r in d.references)
    assert "bit 15 clear" in d.references[0].how and "~/home" in d.references[0].how
    # the counts are arbitrary: they say nothing of where the axes are
    assert not np.allclose(d.positions(), HOME, atol=1e-3)
    assert np.allclose(physical_counts(rig), home_counts(axes), atol=1)
    names, t, pos, vel = move()
    with pytest.raises(AxesNotReferenced) as info:
        d.submit(names, t, pos, vel)
    assert info.value.joints == NAMES
    status = d.motion_status
    assert status.state == MotionState.REJECTED and status.seq > 0
    for text in ("leg_a, leg_b, leg_c, wrist_1, wrist_2, wrist_3, tool_roll not referenced",
                 "~/home", "referenced_externally"):  # fmt: skip
        assert text in status.reason, status.reason
    time.sleep(0.1)
    assert rig.pvt_frames() == [], "a PVT frame went out for a refused trajectory"
    # an empty trajectory (stop) is never refused
    d.submit(names, [], np.zeros((0, 7)), None)
    assert d.motion_status.state == MotionState.FINISHED
    # diagnostics: every drive WARN not referenced, the driver too
    report = d.reports()[2]
    assert not report.referenced and "bit 15 clear" in report.reference
    entry = drive_entry(report, "/epos2_driver", d.motion_status)
    assert entry.level == WARN and entry.message.startswith("not referenced")
    assert dict(entry.values)["referenced"] == "false"
    overall = driver_entry(
        "/epos2_driver", "virtual:x", "active", "", None, unreferenced=d.unreferenced_joints()
    )
    assert overall.level == WARN and "leg_a, leg_b" in overall.message


def test_homing_puts_every_axis_at_its_home_position_and_motion_is_possible(rig, axes):
    d = rig.driver
    d.configure()
    d.activate()
    before = physical_counts(rig)
    started = time.monotonic()
    report = d.home()
    took = time.monotonic() - started
    assert report.ok, report.summary()
    assert [o.joint for o in report.outcomes] == NAMES
    assert all("method 35" in o.text for o in report.outcomes)
    print(f"\nhoming 7 axes, method 35: {took:.3f} s")
    assert took < 5.0
    assert d.all_referenced and all("homed with method 35" in r.how for r in d.references)
    # method 35 does not move: the axes stand where they stood, now with the right counts
    assert np.array_equal(physical_counts(rig), before)
    assert np.allclose(d.positions(), HOME, atol=1e-5)
    assert [o.position for o in report.outcomes] == pytest.approx(list(HOME), abs=1e-5)
    for sim in rig.sims.drives.values():
        assert is_referenced(sim.model.statusword) and sim.model.mode == 7  # back in IPM
    names, t, pos, vel = move()
    d.submit(names, t, pos, vel)
    status = d.wait(10)
    assert status.state == MotionState.FINISHED, status.reason
    time.sleep(0.05)
    assert np.allclose(d.positions(), pos[-1], atol=2e-5)
    # the motion happened where the description says: physical counts of the goal pose
    goal = np.array([a.position_to_counts(p) for a, p in zip(axes, pos[-1])], dtype=float)
    assert np.allclose(physical_counts(rig), goal, atol=2)
    entry = drive_entry(d.reports()[0], "/epos2_driver", d.motion_status)
    assert entry.level == 0 and dict(entry.values)["homing"].startswith("homed with method 35")


def test_a_hard_stop_homing_runs_into_the_stop_and_back_by_the_home_offset(axes, joint_limits):
    # the legs into their negative hard stops (current threshold), then the home offset back
    # to the home pose; the wrist axes with method 35
    homing = []
    for a, h in zip(axes, HOME):
        if a.name.startswith("leg"):
            stop = robot_homing_features(a).negative_hard_stop
            offset = (a.position_to_counts(h) - stop) / a.counts_per_unit  # m, joint direction
            homing.append(JointHoming(-4, h, offset, speed_scaling=1.0, acceleration_scaling=1.0))
        else:
            homing.append(JointHoming(35, h))
    r = strict_rig(axes, joint_limits, homing, config={"homing_timeout": 30.0})
    try:
        d = r.driver
        d.configure()
        d.activate()
        seen_at_stop = []

        def watch():
            while d.homing_in_progress or not seen_at_stop:
                m = r.sims.drives[1].model
                if m.homing:
                    seen_at_stop.append(m.physical_position)
                time.sleep(0.01)
                if len(seen_at_stop) > 5000:
                    break

        watcher = threading.Thread(target=watch, daemon=True)
        watcher.start()
        report = d.home()
        watcher.join(2.0)
        assert report.ok, report.summary()
        legs = [o for o in report.outcomes if o.joint.startswith("leg")]
        print("\nhard stop homing:", ", ".join(f"{o.joint} {o.duration:.2f} s" for o in legs))
        assert all("method -4 (hard stop, negative direction)" in o.text for o in legs)
        stop = robot_homing_features(axes[0]).negative_hard_stop
        # leg_a went beyond its software limit to the stop (sampled every 10 ms at 126 qc/ms)
        assert stop - 1.0 <= min(seen_at_stop) < stop + 1500, "leg_a did not reach its stop"
        # the axes ended at the home pose, physically and in counts
        assert np.allclose(physical_counts(r), home_counts(axes), atol=2)
        assert np.allclose(d.positions(), HOME, atol=1e-5)
        names, t, pos, vel = move()
        d.submit(names, t, pos, vel)
        assert d.wait(10).state == MotionState.FINISHED
    finally:
        r.close()


def test_a_reference_not_found_and_a_search_that_does_not_end_are_reported(axes, joint_limits):
    homing = here(axes)
    homing[1] = JointHoming(27, HOME[1], speed_scaling=1.0, acceleration_scaling=1.0)
    homing[5] = JointHoming(34, HOME[5], speed_scaling=1.0, acceleration_scaling=1.0)
    features = {2: robot_homing_features(axes[1]), 6: HomingFeatures()}  # no index on drive 6
    features[2].home_switch = None  # leg_b's home switch is missing: into the hard stop
    r = strict_rig(
        axes, joint_limits, homing, homing_features=features, config={"homing_timeout": 2.5}
    )
    try:
        d = r.driver
        d.configure()
        d.activate()
        report = d.home()
        assert not report.ok
        failed = {o.joint: o for o in report.failures}
        assert set(failed) == {"leg_b", "wrist_3"}
        leg_b, wrist_3 = failed["leg_b"], failed["wrist_3"]
        assert isinstance(leg_b.error, HomingError) and not isinstance(leg_b.error, HomingTimeout)
        assert "bit 13" in leg_b.text and "home switch was not found" in leg_b.text
        assert isinstance(wrist_3.error, HomingTimeout)
        assert "homing_timeout 2.5 s" in wrist_3.text and "index" in wrist_3.text
        assert 2.5 <= wrist_3.duration < 4.5
        assert "leg_b not homed" in report.summary() and "wrist_3 not homed" in report.summary()
        # the others are referenced, the two are not
        referenced = [r_.referenced for r_ in d.references]
        assert referenced == [True, False, True, True, True, False, True]
        assert "homing failed" in d.references[1].how
        # wrist_3 was halted: it no longer searches, the drives are back in IPM
        time.sleep(0.3)
        m6 = r.sims.drives[6].model
        assert not m6.homing and m6.mode == 7 and abs(m6.velocity_actual_rpm) == 0
        # motion of leg_b or wrist_3 is refused; diagnostics: ERROR homing failed
        names, t, pos, vel = move()
        with pytest.raises(AxesNotReferenced) as info:
            d.submit(names, t, pos, vel)
        assert info.value.joints == ["leg_b", "wrist_3"]
        entry = drive_entry(d.reports()[1], "/epos2_driver", d.motion_status)
        assert entry.level == ERROR and entry.message.startswith("homing failed: homing error")
        # homing again, with the index back, references wrist_3 (leg_b stands at its stop
        # now: its switch search cannot succeed from there)
        r.sims.drives[6].set_homing_features(robot_homing_features(axes[5]))
        again = d.home(["wrist_3"])
        assert again.ok and [o.joint for o in again.outcomes] == ["wrist_3"]
        assert d.references[5].referenced and d.unreferenced_joints() == ["leg_b"]
    finally:
        r.close()


def test_homing_is_refused_while_a_motion_runs_and_a_halt_interrupts_it(axes, joint_limits):
    homing = here(axes)
    homing[3] = JointHoming(34, HOME[3])  # wrist_1: an index that never comes
    r = strict_rig(
        axes, joint_limits, homing, homing_features={4: HomingFeatures()}, count_offsets={},
        config={"referenced_externally": tuple(NAMES[:3])},
    )  # fmt: skip
    try:
        d = r.driver
        d.configure()
        d.activate()
        assert d.unreferenced_joints() == NAMES[3:]
        # the legs are referenced externally: they may move while the wrist holds
        names, t, pos, vel = move(duration=2.0)
        pos[:, 3:] = d.positions()[3:]  # the unreferenced axes stay where they are
        vel[:, 3:] = 0.0
        d.submit(names, t, pos, vel)
        assert d.motion_status.state == MotionState.MOVING
        with pytest.raises(DriverStateError, match="homing refused: trajectory .* is executing"):
            d.home()
        assert d.wait(10).state == MotionState.FINISHED
        report = []
        thread = threading.Thread(target=lambda: report.append(d.home()), daemon=True)
        thread.start()
        deadline = time.monotonic() + 5.0
        while not r.sims.drives[4].model.homing and time.monotonic() < deadline:
            time.sleep(0.01)
        assert d.homing_in_progress
        with pytest.raises(DriverStateError, match="homing"):
            d.submit(*move())  # no trajectory while the axes home
        d.halt("halt requested")
        thread.join(5.0)
        assert not thread.is_alive() and report
        assert len(report[0].failures) == 1, report[0].summary()
        (wrist_1,) = report[0].failures
        assert wrist_1.joint == "wrist_1" and "interrupted by a halt" in wrist_1.text
        assert [j for j, _ in report[0].skipped] == NAMES[:3]  # external: left alone
        assert not r.sims.drives[4].model.homing
    finally:
        r.close()


def test_a_drive_homed_before_counts_at_configure_one_that_was_reset_does_not(rig, axes):
    d = rig.driver
    d.configure()
    d.activate()
    assert d.home().ok
    d.deactivate()
    d.cleanup()  # power stages off; the drives keep their reference (bit 15)
    d.configure()
    assert d.all_referenced and "bit 15" in d.references[0].how
    d.activate()
    names, t, pos, vel = move()
    d.submit(names, t, pos, vel)
    assert d.wait(10).state == MotionState.FINISHED
    # drive 4 is reset (a power loss): it boots pre-operational, silent, and is lost; the
    # recovery reads its statusword: bit 15 clear, the reference is gone
    rig.sims.drives[4].boot()
    deadline = time.monotonic() + 3.0
    while d.motion_status.state != MotionState.FAULT and time.monotonic() < deadline:
        time.sleep(0.02)
    assert d.motion_status.state == MotionState.FAULT and d.motion_status.node_id == 4
    d.recover()
    assert d.unreferenced_joints() == ["wrist_1"]
    assert "lost its reference" in d.references[3].how and "bit 15 clear" in d.references[3].how
    with pytest.raises(AxesNotReferenced, match="wrist_1 not referenced"):
        d.submit(*move(home=d.positions()))
    assert d.home(["wrist_1"]).ok and d.all_referenced


def test_referenced_externally_takes_the_counts_as_they_are(axes, joint_limits):
    r = strict_rig(axes, joint_limits, count_offsets={}, config={"referenced_externally": NAMES})
    try:
        d = r.driver
        d.configure()
        d.activate()
        assert d.all_referenced and all(x.external for x in d.references)
        assert "referenced externally" in d.references[6].how
        report = d.home()  # nothing to home: every axis is referenced otherwise
        assert report.ok and report.outcomes == () and len(report.skipped) == 7
        names, t, pos, vel = move()
        d.submit(names, t, pos, vel)
        assert d.wait(10).state == MotionState.FINISHED
    finally:
        r.close()

"""Every drive's CiA 402 state is watched from its status PDO, with no EMCY to go by.

A drive that quick-stops on an enable input, is disabled, or faults with its EMCY lost sends no
EMCY: only its statusword in the status TPDO shows it. The driver must halt every other axis at
once and report FAULT naming that drive, before the healthy drives run dry and fault one by one
with their own FIFO underflows (which would pull the parallel legs apart and blame the wrong
drive). Seven strict simulated drives; the stop is injected from the simulator's clock, in the
drives' own time, as ``~/sim/inject_stop`` does from ROS.
"""

import time

import pytest
from epos2_rig import RELAXED, active_rig

from epos2_driver.motion import MotionState
from epos2_driver.protocol.cia402 import State402
from hybrid_kinematics import load_robot
from hybrid_trajectory import plan_linear

robot = load_robot()
E_HOME = robot.forward(robot.home_joints)
STOPPED_NODE = 4  # wrist_1


class _StopAt:
    """Stepped after the drives: ``kind`` on drive ``node`` once it interpolated ``after_ms``."""

    def __init__(self, sims, node, kind, after_ms):
        self.drive = sims.drives[node]
        self.kind, self.after_ms = kind, after_ms
        self.elapsed, self.done_at = 0.0, None

    def step(self, dt):
        if self.done_at is not None or not self.drive.model.ip_active:
            return
        self.elapsed += dt * 1000.0
        if self.elapsed >= self.after_ms:
            self.drive.inject_stop(self.kind)
            self.done_at = time.monotonic()


def _line():
    end = E_HOME.copy()
    end[1, 3] += 0.05
    return plan_linear(robot, E_HOME, end, period=0.01)


def _others_healthy(rig, node):
    """Every other drive halted in Operation enabled, with no EMCY of its own."""
    for n, sim in rig.sims.drives.items():
        if n == node:
            continue
        assert sim.model.state is State402.OPERATION_ENABLED, (n, sim.model.state)
        assert not sim.model.error_history, (n, sim.model.error_history)


@pytest.mark.parametrize("kind", ["quick_stop", "disable"])
def test_a_drive_that_stops_mid_motion_without_emcy_halts_all_and_is_named(
    axes, joint_limits, request, kind
):
    plan = _line()
    rig = active_rig(axes, joint_limits, request, plan.positions[0], **RELAXED)
    stop = _StopAt(rig.sims, STOPPED_NODE, kind, plan.duration * 400.0)
    rig.sims.clock.drives.append(stop)
    request.addfinalizer(lambda: rig.sims.clock.drives.remove(stop))
    rig.driver.submit(robot.joint_names, plan.times[1:], plan.positions[1:], plan.velocities[1:])
    status = rig.driver.wait(plan.duration + 5.0)
    assert stop.done_at is not None, "the stop was not injected"
    assert status.state == MotionState.FAULT, status
    assert status.node_id == STOPPED_NODE and status.joint == "wrist_1", status
    assert "left operation enabled" in status.reason and "no EMCY" in status.reason, status
    assert "all drives halted" in status.reason, status
    expected = "quick stop active" if kind == "quick_stop" else "switch on disabled"
    assert expected in status.reason or "switch on disabled" in status.reason, status
    time.sleep(0.3)  # the others at rest, none underflowed meanwhile
    _others_healthy(rig, STOPPED_NODE)
    # no silent reset: the next motion is refused until ~/recover
    with pytest.raises(Exception, match="(?i)fault|recover"):
        rig.driver.submit(
            robot.joint_names, plan.times[1:], plan.positions[1:], plan.velocities[1:]
        )


def test_a_drive_disabled_while_idle_is_a_fault_and_recover_brings_it_back(
    axes, joint_limits, request
):
    rig = active_rig(axes, joint_limits, request, robot.home_joints, **RELAXED)
    time.sleep(0.2)
    assert rig.driver.motion_status.state == MotionState.IDLE
    rig.sims.drives[2].inject_stop("disable")
    deadline = time.monotonic() + 2.0
    while rig.driver.motion_status.state != MotionState.FAULT and time.monotonic() < deadline:
        time.sleep(0.01)
    status = rig.driver.motion_status
    assert status.state == MotionState.FAULT and status.node_id == 2, status
    assert "switch on disabled" in status.reason, status
    rig.driver.recover()
    time.sleep(0.5)  # no false FAULT after recovering (old status TPDOs, the re-enable walk)
    status = rig.driver.motion_status
    assert status.state == MotionState.IDLE, status
    assert rig.sims.drives[2].model.state is State402.OPERATION_ENABLED


def test_a_fault_whose_emcy_was_lost_is_seen_in_the_statusword(axes, joint_limits, request):
    rig = active_rig(axes, joint_limits, request, robot.home_joints, **RELAXED)
    drive = rig.sims.drives[6]
    with drive._lock:  # the EMCY frame lost on the bus: the state alone changes
        drive.model.state = State402.FAULT
    deadline = time.monotonic() + 2.0
    while rig.driver.motion_status.state != MotionState.FAULT and time.monotonic() < deadline:
        time.sleep(0.01)
    status = rig.driver.motion_status
    assert status.state == MotionState.FAULT and status.node_id == 6, status
    assert "in fault" in status.reason and "no EMCY" in status.reason, status


def test_normal_motion_halt_and_recover_raise_no_false_fault(axes, joint_limits, request):
    plan = _line()
    rig = active_rig(axes, joint_limits, request, plan.positions[0], **RELAXED)
    rig.driver.submit(robot.joint_names, plan.times[1:], plan.positions[1:], plan.velocities[1:])
    assert rig.driver.wait(plan.duration + 5.0).state == MotionState.FINISHED
    back = plan_linear(robot, robot.forward(plan.positions[-1]), E_HOME, period=0.01)
    rig.driver.submit(robot.joint_names, back.times[1:], back.positions[1:], back.velocities[1:])
    time.sleep(back.duration / 3.0)
    rig.driver.halt("test halt")
    time.sleep(0.5)
    assert rig.driver.motion_status.state == MotionState.HALTED, rig.driver.motion_status
    rig.driver.recover()
    time.sleep(0.5)
    assert rig.driver.motion_status.state == MotionState.IDLE, rig.driver.motion_status

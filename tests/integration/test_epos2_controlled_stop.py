"""Shutdown, cleanup and on_error never switch off the power stage of a moving axis.

The controlled stop halts every drive and waits (bounded) for standstill. A drive still moving
then (here: one commissioned with a very low halt deceleration 0x6084, halted on its own) gets a
quick stop: it ramps with its quick stop deceleration 0x6085 and switches its power stage off
itself at rest. Only drives at standstill get 0x0006 (Shutdown). Before, 0x0006 went to every
drive at the timeout, moving or not: on a parallel machine a leg that loses its power stage
while moving drops or pulls the others. The simulator's clock records, for every drive, its
demand speed at the step where its power stage went off.
"""

import time

import numpy as np
from epos2_rig import RELAXED, active_rig

from epos2_driver.controlled_stop import POWERED_STATES
from epos2_driver.motion import MotionState
from epos2_driver.protocol.od import PROFILE_DECELERATION
from hybrid_kinematics import load_robot
from hybrid_trajectory import plan_linear

robot = load_robot()
SLOW_NODE = 4  # wrist_1: 0x6084 of 20 rpm/s, its halt takes seconds
E_HOME = robot.forward(robot.home_joints)


class _PowerOffWatch:
    """Stepped after the drives: each drive's demand speed (qc/ms) when its power went off."""

    def __init__(self, sims):
        self.drives = dict(sims.drives)
        self.speed = {n: 0.0 for n in self.drives}
        self.off_at_speed = {}

    def step(self, dt):
        for n, sim in self.drives.items():
            powered = sim.model.state in POWERED_STATES
            if not powered and n not in self.off_at_speed:
                self.off_at_speed[n] = self.speed[n]
            self.speed[n] = abs(sim.model.demand_velocity)


def _moving_rig(axes, joint_limits, request):
    rig = active_rig(
        axes,
        joint_limits,
        request,
        robot.home_joints,
        commissioning={SLOW_NODE: {PROFILE_DECELERATION: 20}},
        coordinated_halt=False,  # each drive halts with its own 0x6084
        **RELAXED,
    )
    end = E_HOME.copy()
    end[1, 3] += 0.05
    plan = plan_linear(robot, E_HOME, end, period=0.01)
    watch = _PowerOffWatch(rig.sims)
    rig.sims.clock.fine_steps = True
    rig.sims.clock.drives.append(watch)
    request.addfinalizer(lambda: rig.sims.clock.drives.remove(watch))
    rig.driver.submit(robot.joint_names, plan.times[1:], plan.positions[1:], plan.velocities[1:])
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline:  # mid-motion: wrist_1 turning
        if abs(rig.sims.drives[SLOW_NODE].model.demand_velocity) > 1.0:
            break
        time.sleep(0.005)
    assert rig.driver.motion_status.state == MotionState.MOVING, rig.driver.motion_status
    return rig, watch


def _assert_no_power_off_while_moving(rig, watch):
    time.sleep(0.2)
    for n, sim in rig.sims.drives.items():
        assert sim.model.state not in POWERED_STATES, (n, sim.model.state)
        assert n in watch.off_at_speed, n
        # at rest: at most one 1 ms step of its quick stop ramp (0x6085) from zero speed
        ramp_step = sim.model.params.quick_stop_deceleration * sim.model.counts_per_rev / 60.0e6
        assert watch.off_at_speed[n] <= ramp_step + 1e-9, (n, watch.off_at_speed[n], ramp_step)


def test_a_drive_still_moving_at_the_timeout_is_quick_stopped_not_powered_off(
    axes, joint_limits, request
):
    rig, watch = _moving_rig(axes, joint_limits, request)
    status = rig.driver.stop_and_disable("node shutting down (SIGINT)", timeout=0.2)
    assert status.state == MotionState.HALTED, status
    assert "quick stop after 0.2 s for drive 4 (wrist_1)" in status.reason, status
    assert "still moving" not in status.reason, status
    _assert_no_power_off_while_moving(rig, watch)
    assert np.isfinite(watch.off_at_speed[SLOW_NODE])


def test_a_release_while_moving_stops_the_drives_first(axes, joint_limits, request):
    """What on_error does: the bus is released with the drives powered and moving."""
    rig, watch = _moving_rig(axes, joint_limits, request)
    rig.driver.cleanup()
    _assert_no_power_off_while_moving(rig, watch)
    for n, sim in rig.sims.drives.items():  # power-off read back: the watch was taken off
        assert not sim.model.error_history, (n, sim.model.error_history)

"""The master's CAN controller state is watched: error passive warns, bus-off is a FAULT.

The simulated SocketCAN interface reports its controller state as the kernel does, by an
error frame (``SimSocketcanBus.set_state``; its ``bus.state`` stays ACTIVE, as python-can's
socketcan interface has it). Error passive mid-motion: one WARN, the motion finishes. Bus-off:
every drive halted, FAULT naming the interface, no drive blamed (node 0), until the
controller is active again and ``~/recover`` is called.
"""

import logging
import time

import can
from epos2_rig import RELAXED, active_rig

from epos2_driver.can_controller import ControllerState
from epos2_driver.motion import MotionState
from epos2_driver.protocol.cia402 import State402
from hybrid_kinematics import load_robot
from hybrid_trajectory import plan_linear

robot = load_robot()
E_HOME = robot.forward(robot.home_joints)
DRIVER_LOG = "epos2_driver.driver"


def _line():
    end = E_HOME.copy()
    end[1, 3] += 0.05
    return plan_linear(robot, E_HOME, end, period=0.01)


def _wait_for(condition, timeout=3.0):
    deadline = time.monotonic() + timeout
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.005)
    return condition()


def _lines(caplog, level, text):
    return [
        r.getMessage()
        for r in caplog.records
        if r.name == DRIVER_LOG and r.levelno == level and text in r.getMessage()
    ]


def test_error_passive_mid_motion_warns_once_and_the_motion_finishes(
    axes, joint_limits, request, caplog
):
    caplog.set_level(logging.INFO, logger=DRIVER_LOG)
    plan = _line()
    rig = active_rig(axes, joint_limits, request, plan.positions[0], **RELAXED)
    rig.driver.submit(robot.joint_names, plan.times[1:], plan.positions[1:], plan.velocities[1:])
    assert _wait_for(lambda: any(s.state == MotionState.MOVING for s in rig.statuses))
    rig.bus.set_state(can.BusState.PASSIVE)
    assert _wait_for(lambda: rig.driver.can_state is ControllerState.PASSIVE)
    status = rig.driver.wait(plan.duration + 5.0)
    assert status.state == MotionState.FINISHED, status
    warned = _lines(caplog, logging.WARNING, "error passive")
    assert warned == [
        f"CAN controller error passive on sim_socketcan:{rig.channel}: many transmit or "
        "receive errors (wiring, termination, bit rate?)"
    ], warned
    rig.bus.set_state(can.BusState.ACTIVE)
    assert _wait_for(lambda: rig.driver.can_state is ControllerState.ACTIVE)
    assert len(_lines(caplog, logging.INFO, "error active again")) == 1
    assert rig.driver.motion_status.state == MotionState.FINISHED


def test_bus_off_mid_motion_halts_every_drive_and_faults_naming_the_interface(
    axes, joint_limits, request
):
    plan = _line()
    rig = active_rig(axes, joint_limits, request, plan.positions[0], **RELAXED)
    rig.driver.submit(robot.joint_names, plan.times[1:], plan.positions[1:], plan.velocities[1:])
    assert _wait_for(lambda: any(s.state == MotionState.MOVING for s in rig.statuses))
    rig.bus.set_state(can.BusState.ERROR)
    status = rig.driver.wait(plan.duration + 5.0)
    assert status.state == MotionState.FAULT, status
    assert status.node_id == 0 and status.joint == "", status
    assert status.reason.startswith(f"CAN controller bus-off on sim_socketcan:{rig.channel}: ")
    assert "all drives halted" in status.reason, status
    assert status.points_sent < status.points_total, status
    print(f"FAULT: {status.reason}")  # docs/driver.md section 10 quotes it
    assert rig.driver.can_state is ControllerState.BUS_OFF
    # every drive was halted (0x010F) and stays in Operation enabled, none faulted
    assert _wait_for(lambda: all(not s.model.ip_active for s in rig.sims.drives.values()))
    for n, sim in rig.sims.drives.items():
        assert sim.model.state is State402.OPERATION_ENABLED, (n, sim.model.state)
        assert not sim.model.error_history, (n, sim.model.error_history)
    # a recover on a bus-off controller faults again; once it is active again, it recovers
    rig.driver.recover()
    assert _wait_for(lambda: rig.driver.motion_status.state == MotionState.FAULT)
    assert "bus-off" in rig.driver.motion_status.reason
    rig.bus.set_state(can.BusState.ACTIVE)
    assert _wait_for(lambda: rig.driver.can_state is ControllerState.ACTIVE)
    rig.driver.recover()
    time.sleep(0.2)  # no FAULT comes back
    assert rig.driver.motion_status.state == MotionState.IDLE, rig.driver.motion_status


def test_bus_off_while_idle_is_a_fault_too(axes, joint_limits, request):
    rig = active_rig(axes, joint_limits, request, robot.home_joints, **RELAXED)
    rig.bus.set_state(can.BusState.ERROR)
    assert _wait_for(lambda: rig.driver.motion_status.state == MotionState.FAULT)
    status = rig.driver.motion_status
    assert status.node_id == 0 and "bus-off on sim_socketcan:" in status.reason, status

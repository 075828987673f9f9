"""Reference before motion through DDS, as a user's client sees it, against the installed
``epos2_driver_sim`` (the driver node and seven simulated drives, which power up
unreferenced): autostart references the axes so that a trajectory published as soon as
``/joint_states`` appears moves; without ``~/init`` (the lifecycle transitions alone) a
trajectory is REJECTED naming the joints, no PVT frame goes on the bus and no
``/joint_states`` are published until ``~/home``; a homing error and a homing timeout come
back as ``success = false`` with the reasons and on ``/diagnostics``;
``referenced_externally`` needs no homing; a homing method the EPOS2 does not have fails
configure with a clear error.
"""

import os
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from epos2_helpers import smooth_move  # noqa: E402
from epos2_node_client import HOME, NAMES, frames_of, read_can_log, sim_client  # noqa: E402
from lifecycle_msgs.msg import Transition  # noqa: E402
from ros_helpers import call  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from hybrid_interfaces.msg import MotionStatus  # noqa: E402

AMP = np.array((0.01, -0.01, 0.008, 0.2, 0.2, -0.3, 0.3))
_runs = iter(range(1000))


def _sim(tmp_path, *args):
    """A fresh epos2_driver_sim (own channel, a candump log, 5 Hz diagnostics)."""
    log = tmp_path / "bus.log"
    channel = f"home-{os.getpid()}-{next(_runs)}"
    gen = sim_client(
        tmp_path,
        f"epos2_homing_client_{next(_runs)}",
        channel,
        ["-p", f"can_log:={log}", "-p", "diagnostics_rate:=5.0", *args],
    )
    client, proc = next(gen)
    return gen, client, proc, log


def _close(gen):
    for _ in gen:  # runs the generator's clean-up
        pass


def _pvt_frames(log):
    frames = read_can_log(log)
    return sum(len(frames_of(frames, 0x200 + k)) for k in range(1, 8))


def _drive_diagnostics(client, joint):
    client.wait_for(lambda: client.own_diagnostics(), 5.0, "/diagnostics")
    entries = client.own_diagnostics()[0]
    return next(s for s in entries if s.name.startswith(f"{client.fqn}: {joint} "))


def _fresh_diagnostics(client):
    client.diagnostics.clear()
    client.wait_for(lambda: client.own_diagnostics(), 5.0, "/diagnostics")


def _activate(client, proc):
    assert client.transition(Transition.TRANSITION_CONFIGURE), proc.output()
    assert client.transition(Transition.TRANSITION_ACTIVATE), proc.output()


def test_autostart_references_the_axes_and_the_first_trajectory_moves(tmp_path):
    gen, client, proc, log = _sim(tmp_path, "-p", "autostart:=true")
    try:
        # the "ready" signal: the first /joint_states; the trajectory goes out at once
        client.wait_for(lambda: client.joint_states, 20.0, "/joint_states (autostart)")
        assert np.allclose(client.joint_states[0].position, HOME, atol=1e-5)
        names, t, pos, vel = smooth_move(0.9, 10, home=HOME, amplitude=AMP)
        n = client.send(names, t, pos, vel)
        status = client.next_final_status(n)
        assert status.state == MotionStatus.FINISHED, status.reason
        client.spin(0.3)
        assert np.allclose(client.joint_states[-1].position, pos[-1], atol=2e-5)
        _fresh_diagnostics(client)
        for joint in NAMES:
            entry = _drive_diagnostics(client, joint)
            values = {kv.key: kv.value for kv in entry.values}
            assert values["referenced"] == "true", (joint, values)
            assert values["homing"].startswith("homed with method 35"), values["homing"]
            assert entry.level == DiagnosticStatus.OK
        assert "homed leg_a, leg_b, leg_c, wrist_1, wrist_2, wrist_3, tool_roll" in proc.output()
    finally:
        _close(gen)


def test_no_motion_and_no_joint_states_until_home_then_the_axes_are_at_home(tmp_path):
    gen, client, proc, log = _sim(tmp_path)
    try:
        _activate(client, proc)  # the lifecycle alone does not home
        names, t, pos, vel = smooth_move(0.9, 10, home=HOME, amplitude=AMP)
        n = client.send(names, t, pos, vel)
        status = client.next_final_status(n, timeout=5.0)
        assert status.state == MotionStatus.REJECTED
        assert "leg_a, leg_b, leg_c, wrist_1, wrist_2, wrist_3, tool_roll not referenced" in (
            status.reason
        )
        assert "~/home" in status.reason and "referenced_externally" in status.reason
        client.spin(0.3)
        assert _pvt_frames(log) == 0, "a PVT frame went out for a refused trajectory"
        assert not client.joint_states, "joint_states of unreferenced counts were published"
        _fresh_diagnostics(client)
        entry = _drive_diagnostics(client, "leg_c")
        assert entry.level == DiagnosticStatus.WARN and entry.message.startswith("not referenced")
        driver = next(s for s in client.own_diagnostics()[0] if s.name.endswith(": driver"))
        values = {kv.key: kv.value for kv in driver.values}
        assert driver.level == DiagnosticStatus.WARN  # (its message: the latest REJECTED)
        assert values["unreferenced"] == ", ".join(NAMES)

        started = time.monotonic()
        res = call(client.node, client.home, Trigger.Request(), timeout=30.0)
        took = time.monotonic() - started
        assert res.success, res.message
        assert res.message.startswith("homed leg_a, leg_b, leg_c, wrist_1, wrist_2, wrist_3, ")
        print(f"\n~/home round trip, 7 axes, method 35: {took:.3f} s ({res.message})")
        client.wait_for(lambda: client.joint_states, 5.0, "/joint_states after ~/home")
        assert np.allclose(client.joint_states[-1].position, HOME, atol=1e-5)
        n = client.send(names, t, pos, vel)
        assert client.next_final_status(n).state == MotionStatus.FINISHED
        assert _pvt_frames(log) > 0
    finally:
        _close(gen)


def test_a_homing_error_and_a_homing_timeout_are_reported(tmp_path):
    # wrist_2 looks for the home switch with positive speed, but its switch lies the other way
    # (it runs into its hard stop: bit 13); tool_roll looks for its negative limit switch,
    # 413100 qc away, 3.2 s at its speed limit: the 2 s homing_timeout ends it first
    gen, client, proc, log = _sim(
        tmp_path,
        "-p", "homing_method:=[35, 35, 35, 35, 23, 35, 17]",
        "-p", "homing_speed_scaling:=1.0",
        "-p", "homing_acceleration_scaling:=1.0",
        "-p", "homing_timeout:=2.0",
    )  # fmt: skip
    try:
        _activate(client, proc)
        res = call(client.node, client.home, Trigger.Request(), timeout=30.0)
        assert not res.success
        assert "homed leg_a, leg_b, leg_c, wrist_1, wrist_3 in" in res.message, res.message
        assert "wrist_2 not homed: homing error (statusword" in res.message
        assert "bit 13" in res.message and "home switch was not found" in res.message
        assert "tool_roll not homed: homing not attained within homing_timeout 2.0 s" in (
            res.message
        )
        _fresh_diagnostics(client)
        for joint, why in (("wrist_2", "homing error"), ("tool_roll", "homing_timeout")):
            entry = _drive_diagnostics(client, joint)
            assert entry.level == DiagnosticStatus.ERROR, (joint, entry.message)
            assert entry.message.startswith("homing failed: ") and why in entry.message
            values = {kv.key: kv.value for kv in entry.values}
            assert values["referenced"] == "false"
        assert _drive_diagnostics(client, "leg_a").level == DiagnosticStatus.OK
        driver = next(s for s in client.own_diagnostics()[0] if s.name.endswith(": driver"))
        assert "not referenced: wrist_2, tool_roll" in driver.message
        client.spin(0.3)
        assert not client.joint_states  # two axes still unreferenced
        assert "homing: " in proc.output() and "tool_roll not homed" in proc.output()
    finally:
        _close(gen)


def test_referenced_externally_needs_no_homing(tmp_path):
    gen, client, proc, log = _sim(tmp_path, "-p", "referenced_externally:=all")
    try:
        _activate(client, proc)
        client.wait_for(lambda: client.joint_states, 5.0, "/joint_states")
        names, t, pos, vel = smooth_move(0.9, 10, home=HOME, amplitude=AMP)
        n = client.send(names, t, pos, vel)
        assert client.next_final_status(n).state == MotionStatus.FINISHED
        entry = _drive_diagnostics(client, "tool_roll")
        values = {kv.key: kv.value for kv in entry.values}
        assert values["referenced"] == "true" and "referenced externally" in values["reference"]
        res = call(client.node, client.home, Trigger.Request(), timeout=30.0)
        assert res.success and "referenced externally" in res.message  # nothing to do
    finally:
        _close(gen)


def test_a_homing_method_the_epos2_does_not_have_fails_configure(tmp_path):
    gen, client, proc, log = _sim(tmp_path, "-p", "homing_method:=[35, 35, 3, 35, 35, 35, 35]")
    try:
        res = call(client.node, client.init, Trigger.Request(), timeout=20.0)
        assert not res.success
        assert (
            "configure failed: bad parameters: homing_method for leg_c is 3, which is not a "
            in (res.message)
        )
        assert "-4, -3, -2, -1, 1, 2, 7, 11, 17, 18, 23, 27, 33, 34, 35" in res.message
        assert client.state() == "unconfigured" and proc.alive()
        res = call(client.node, client.home, Trigger.Request(), timeout=10.0)
        assert not res.success and "not active; call ~/init first" in res.message
    finally:
        _close(gen)


def test_halt_interrupts_a_homing_and_the_node_keeps_publishing_meanwhile(tmp_path):
    # tool_roll looks for its negative limit switch, 413100 qc away (32 s at the default
    # homing speed, a tenth of its speed limit): still searching when halted
    gen, client, proc, log = _sim(
        tmp_path, "-p", "homing_method:=[35, 35, 35, 35, 35, 35, 17]", "-p", "homing_timeout:=60.0"
    )
    try:
        _activate(client, proc)
        client.wait_for(lambda: client.home.service_is_ready(), 5.0, "~/home")
        future = client.home.call_async(Trigger.Request())
        client.diagnostics.clear()
        client.spin(1.5)  # ~/home runs in its own callback group: diagnostics go on
        assert not future.done()
        driver = next(s for s in client.own_diagnostics()[0] if s.name.endswith(": driver"))
        values = {kv.key: kv.value for kv in driver.values}
        assert values["homing"] == "true" and values["unreferenced"] == "tool_roll"
        n = client.send(*smooth_move(0.9, 10, home=HOME, amplitude=AMP))
        status = client.next_final_status(n, timeout=5.0)
        assert status.state == MotionStatus.REJECTED and "homing" in status.reason
        assert not client.transition(Transition.TRANSITION_DEACTIVATE)  # refused, not blocked
        halted = call(client.node, client.halt, Trigger.Request(), timeout=10.0)
        assert halted.success, halted.message
        client.wait_for(future.done, 10.0, "the ~/home answer")
        res = future.result()
        assert not res.success
        assert "tool_roll not homed: homing interrupted by a halt (~/halt)" in res.message
        assert "homed leg_a, leg_b, leg_c, wrist_1, wrist_2, wrist_3 in" in res.message
        assert client.state() == "active"
    finally:
        _close(gen)

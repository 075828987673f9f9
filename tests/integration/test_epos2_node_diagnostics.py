"""A drive fault and ~/recover through DDS, against the installed ``epos2_driver_sim``.

The fault is injected through the simulator's own service ``~/sim/inject_emcy`` (simulator
only, docs/driver.md section 11.2): the simulated drive sends the EMCY and runs its fault
reaction, as a real EPOS2 does. What a client sees is docs/driver.md section 10:
``~/motion_status`` FAULT naming the drive and the EMCY, ``/diagnostics`` ERROR for the driver
(the FAULT reason) and the drive (the EMCY text, its error history), trajectories refused
until ``~/recover``; after ``~/recover`` every entry is OK again, the EMCY gone from
``last_emcy`` and ``error_history``, and a new trajectory runs.
"""

import os

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from epos2_helpers import smooth_move  # noqa: E402
from epos2_node_client import HOME, sim_client  # noqa: E402
from ros_helpers import call  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from hybrid_interfaces.msg import MotionStatus  # noqa: E402
from hybrid_interfaces.srv import InjectEmcy  # noqa: E402

AMP = np.array((0.01, -0.01, 0.008, 0.2, 0.2, -0.3, 0.3))
#: The EMCY the test injects on wrist_3: over-current, generic error register.
CODE, NODE, JOINT = 0x2310, 6, "wrist_3"
EMCY_TEXT = "drive fault EMCY 0x2310 (over-current), error register 0x01"


@pytest.fixture
def sim(tmp_path):
    gen = sim_client(
        tmp_path,
        "epos2_diagnostics_client",
        f"diag-{os.getpid()}",
        ["-p", "diagnostics_rate:=10.0"],
    )
    client, proc = next(gen)
    inject = client.node.create_client(InjectEmcy, f"{client.fqn}/sim/inject_emcy")
    assert inject.wait_for_service(timeout_sec=10.0), proc.output()
    yield client, proc, inject
    for _ in gen:  # the generator's clean-up: stops the process
        pass


def _entries(client, predicate, what):
    """The node's latest /diagnostics entries by name, once ``predicate(entries)`` holds."""
    client.diagnostics.clear()

    def latest():
        own = client.own_diagnostics()
        return {s.name: s for s in own[0]} if own else {}

    client.wait_for(lambda: latest() and predicate(latest()), 5.0, what)
    return latest()


def _values(entry):
    return {kv.key: kv.value for kv in entry.values}


def _move(client):
    names, t, pos, vel = smooth_move(0.9, 10, home=HOME, amplitude=AMP)
    return client.send(names, t, pos, vel)


def test_injected_fault_on_diagnostics_and_cleared_by_recover(sim):
    client, proc, inject = sim
    driver_name, drive_name = f"{client.fqn}: driver", f"{client.fqn}: {JOINT} (node {NODE})"
    res = call(client.node, client.init, Trigger.Request(), timeout=30.0)
    assert res.success, res.message + proc.output()
    client.wait_for(lambda: client.joint_states, 10.0, "/joint_states (axes referenced)")
    entries = _entries(
        client, lambda e: all(s.level == DiagnosticStatus.OK for s in e.values()), "all OK"
    )
    assert len(entries) == 8  # the driver and seven drives

    # The service refuses what no drive can raise, and raises nothing then.
    # (the first request may be lost while DDS matches the reply: repeat this harmless one)
    bad = call(client.node, inject, InjectEmcy.Request(node_id=9, code=CODE), 3.0, attempts=4)
    assert not bad.success and "no simulated drive 9" in bad.message
    bad = call(client.node, inject, InjectEmcy.Request(node_id=NODE, code=0))
    assert not bad.success and "0x0000" in bad.message
    assert client.statuses[-1].state == MotionStatus.IDLE

    n = len(client.statuses)
    res = call(client.node, inject, InjectEmcy.Request(node_id=NODE, code=CODE))
    assert res.success and "EMCY 0x2310 (over-current)" in res.message, res.message

    # ~/motion_status: FAULT naming the drive, the EMCY, and the halt (no motion: no counts)
    client.wait_for(
        lambda: any(s.state == MotionStatus.FAULT for s in client.statuses[n:]), 5.0, "FAULT"
    )
    fault = next(s for s in client.statuses[n:] if s.state == MotionStatus.FAULT)
    assert (fault.node_id, fault.joint) == (NODE, JOINT)
    assert fault.reason == f"drive {NODE} ({JOINT}): {EMCY_TEXT}; all drives halted"
    assert (fault.points_total, fault.points_sent) == (0, 0)

    # /diagnostics: the driver ERROR with the FAULT reason, the drive ERROR with the EMCY,
    # in Fault once its fault reaction ended
    entries = _entries(
        client, lambda e: _values(e[drive_name])["cia402_state"] == "FAULT", "drive in Fault"
    )
    driver, drive = entries[driver_name], entries[drive_name]
    assert driver.level == DiagnosticStatus.ERROR and driver.message == fault.reason
    assert _values(driver)["motion_state"] == "FAULT"
    assert _values(driver)["motion_reason"] == fault.reason
    assert drive.level == DiagnosticStatus.ERROR and EMCY_TEXT in drive.message
    values = _values(drive)
    assert EMCY_TEXT in values["last_emcy"] and values["error_history"] == "0x2310"
    assert values["lost"] == "false"

    # refused until ~/recover, with what to do
    n = _move(client)
    rejected = client.next_final_status(n, timeout=5.0)
    assert rejected.state == MotionStatus.REJECTED and "recover" in rejected.reason

    res = call(client.node, client.recover, Trigger.Request(), timeout=20.0)
    assert res.success, res.message
    assert client.statuses[-1].state == MotionStatus.IDLE
    assert client.statuses[-1].reason == "recovered"

    # What ~/recover recovered from is cleared: every entry OK, the EMCY gone from last_emcy
    # and error_history, the drive operation enabled, the driver active and "recovered".
    entries = _entries(
        client, lambda e: all(s.level == DiagnosticStatus.OK for s in e.values()), "all OK"
    )
    assert len(entries) == 8
    values = _values(entries[drive_name])
    assert values["last_emcy"] == "" and values["error_history"] == ""
    assert values["lost"] == "false" and values["cia402_state"] == "OPERATION ENABLED"
    driver = entries[driver_name]
    assert driver.message == "active"
    assert _values(driver)["motion_state"] == "IDLE"
    assert _values(driver)["motion_reason"] == "recovered"
    assert _values(driver)["can_state"] == "active"  # the master's CAN controller

    # and a new trajectory runs to its end
    n = _move(client)
    done = client.next_final_status(n)
    assert done.state == MotionStatus.FINISHED, done.reason

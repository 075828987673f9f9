"""A drive that leaves Operation enabled without an EMCY, through DDS (installed epos2_driver_sim).

``~/sim/inject_stop`` (simulator only) makes a simulated drive quick-stop or disable itself as
an enable input would, sending no EMCY. A client sees ``~/motion_status`` FAULT naming that
drive, from its status PDO alone; trajectories are refused until ``~/recover``, which brings
every drive back.
"""

import os

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from epos2_helpers import smooth_move  # noqa: E402
from epos2_node_client import HOME, sim_client  # noqa: E402
from ros_helpers import call  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from hybrid_interfaces.msg import MotionStatus  # noqa: E402
from hybrid_interfaces.srv import InjectStop  # noqa: E402

NODE, JOINT = 3, "leg_c"
AMP = np.array((0.01, -0.01, 0.008, 0.2, 0.2, -0.3, 0.3))


@pytest.fixture
def sim(tmp_path):
    gen = sim_client(tmp_path, "epos2_inject_stop_client", f"stop-{os.getpid()}")
    client, proc = next(gen)
    inject = client.node.create_client(InjectStop, f"{client.fqn}/sim/inject_stop")
    assert inject.wait_for_service(timeout_sec=10.0), proc.output()
    yield client, proc, inject
    for _ in gen:  # the generator's clean-up: stops the process
        pass


def test_a_quick_stop_without_emcy_is_a_fault_naming_the_drive(sim):
    client, proc, inject = sim
    res = call(client.node, client.init, Trigger.Request(), timeout=30.0)
    assert res.success, res.message + proc.output()
    client.wait_for(lambda: client.joint_states, 10.0, "/joint_states (axes referenced)")

    # refused: no such drive, no such kind (the first request may be lost while DDS matches)
    bad = call(client.node, inject, InjectStop.Request(node_id=9, kind="quick_stop"), 3.0, 4)
    assert not bad.success and "no simulated drive 9" in bad.message
    bad = call(client.node, inject, InjectStop.Request(node_id=NODE, kind="estop"))
    assert not bad.success and "quick_stop" in bad.message
    assert client.statuses[-1].state == MotionStatus.IDLE

    n = len(client.statuses)
    res = call(client.node, inject, InjectStop.Request(node_id=NODE, kind="quick_stop"))
    assert res.success and "no EMCY" in res.message, res.message
    client.wait_for(
        lambda: any(s.state == MotionStatus.FAULT for s in client.statuses[n:]), 5.0, "FAULT"
    )
    fault = next(s for s in client.statuses[n:] if s.state == MotionStatus.FAULT)
    assert (fault.node_id, fault.joint) == (NODE, JOINT), fault
    assert fault.reason.startswith(f"drive {NODE} ({JOINT}): left operation enabled"), fault
    assert "no EMCY" in fault.reason and "all drives halted" in fault.reason, fault

    names, t, pos, vel = smooth_move(0.9, 10, home=HOME, amplitude=AMP)
    rejected = client.next_final_status(client.send(names, t, pos, vel), timeout=5.0)
    assert rejected.state == MotionStatus.REJECTED and "recover" in rejected.reason

    res = call(client.node, client.recover, Trigger.Request(), timeout=20.0)
    assert res.success, res.message
    client.spin(0.5)  # no false FAULT after recovering
    assert client.statuses[-1].state == MotionStatus.IDLE, client.statuses[-1]
    final = client.next_final_status(client.send(names, t, pos, vel), timeout=15.0)
    assert final.state == MotionStatus.FINISHED, final

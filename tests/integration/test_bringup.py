"""The installed ``bringup`` as a process: the simulated stack from a bring-up file, through DDS.

In order: the stack of the shipped bringup_sim.yaml (plus a CAN log and a recording) comes
up, every node answers through DDS and a MoveLinear moves; SIGINT mid-motion stops it in
order (trajectory_server, driver, recorder, ik_server): every drive halted before its power
stage goes off on the bus, the bag closed and readable with the driver's last status in it,
every child gone, exit 0; a child that dies stops the rest with a message and exit 1; a bad
file ends with exit 2 naming the key. This module's own ROS_DOMAIN_ID, localhost discovery.
"""

import os
import re
import signal
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

rclpy = pytest.importorskip("rclpy")

from epos2_node_client import NAMES, frames_of, read_can_log  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from ros_helpers import NodeProcess, call, share  # noqa: E402
from test_trajectory_server_client import ServerClient, linear_goal, own_domain  # noqa: E402

from hybrid_bringup.bags.reader import BagReader  # noqa: E402
from hybrid_interfaces.msg import MotionStatus  # noqa: E402
from hybrid_interfaces.srv import ComputeFK  # noqa: E402
from hybrid_kinematics import load_robot  # noqa: E402

NODE_IDS = range(1, 8)
HALT = bytes([0x0F, 0x01])  # RPDO3 0x400+n: controlword 0x010F
POWER_OFF = bytes([0x2B, 0x40, 0x60, 0x00, 0x06, 0x00])  # SDO 0x600+n: 0x6040 = 0x0006
STARTED = re.compile(r"bringup: started (\w+) \(\S+, pid (\d+)\)")

robot = load_robot()
E_HOME = robot.forward(robot.home_joints)
LINE_START = E_HOME.copy()
LINE_START[1, 3] -= 0.1


@pytest.fixture(scope="module")
def domain():
    patch = own_domain(29)
    yield
    patch.undo()


@pytest.fixture
def node(domain):
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("bringup_test_client", context=ctx)
    yield node
    node.destroy_node()
    rclpy.shutdown(context=ctx)


def config_file(tmp_path: Path, **changes) -> Path:
    """The shipped bringup_sim.yaml with ``changes`` (driver parameters, record, log_dir)."""
    data = yaml.safe_load((share("hybrid_bringup") / "config" / "bringup_sim.yaml").read_text())
    data["nodes"]["driver"]["parameters"].update(changes.pop("driver", {}))
    data.update(changes)
    path = tmp_path / "bringup.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def wait_output(proc: NodeProcess, text: str, timeout: float) -> None:
    end = time.monotonic() + timeout
    while text not in proc.output():
        if not proc.alive() or time.monotonic() > end:
            proc.stop()
            pytest.fail(f"no {text!r} from bringup:\n{proc.output()}")
        time.sleep(0.1)


def children(proc: NodeProcess) -> dict:
    return {name: int(pid) for name, pid in STARTED.findall(proc.output())}


def gone(pid: int) -> bool:
    stat = Path(f"/proc/{pid}/stat")
    try:
        return stat.read_text().split()[2] == "Z"
    except OSError:
        return True


def test_the_sim_stack_comes_up_serves_and_stops_in_order_on_sigint(tmp_path, node):
    can_log = tmp_path / "can.log"
    path = config_file(
        tmp_path,
        driver={"can_log": str(can_log)},
        record={"enabled": True, "output": str(tmp_path / "bag")},
        log_dir=str(tmp_path / "logs"),
    )
    bringup = NodeProcess("hybrid_bringup", "bringup", [str(path)], log_dir=tmp_path)
    client = ServerClient(node)
    try:
        wait_output(bringup, "bringup: the stack is up", 90.0)
        pids = children(bringup)
        assert set(pids) == {"recorder", "driver", "ik_server", "trajectory_server"}
        # every node through DDS: the driver autostarted, the kinematics and the actions serve
        client.wait_until_up(bringup)
        assert client.state() == "active"
        fk = node.create_client(ComputeFK, "/ik_server/compute_fk")
        assert fk.wait_for_service(timeout_sec=10.0)
        request = ComputeFK.Request()
        request.joint_state.name = list(NAMES)
        request.joint_state.position = [float(v) for v in robot.home_joints]
        reply = call(node, fk, request, timeout=5.0, attempts=4)
        assert reply.error_code == ComputeFK.Response.SUCCESS
        p = reply.tool_pose.pose.position
        np.testing.assert_allclose([p.x, p.y, p.z], E_HOME[:3, 3], atol=1e-9)
        client.wait_for_server(bringup)
        # a motion, interrupted by Ctrl-C a third of the way
        run = client.send_goal(
            client.move_linear, linear_goal(LINE_START, acceleration_scaling=0.8)
        )
        assert run.handle.accepted
        client.wait_for(lambda: run.progressed(0.3), 20.0, "a third of the motion")
        bringup.proc.send_signal(signal.SIGINT)
        assert bringup.wait(timeout=40.0) == 0, bringup.output()
    finally:
        bringup.stop()
        client.close()
    out = bringup.log_path.read_text()
    stops = [
        out.index(f"bringup: stopped {name} (exit 0")
        for name in ("trajectory_server", "driver", "recorder", "ik_server")
    ]
    assert stops == sorted(stops), out
    assert out.rstrip().endswith("bringup: stopped")
    assert all(gone(pid) for pid in pids.values()), pids
    # the bus: the motion streamed PVT records, then each drive was halted, then powered off
    frames = read_can_log(can_log)
    for node_id in NODE_IDS:
        halts = frames_of(frames, 0x400 + node_id, HALT)
        assert halts, f"drive {node_id}: no halt"
        offs = [i for i in frames_of(frames, 0x600 + node_id, POWER_OFF) if i > halts[-1]]
        assert offs, f"drive {node_id}: no power-off after the halt"
        pvt = frames_of(frames, 0x200 + node_id)
        assert pvt and max(pvt) < halts[-1], f"drive {node_id}: PVT after the halt"
    # the bag: closed (metadata written) and readable; the driver's last status is in it
    with BagReader(tmp_path / "bag") as bag:
        statuses = [
            deserialize_message(m.data, MotionStatus)
            for m in bag.messages(["/epos2_driver/motion_status"])
        ]
    assert (tmp_path / "bag" / "metadata.yaml").is_file()
    moving = [s.trajectory_seq for s in statuses if s.state == MotionStatus.MOVING]
    assert moving and set(moving) == {moving[0]}
    # the trajectory_server, stopped first, halts the motion of its running goal (~/halt);
    # the driver's SIGINT then stops and powers off the drives (IDLE: nothing moved by then)
    halted = [s for s in statuses if s.state == MotionStatus.HALTED]
    assert halted and halted[0].trajectory_seq == moving[0]
    assert statuses[-1].reason.startswith("node shutting down (SIGINT): drives halted and power")


def test_a_child_that_dies_stops_the_rest_with_a_message_and_exit_1(tmp_path, domain):
    path = config_file(tmp_path, log_dir=str(tmp_path / "logs"))
    bringup = NodeProcess("hybrid_bringup", "bringup", [str(path)], log_dir=tmp_path)
    try:
        wait_output(bringup, "bringup: the stack is up", 90.0)
        pids = children(bringup)
        os.kill(pids["ik_server"], signal.SIGKILL)
        assert bringup.wait(timeout=40.0) == 1
    finally:
        bringup.stop()
    out = bringup.log_path.read_text()
    assert "bringup: error: ik_server (ik_server) was killed by SIGKILL" in out
    assert "bringup: stopping the rest" in out
    assert "bringup: stopped trajectory_server (exit 0" in out
    assert "bringup: stopped driver (exit 0" in out  # the drives still stopped cleanly
    assert all(gone(pid) for pid in pids.values()), pids


def test_a_bad_file_ends_with_exit_2_naming_the_key(tmp_path, domain):
    path = tmp_path / "bad.yaml"
    path.write_text("transport: {kind: can3}\n")
    bringup = NodeProcess("hybrid_bringup", "bringup", [str(path)], log_dir=tmp_path)
    assert bringup.wait(timeout=30.0) == 2
    out = bringup.output()
    bringup.stop()
    assert "bringup: error: " in out and "transport.kind: 'can3' is not one of" in out
    assert "Traceback" not in out and "started" not in out

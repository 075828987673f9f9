"""The installed ``bringup`` as a process: the simulated stack from a bring-up file, through DDS.

In order: the stack of the shipped bringup_sim.yaml (plus a CAN log and a recording) comes
up, every node answers through DDS and a MoveLinear moves; SIGINT mid-motion stops it in
order (trajectory_server, driver, recorder, ik_server): every drive halted before its power
stage goes off on the bus, the bag closed and readable with the driver's last status in it,
every child gone, exit 0; a child that dies stops the rest with a message and exit 1; a bad
file ends with exit 2 naming the key; a second bringup, and a demo, beside a running stack
refuse with one line and exit 2 (another namespace is free); ``--print`` prints command lines
that run as printed. This module's own ROS_DOMAIN_ID, localhost discovery.
"""

import os
import re
import shlex
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

rclpy = pytest.importorskip("rclpy")

from epos2_node_client import NAMES, frames_of, read_can_log  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from ros_helpers import NodeProcess, call, executable, share  # noqa: E402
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


def one_line_refusal(proc: NodeProcess, timeout: float) -> str:
    """The process's only output line, after it exited 2."""
    code = proc.wait(timeout=timeout)
    out = proc.output()
    proc.stop()
    assert code == 2, out
    lines = out.strip().splitlines()
    assert len(lines) == 1, out
    return lines[0]


def test_a_second_stack_on_the_same_names_refuses_to_start_and_the_first_runs_on(tmp_path, node):
    first = NodeProcess(
        "hybrid_bringup",
        "bringup",
        [str(config_file(tmp_path, log_dir=str(tmp_path / "logs")))],
        log_dir=tmp_path,
    )
    client = ServerClient(node)
    try:
        wait_output(first, "bringup: the stack is up", 90.0)
        pids = children(first)
        # a second bringup of the same file: one line, exit 2, nothing started
        second = NodeProcess(
            "hybrid_bringup", "bringup", [str(tmp_path / "bringup.yaml")], log_dir=tmp_path
        )
        line = one_line_refusal(second, 60.0)
        assert line.startswith("bringup: error: ROS_DOMAIN_ID "), line
        assert line.endswith(
            " already: stop that stack, or use another namespace or ROS_DOMAIN_ID"
        )
        # what the discovery wait saw of it (each process is discovered on its own)
        assert re.search(r" has (/epos2_driver|/ik_server|/trajectory_server)", line), line
        assert len(line) < 200, line
        # a demo beside it: the same refusal before it touches its output folder
        out = tmp_path / "demo_out"
        out.mkdir()
        (out / "summary.json").write_text("{}")
        demo = NodeProcess("hybrid_bringup", "demo", [str(out), "--short"], log_dir=tmp_path)
        line = one_line_refusal(demo, 60.0)
        assert line.startswith("demo: error: ROS_DOMAIN_ID ") and line.endswith("ROS_DOMAIN_ID")
        assert sorted(p.name for p in out.iterdir()) == ["summary.json"]
        # the first stack is untouched and every node name on the graph is there once
        client.wait_until_up(first)
        assert client.state() == "active"
        assert first.alive() and not any(gone(pid) for pid in pids.values())
        names = node.get_node_names_and_namespaces()
        probe = f"_bringup_{first.proc.pid}"  # one per process, hidden
        for name in ("epos2_driver", "ik_server", "trajectory_server", probe):
            assert names.count((name, "/")) == 1, names
        assert ("bringup", "/") not in names
        # another namespace is free: a second stack comes up there beside the first
        other = tmp_path / "robot2.yaml"
        other.write_text(
            "namespace: /robot2\n"
            "nodes: {driver: {enabled: false}, trajectory_server: {enabled: false}}\n"
        )
        robot2 = NodeProcess("hybrid_bringup", "bringup", [str(other)], log_dir=tmp_path)
        wait_output(robot2, "bringup: the stack is up", 60.0)
        robot2.proc.send_signal(signal.SIGINT)
        assert robot2.wait(timeout=30.0) == 0, robot2.output()
        robot2.stop()
        first.proc.send_signal(signal.SIGINT)
        assert first.wait(timeout=40.0) == 0, first.output()
    finally:
        first.stop()
        client.close()


def test_print_gives_command_lines_that_run_as_printed(tmp_path, domain):
    path = tmp_path / "ik_only.yaml"
    path.write_text(
        "nodes:\n"
        "  driver: {enabled: false}\n"
        "  trajectory_server: {enabled: false}\n"
        "  ik_server: {parameters: {service_qos_depth: 123}}\n"
    )
    printed = subprocess.run(
        [str(executable("hybrid_bringup", "bringup")), str(path), "--print"],
        capture_output=True,
        text=True,
        timeout=60.0,
    )
    assert printed.returncode == 0, printed.stderr
    lines = printed.stdout.strip().splitlines()
    commands = [line for line in lines if not line.startswith("#")]
    assert lines[1] == "# ik_server: hybrid_kinematics ik_server" and len(commands) == 1
    argv = shlex.split(commands[0])
    # every file on it exists after bringup has exited (no temporary folder)
    files = [a for i, a in enumerate(argv) if argv[i - 1] == "--params-file"]
    assert files and all(Path(f).is_file() for f in files)
    assert argv[-2:] == ["-p", "service_qos_depth:=123"]
    log = tmp_path / "ik.log"
    with open(log, "w") as out:
        proc = subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT)
        try:
            end = time.monotonic() + 60.0
            while "service QoS depth 123" not in log.read_text():
                assert proc.poll() is None and time.monotonic() < end, log.read_text()
                time.sleep(0.1)
            proc.send_signal(signal.SIGINT)
            assert proc.wait(timeout=20.0) == 0, log.read_text()
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()

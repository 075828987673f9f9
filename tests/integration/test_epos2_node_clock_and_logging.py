"""Wall time and ROS logging, against the installed epos2_driver_sim run as
``--ros-args -p autostart:=true --log-level debug``: autostart, joint_states stamped with the
wall clock, streaming; every output line is in the ROS log format (no bare Python logging
lines), with debug lines for the lifecycle, the SDO configuration writes and the flow
control. (use_sim_time is refused: tests/integration/test_sim_time.py; the lines of a healthy
run at the default level: test_epos2_node_log_lines.py.)
"""

import os
import re
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from epos2_helpers import smooth_move  # noqa: E402
from epos2_node_client import HOME, recover_if_faulted, sim_client  # noqa: E402

from hybrid_interfaces.msg import MotionStatus  # noqa: E402

ROS_LINE = re.compile(r"^\[(DEBUG|INFO|WARN|ERROR|FATAL)\] \[\d+\.\d+\] \[[\w.]+\]: ")
MOVE_S = 1.5


@pytest.fixture(scope="module")
def ros(tmp_path_factory):
    yield from sim_client(
        tmp_path_factory.mktemp("epos2_clock"),
        "epos2_clock_test_client",
        f"clock-{os.getpid()}",
        ["-p", "autostart:=true", "--log-level", "debug"],
    )


@pytest.fixture(autouse=True)
def recovered(ros):
    """A motion that ended in a FAULT (a starved simulator) does not spoil the next tests,
    which share the node, nor pytest's rerun of the failed one."""
    recover_if_faulted(*ros)
    yield


def test_autostart_publishes_joint_states_stamped_with_the_wall_clock(ros):
    client, proc = ros
    client.wait_for(lambda: len(client.joint_states) >= 5, 20.0, "joint_states")
    assert client.state() == "active", proc.output()
    last = client.joint_states[-1].header.stamp
    assert abs(last.sec + last.nanosec * 1e-9 - time.time()) < 5.0, "system time, not sim time"
    client.wait_for(lambda: client.own_diagnostics(), 10.0, "/diagnostics")


def test_a_trajectory_streams_and_a_refused_one_is_logged(ros):
    client, proc = ros
    start = client.joint_states[-1].position
    names, t, pos, vel = smooth_move(MOVE_S, 10, home=start)
    n = client.send(names, t, pos, vel)
    status = client.next_final_status(n)
    assert status.state == MotionStatus.FINISHED, status.reason
    client.spin(0.3)
    assert np.allclose(client.joint_states[-1].position, pos[-1], atol=2e-5)
    # one refused trajectory: the driver module logs it with Python logging
    n = client.send(*smooth_move(1.0, 10, home=HOME, amplitude=np.full(7, 5.0)))
    assert client.next_final_status(n).state == MotionStatus.REJECTED


def test_every_output_line_is_ros_logging_with_useful_debug_lines(ros):
    client, proc = ros
    client.spin(0.5)
    lines = [line for line in proc.output().splitlines() if line.strip()]
    bare = [line for line in lines if not ROS_LINE.match(line)]
    assert not bare, "lines outside the ROS log format:\n" + "\n".join(bare[:20])
    text = "\n".join(lines)
    assert not re.search(r"^(WARNING|ERROR|INFO|DEBUG|CRITICAL):", text, re.M)
    # lifecycle transitions
    for transition in (r"on_configure \(from unconfigured\)", r"on_activate \(from inactive\)"):
        assert re.search(r"^\[DEBUG\] .* \[epos2_driver\]: " + transition, text, re.M)
    # SDO configuration writes, with the object names
    assert re.search(
        r"^\[DEBUG\] .* \[epos2_driver\.bus\]: drive 1: SDO write 0x1017:00 "
        r"\(Producer Heartbeat Time\) = 100",
        text,
        re.M,
    )
    assert "drive 7: SDO write 0x6060:00 (Modes of Operation) = 7" in text
    assert "drive 3: controlword 0x001F by RPDO3, applied on the next SYNC (IPM start)" in text
    # flow control: bursts summed up, a few lines per second, not one per frame
    flow = [line for line in lines if "[epos2_driver.bus]: flow: " in line]
    assert flow, "no flow-control debug line"
    assert len(flow) <= MOVE_S / 0.25 + 4, f"{len(flow)} flow lines for a {MOVE_S} s move"
    # a Python logging record of the driver module, through the ROS logger
    assert re.search(r"^\[ERROR\] .* \[epos2_driver\.driver\]: motion REJECTED: ", text, re.M)
    # the detail behind the one-line events (test_epos2_node_log_lines.py) at debug level
    for detail in (
        r"drive 1 \(leg_a\): firmware 0x\w+, encoder 500 lines .* fault reaction",
        r"CAN bus: frames paced to \d+ % of 1 Mbit/s",
        r"drive 7 \(tool_roll\): homing with method 35",
        r"drive 7 \(tool_roll\): homed with method 35 .* in [\d.]+ s, at 0 rad",
        r"trajectory \d+: 151 points \(0 already past, 1 at the start\) -> \d+ knots over 1.500 s;"
        r" velocities as given; resampling error leg_a ",
    ):
        assert re.search(r"^\[DEBUG\] .* \[epos2_driver\.driver\]: " + detail, text, re.M), detail

"""The log of a healthy run reads as one line per event, each under 160 characters, with no
WARN or ERROR: the installed epos2_driver_sim with ``autostart:=true`` at the default log
level through start-up (configure, activate, homing), one motion, ``~/init`` again (all axes
referenced: a short answer) and SIGINT. The detail behind each line is at debug level
(test_epos2_node_clock_and_logging.py).
"""

import os
import re
import signal

import pytest

rclpy = pytest.importorskip("rclpy")

from epos2_helpers import smooth_move  # noqa: E402
from epos2_node_client import NAMES, NodeClient, sim_process, starved  # noqa: E402
from ros_helpers import call  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from hybrid_interfaces.msg import MotionStatus  # noqa: E402

MAX_LINE = 160
#: Whole runs tried when the simulator, starved on a loaded machine, faults the motion (the
#: run was then not a healthy one; epos2_node_client.STARVED).
ATTEMPTS = 3


def healthy_run(tmp_path, client, attempt):
    """Start, one motion, ~/init, SIGINT; (output, ~/init answer, exit code), None if starved."""
    proc = sim_process(tmp_path, f"lines-{os.getpid()}-{attempt}", ["-p", "autostart:=true"])
    try:
        client.statuses.clear()
        client.joint_states.clear()
        client.wait_until_up(proc)
        client.wait_for(lambda: len(client.joint_states) >= 3, 30.0, "joint_states")
        n = client.send(*smooth_move(1.0, 10, home=client.joint_states[-1].position))
        status = client.next_final_status(n)
        if status.state == MotionStatus.FAULT and starved(status.reason):
            return None
        assert status.state == MotionStatus.FINISHED, status.reason + proc.output()
        answer = call(client.node, client.init, Trigger.Request(), timeout=30.0)
        proc.proc.send_signal(signal.SIGINT)
        code = proc.wait(30.0)
        return proc.output(), answer, code
    finally:
        proc.stop()


def test_a_healthy_run_logs_one_short_line_per_event_and_no_warning(tmp_path):
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("epos2_log_lines_client", context=ctx)
    try:
        client = NodeClient(node)
        for attempt in range(ATTEMPTS):
            run = healthy_run(tmp_path, client, attempt)
            if run is not None:
                break
        else:
            pytest.fail(f"the simulator starved the motion in {ATTEMPTS} runs")
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    out, answer, code = run
    assert code == 0, out
    lines = [line for line in out.splitlines() if line.strip()]
    long = [line for line in lines if len(line) > MAX_LINE]
    assert not long, f"{len(long)} lines over {MAX_LINE} characters:\n" + "\n".join(long)
    bad = [line for line in lines if re.match(r"\[(WARN|ERROR|FATAL)\]", line)]
    assert not bad, "warnings in a healthy run:\n" + "\n".join(bad)
    # ~/init on referenced axes: a short answer, not each axis' homing story
    assert answer.success
    assert answer.message == (
        f"drives configured and enabled; nothing to home: {', '.join(NAMES)} already referenced"
    )
    # one line per event
    for event, count in (
        (r"commissioning of 7 drives read \(firmware 0x\w+\): fits", 1),
        (r"not referenced yet: " + ", ".join(NAMES), 1),
        (r"configured 7 drives on sim_socketcan:", 1),
        (r"homing " + ", ".join(NAMES) + "$", 1),
        (r"homing: homed " + ", ".join(NAMES) + r" in [\d.]+ s$", 1),
        (r"trajectory \d+: 101 points, 1.000 s \(\d+ knots\), resampling error <= ", 1),
        (r"trajectory \d+ finished$", 1),
        (r"nothing to home: ", 1),
        (r"node shutting down \(SIGINT\)", 1),
    ):
        found = [line for line in lines if re.search(r"\]: " + event, line)]
        assert len(found) == count, f"{event!r}: {found}\n{out}"
    assert len(lines) <= 15, out

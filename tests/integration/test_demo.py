"""The demo's short form, as CI runs it: the installed ``demo --short`` into a tmp folder.

One run (about 40 s on two cores): the paper's moves on a 0.04 m line through every node
(driver with simulated drives, ik_server, trajectory_server, bag recorder), this module's
own ROS_DOMAIN_ID. Checked: exit 0; one progress line per move; can.log, bag/ (MCAP, v9,
the four topics), the PNGs, summary.json and logs/ exist; the summary says every move
succeeded, no buffer underflow, and the commanded PVT knots (decoded from can.log, through
the unit scaling and the forward kinematics) lie within 0.1 mm of the line; no process of
the run is left; a bad bring-up file ends with exit 2 and the key named.
"""

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

from epos2_node_client import frames_of, read_can_log  # noqa: E402
from ros_helpers import executable  # noqa: E402
from test_trajectory_server_client import own_domain  # noqa: E402

from hybrid_bringup.bags.info import bag_info  # noqa: E402
from hybrid_bringup.demo.report import PLOT_FILES  # noqa: E402

#: s, the whole short run (it takes about 40 s; a loaded CI machine needs more).
TIMEOUT = 150.0
#: m, the largest distance of a commanded knot's tool0 from the line (the issue's 0.1 mm).
KNOT_DEVIATION = 1e-4
TOPICS = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/epos2_driver/joint_trajectory": "trajectory_msgs/msg/JointTrajectory",
    "/epos2_driver/motion_status": "hybrid_interfaces/msg/MotionStatus",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
}


def leftovers(domain: str) -> list:
    """Processes (other than this one) of this checkout's install with the module's domain.

    Both are needed: other test sessions on the machine may draw the same ROS_DOMAIN_ID.
    """
    install = str(executable("hybrid_bringup", "demo").parents[3]).encode()
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            env = (entry / "environ").read_bytes().split(b"\0")
            stat = (entry / "stat").read_text().split()
        except OSError:
            continue
        if f"ROS_DOMAIN_ID={domain}".encode() not in env or stat[2] == "Z":
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ")
        except OSError:
            continue
        if install in cmdline:
            found.append((entry.name, cmdline))
    return found


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "out"
    domain = own_domain(41)
    try:
        started = time.monotonic()
        proc = subprocess.run(
            [str(executable("hybrid_bringup", "demo")), str(out), "--short"],
            capture_output=True,
            text=True,
            timeout=TIMEOUT,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
        took = time.monotonic() - started
        print(f"demo --short took {took:.1f} s\n{proc.stdout}", file=sys.stderr)
        yield proc, out, os.environ["ROS_DOMAIN_ID"]
    finally:
        domain.undo()


def _explain(proc, out: Path) -> str:
    logs = ""
    for log in sorted((out / "logs").glob("*.log")) if (out / "logs").is_dir() else []:
        logs += f"\n--- {log.name}:\n" + "\n".join(log.read_text().splitlines()[-15:])
    return f"--- stdout:\n{proc.stdout}\n--- stderr:\n{proc.stderr}{logs}"


def test_the_short_demo_exits_0_and_shows_one_line_per_move(run):
    proc, out, _ = run
    assert proc.returncode == 0, _explain(proc, out)
    lines = proc.stdout.splitlines()
    moves = [line for line in lines if re.match(r"move \d/\d ", line)]
    assert [m.split()[1] for m in moves] == ["1/3", "2/3", "3/3"], proc.stdout
    assert all("100%" in m and "done in" in m for m in moves), moves
    assert lines[-1].startswith("demo: done in"), lines[-1]
    assert "buffer underflows: 0" in proc.stdout


def test_the_outputs_exist(run):
    proc, out, _ = run
    assert proc.returncode == 0, _explain(proc, out)
    can_log = (out / "can.log").read_text().splitlines()
    assert len(can_log) > 1000 and can_log[0].startswith("(")  # candump -L: "(time) iface id#data"
    assert (out / "bag" / "metadata.yaml").is_file()
    for name in PLOT_FILES.values():
        png = out / name
        assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    assert {p.name for p in (out / "logs").iterdir()} >= {
        "driver.log",
        "ik_server.log",
        "trajectory_server.log",
        "recorder.log",
    }


def test_the_summary_says_every_move_succeeded_without_underflow_on_the_line(run):
    proc, out, _ = run
    assert proc.returncode == 0, _explain(proc, out)
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["moves"]) == ["to_line_start", "line", "back_home"]
    for name, move in summary["moves"].items():
        assert move["succeeded"] and move["error_code"] == 1, (name, move["message"])
        assert move["buffer_underflows"] == 0
        # the commanded knots, decoded from can.log, map back onto the move's segment
        assert move["commanded_max_deviation_m"] < KNOT_DEVIATION, (name, move)
        assert 0 < move["planned_duration_s"] < move["wall_duration_s"]
    assert summary["buffer_underflows"] == 0 and summary["underflow_status_reports"] == 0
    assert summary["largest_deviation"]["commanded_m"] < KNOT_DEVIATION
    points = summary["pvt_points"]
    assert len(points) == 7 and len(set(points.values())) == 1 and min(points.values()) > 30
    line = summary["moves"]["line"]
    assert abs(line["goal_position_m"][1] - line["start_position_m"][1]) == pytest.approx(
        0.04, abs=1e-3
    )
    # the printed table's final error is summary.json's, move by move
    rows = {
        cells[0]: cells
        for cells in (line.split() for line in proc.stdout.splitlines())
        if cells and cells[0] in summary["moves"] and cells[-1] == "ok"
    }
    assert list(rows) == list(summary["moves"]), proc.stdout
    for name, move in summary["moves"].items():
        assert rows[name][4] == f"{move['final_position_error_m'] * 1000:.4f}", proc.stdout


def test_the_bag_holds_the_four_topics(run):
    proc, out, _ = run
    assert proc.returncode == 0, _explain(proc, out)
    info = bag_info(out / "bag")
    assert (info.storage, info.version) == ("mcap", 9)
    topics = {t.name: t for t in info.topics}
    assert {name: t.msgtype for name, t in topics.items()} == TOPICS
    # one trajectory per move on the PVT stream topic; the rest streamed all along
    assert topics["/epos2_driver/joint_trajectory"].count == 3
    assert topics["/joint_states"].count > 50 and topics["/diagnostics"].count >= 3
    assert topics["/epos2_driver/motion_status"].count >= 6  # MOVING and FINISHED per move


def test_no_process_of_the_run_is_left(run):
    proc, out, domain = run
    assert leftovers(domain) == []


def test_ctrl_c_mid_line_stops_the_stack_and_leaves_no_process(tmp_path):
    domain = own_domain(43)
    out = tmp_path / "out"
    log = tmp_path / "demo.log"
    try:
        with open(log, "w") as f:
            proc = subprocess.Popen(
                [str(executable("hybrid_bringup", "demo")), str(out)],
                stdout=f,
                stderr=subprocess.STDOUT,
                env={**os.environ, "PYTHONUNBUFFERED": "1"},
            )
            end = time.monotonic() + TIMEOUT
            while "move 2/3 line" not in log.read_text():
                assert proc.poll() is None and time.monotonic() < end, log.read_text()
                time.sleep(0.1)
            time.sleep(0.8)  # into the line's motion
            proc.send_signal(signal.SIGINT)
            assert proc.wait(timeout=60) == 130, log.read_text()
        text = log.read_text()
        assert "demo: SIGINT: stopping the stack" in text, text
        assert "demo: interrupted during step 'move line'" in text, text
        assert leftovers(os.environ["ROS_DOMAIN_ID"]) == [], text
    finally:
        domain.undo()
    # the drives were halted, then powered off, and the CAN log closed with it
    frames = read_can_log(out / "can.log")
    for node_id in range(1, 8):
        halts = frames_of(frames, 0x400 + node_id, bytes([0x0F, 0x01]))
        offs = frames_of(frames, 0x600 + node_id, bytes([0x2B, 0x40, 0x60, 0x00, 0x06, 0x00]))
        assert halts and offs and offs[-1] > halts[-1], node_id
    assert not (out / "summary.json").exists()


def test_a_bad_config_ends_with_exit_2_naming_the_key(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("transport: {kind: sim}\nnodes: {driver: {parameters: {can_channel: x}}}\n")
    proc = subprocess.run(
        [str(executable("hybrid_bringup", "demo")), str(tmp_path / "out"), "--config", str(bad)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2
    assert "nodes.driver.parameters.can_channel: set by the transport" in proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "out").exists()

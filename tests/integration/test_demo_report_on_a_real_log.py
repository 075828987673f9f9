"""The demo's report on a real CAN log: the installed ``epos2_driver_sim`` (driver and seven
simulated drives, ``-p can_log:=...``) and ``trajectory_server`` as processes, MoveLinear goals
home -> line start -> line end (conventions §9) sent through DDS by a user's client, then
``hybrid_bringup.demo.report.write_report`` on the log the driver wrote and the outcomes the
client saw.

Checked: the line's PVT knots decoded from can.log map, through the description's unit
scaling and the forward kinematics, onto the commanded line within 0.1 mm; the simulated
drives' actual positions give a finite, small deviation; no buffer underflow; every PVT
record of the log lies inside a move's [sent_at, ended_at] window (the log's timestamps and
``time.time()`` share one time base); the plots are PNGs matplotlib reads back; summary.json
has its documented keys.
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path
from typing import List

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from epos2_node_client import sim_process  # noqa: E402
from ros_helpers import call  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402
from test_trajectory_server_client import (  # noqa: E402
    SUCCEEDED,
    ServerClient,
    linear_goal,
    own_domain,
    server_process,
)

from hybrid_bringup.demo import MoveOutcome  # noqa: E402
from hybrid_bringup.demo.report import write_report  # noqa: E402
from hybrid_bringup.demo.summary import SUMMARY_KEYS  # noqa: E402
from hybrid_interfaces.action import MoveLinear  # noqa: E402
from hybrid_kinematics import load_robot  # noqa: E402

#: As test_trajectory_server_actions: the driver's rounding check needs 0.8 at 20 ms records.
ACCELERATION_SCALING = 0.8
PERIOD = 0.02
#: The issue's bound for the commanded knots (m).
LINE_TOLERANCE = 1e-4

robot = load_robot()
E_HOME = robot.forward(robot.home_joints)
LINE_START, LINE_END = E_HOME.copy(), E_HOME.copy()
LINE_START[1, 3] -= 0.1
LINE_END[1, 3] += 0.1


def run_line_experiment(tmp: Path, domain_offset: int = 41) -> tuple[Path, List[MoveOutcome]]:
    """Run home -> line start -> line end on the real stack; the can.log and the outcomes."""
    domain = own_domain(domain_offset)
    can_log = tmp / "can.log"
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("demo_report_test_client", context=ctx)
    driver = sim_process(tmp, f"demoreport-{os.getpid()}", ["-p", f"can_log:={can_log}"])
    server = server_process(tmp, "-p", f"default_period:={PERIOD}")
    client = ServerClient(node)
    moves: List[MoveOutcome] = []
    try:
        client.wait_until_up(driver)
        client.wait_for_server(server)
        assert call(client.node, client.init, Trigger.Request(), timeout=20.0).success
        for name, target in (("to_line_start", LINE_START), ("line", LINE_END)):
            goal = linear_goal(target, acceleration_scaling=ACCELERATION_SCALING)
            start_pose = robot.forward(client.standstill())

            def scenario(goal=goal):
                sent = time.time()
                run = client.execute(client.move_linear, goal)
                return sent, time.time(), run

            sent_at, ended_at, run = client.retry_starved(scenario)
            r = run.result
            assert run.status == SUCCEEDED and r.error_code == MoveLinear.Result.SUCCESS, (
                f"{r.message}\n{server.output()[-3000:]}\n{driver.output()[-3000:]}"
            )
            moves.append(
                MoveOutcome(
                    name=name,
                    start_pose=start_pose,
                    goal_pose=target,
                    sent_at=sent_at,
                    ended_at=ended_at,
                    succeeded=True,
                    error_code=int(r.error_code),
                    message=r.message,
                    planned_duration=float(r.duration),
                    final_joints=[float(v) for v in r.final_joint_state.position],
                    tool_position_error=float(r.tool_position_error),
                    tool_orientation_error=float(r.tool_orientation_error),
                    trajectory_seq=int(r.trajectory_seq),
                )
            )
    finally:
        server.stop()
        driver.stop()  # closes the log (the driver's bus is released at shutdown)
        client.close()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        domain.undo()
    return can_log, moves


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("demo_report")
    can_log, moves = run_line_experiment(tmp)
    out = tmp / "out"
    t0 = time.perf_counter()
    summary = write_report(out, can_log, moves)
    elapsed = time.perf_counter() - t0
    print(f"write_report took {elapsed:.2f} s on {can_log.stat().st_size} bytes of log")
    return out, can_log, moves, summary, elapsed


def test_the_lines_pvt_knots_map_onto_the_commanded_line_within_0_1_mm(report):
    out, can_log, moves, summary, _ = report
    line = summary["moves"]["line"]
    knots = line["pvt_points"]
    # 0.2 m at 20 ms records: well over a second of knots, the same number for every drive
    assert len(set(knots.values())) == 1 and min(knots.values()) > 50, knots
    dev = line["commanded_max_deviation_m"]
    print(f"commanded knots' largest deviation from the line: {dev * 1e6:.2f} um")
    assert 0.0 <= dev < LINE_TOLERANCE
    # the knots span the whole line: the last one is at the goal
    assert line["commanded_final_position_error_m"] < LINE_TOLERANCE
    # the approach move too (home -> line start is a MoveLinear as well)
    assert summary["moves"]["to_line_start"]["commanded_max_deviation_m"] < LINE_TOLERANCE


def test_the_simulated_actual_deviation_is_reported_finite_and_small(report):
    """The simulated drives' actual positions through the FK follow the line.

    Measured (six moves, three runs on a loaded 2-core machine): median 0.1-0.4 um, 90 % of
    the SYNC samples within 10-30 um, largest 0.4-0.9 mm. The largest ones are single
    samples in which the simulator's one stepping thread (held up by the load) had advanced
    some drives and not yet the others, so the drives' answers to one SYNC mix instants.
    """
    _, _, _, summary, _ = report
    for name, move in summary["moves"].items():
        dev = move["actual_max_deviation_m"]
        print(
            f"{name}: simulated actual deviation largest {dev * 1e6:.1f} um, 99 % "
            f"{move['actual_p99_deviation_m'] * 1e6:.1f} um, median "
            f"{move['actual_median_deviation_m'] * 1e6:.2f} um"
        )
        assert math.isfinite(dev) and 0.0 <= dev < 5e-3, (name, dev)
        assert move["actual_median_deviation_m"] < 1e-5, name
        assert move["actual_samples"] > 50
        # the drives end at the goal: the server's goal tolerance is 0.5 mm
        assert move["final_position_error_m"] < 5e-4
        assert move["final_orientation_error_rad"] < 5e-3


def test_no_underflow_and_the_frames_are_counted(report):
    _, can_log, _, summary, _ = report
    assert summary["buffer_underflows"] == 0
    assert summary["underflow_status_reports"] == 0
    frames = summary["frames"]
    lines = [ln for ln in can_log.read_text().splitlines() if ln.strip()]
    assert frames["total"] == len(lines)
    assert frames["sent"] == sum(frames["sent_by_kind"].values())
    assert frames["sent_by_kind"]["rpdo1"] == sum(summary["pvt_points"].values()) + sum(
        summary["pvt_end_records"].values()
    )
    assert frames["sent_by_kind"]["sync"] > 100 and frames["received_by_kind"]["tpdo1"] > 700
    # the log's timestamps and the client's time.time() are one time base
    assert summary["pvt_records_outside_moves"] == 0


def test_the_plots_are_pngs_matplotlib_reads_back(report):
    out, _, _, summary, _ = report
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.image as mpimg

    assert set(summary["plots"]) >= {
        "joints_serial",
        "joints_legs",
        "velocities",
        "accelerations",
        "snapshots",
    }
    for name in summary["plots"].values():
        path = out / name
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert path.stat().st_size > 20_000, name
        image = mpimg.imread(path)
        assert image.shape[0] > 300 and image.shape[1] > 300
        assert float(np.std(image[..., :3])) > 0.01, f"{name} is blank"


def test_summary_json_has_its_documented_keys(report):
    out, _, moves, summary, elapsed = report
    data = json.loads((out / "summary.json").read_text())
    assert data == json.loads(json.dumps(summary))
    assert set(data) == set(SUMMARY_KEYS)
    assert list(data["moves"]) == [m.name for m in moves]
    for m in moves:
        move = data["moves"][m.name]
        assert move["wall_duration_s"] == pytest.approx(m.ended_at - m.sent_at)
        assert move["planned_duration_s"] == pytest.approx(m.planned_duration)
        assert 0.0 < move["planned_duration_s"] < move["wall_duration_s"]
    assert elapsed < 60.0  # measured 7-19 s on a loaded 2-core machine

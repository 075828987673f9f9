"""The pure pieces behind the node's ROS behaviour: lifecycle request checks, the standstill
test and final status of the controlled stop, the bus trace, the logging bridge, the
diagnostics entries (what ~/recover clears), the second-driver check of the graph."""

import logging

import pytest

from epos2_driver.bus_trace import FrameTracer, describe_sdo_request, names_from_od
from epos2_driver.controlled_stop import StandstillTracker, final_stop_status
from epos2_driver.diagnostics import ERROR, OK, drive_entry, driver_entry, since_recover
from epos2_driver.driver import DriveReport
from epos2_driver.errors import DriveFault
from epos2_driver.graph_check import full_name, other_drivers, other_nodes
from epos2_driver.lifecycle_requests import resolve_transition
from epos2_driver.log_bridge import RosLogHandler, python_level
from epos2_driver.master import DriveStatus
from epos2_driver.motion import MotionState, MotionStatus
from epos2_driver.protocol.cia402 import State402
from epos2_driver.protocol.od import build_epos2_od

UNCONFIGURED = [(1, "configure"), (5, "shutdown")]


@pytest.mark.parametrize(
    "tid, label, expected",
    [(1, "", 1), (0, "configure", 1), (0, "shutdown", 5), (3, "configure", 1)],
)
def test_a_transition_of_the_current_state_is_accepted(tid, label, expected):
    choice = resolve_transition(tid, label, "unconfigured", UNCONFIGURED)
    assert choice.accepted and choice.transition_id == expected


@pytest.mark.parametrize("tid, label", [(3, ""), (0, ""), (99, ""), (0, "activate"), (1, "x")])
def test_any_other_request_is_refused_naming_the_valid_ones(tid, label):
    choice = resolve_transition(tid, label, "unconfigured", UNCONFIGURED)
    assert not choice.accepted
    assert "'unconfigured'" in choice.reason and "configure (1), shutdown (5)" in choice.reason


def _status(position, t, statusword=0x0237):  # Operation enabled
    return DriveStatus(statusword, 0x4000, position, t)


def test_standstill_needs_a_whole_window_of_reports_after_the_halt():
    tracker = StandstillTracker([1, 2], since=10.0, window=0.03, tolerance=2)
    assert not tracker.update(1, _status(500, 9.99))  # before the halt: ignored
    for k in range(4):  # decelerating
        assert not tracker.update(1, _status(500 + 100 * k, 10.01 + 0.01 * k))
    assert not tracker.update(1, _status(900, 10.05))
    assert not tracker.update(1, _status(901, 10.06))
    assert not tracker.update(1, _status(900, 10.065))  # 10.04 (800 qc) still in the window
    assert tracker.update(1, _status(901, 10.085))  # 30 ms within 2 qc
    assert tracker.pending == [2]
    assert tracker.update(2, _status(0, 10.02, statusword=0x0221))  # Ready to switch on
    assert tracker.pending == []


def test_final_stop_status_keeps_the_motion_counts_and_faults():
    moving = MotionStatus(MotionState.MOVING, points_total=100, points_sent=0)
    halted = final_stop_status(moving, "node shutting down (SIGINT)", points_sent=42)
    assert halted.state == MotionState.HALTED and (halted.points_sent, halted.points_total) == (
        42,
        100,
    )
    assert halted.reason == "node shutting down (SIGINT): drives halted and power stages off"
    fault = MotionStatus(MotionState.FAULT, "drive 6 (wrist_3): EMCY", 6, "wrist_3")
    kept = final_stop_status(
        fault,
        "cleanup",
        still_moving=["drive 2 (leg_b)"],
        quick_stopped=["drive 2 (leg_b)", "drive 3 (leg_c)"],
        timeout=2.0,
    )
    assert kept.state == MotionState.FAULT and kept.node_id == 6
    assert kept.reason.startswith("drive 6 (wrist_3): EMCY; cleanup: ")
    assert "quick stop after 2.0 s for drive 2 (leg_b), drive 3 (leg_c)" in kept.reason
    assert "still moving, left in their quick stop ramp: drive 2 (leg_b)" in kept.reason
    assert final_stop_status(MotionStatus(MotionState.FINISHED), "x").state == MotionState.IDLE


def test_sdo_writes_are_described_reads_are_not():
    names = names_from_od(build_epos2_od(1))
    assert (
        describe_sdo_request(bytes([0x2B, 0x40, 0x60, 0, 0x0F, 1, 0, 0]), names)
        == "SDO write 0x6040:00 (Controlword) = 271 (0x010F)"
    )
    assert describe_sdo_request(bytes([0x40, 0x41, 0x60, 0, 0, 0, 0, 0]), names) is None
    assert "segmented, 8 bytes" in describe_sdo_request(bytes([0x21, 0xC1, 0x20, 0, 8, 0, 0, 0]))


def test_the_tracer_sums_up_bursts_and_shows_control_frames():
    tracer = FrameTracer(burst_gap=0.003, flow_period=0.25)
    assert tracer.frame(0x000, bytes([0x01, 0x03]), 0.0) == ["NMT start to node 3"]
    t = 1.0
    for _burst in range(3):
        for _k in range(10):
            for node_id in (1, 2):
                assert tracer.frame(0x200 + node_id, bytes(7) + b"\x0a", t) == []
            t += 0.0001
        t += 0.05
    assert tracer.flush(t) and tracer.flush(t + 0.01) == []
    # controlwords are held back (the seven 0x001F of a start go out back to back) until the
    # next frame of another kind, or the timer's flush
    assert tracer.frame(0x301, bytes([0x0F, 0x01]), t + 0.3) == []
    assert tracer.frame(0x302, bytes([0x0F, 0x01]), t + 0.3) == []
    assert tracer.frame(0x000, bytes([0x01, 0x03]), t + 0.31) == [
        "drive 1: controlword 0x010F by RPDO2 (IPM halt)",
        "drive 2: controlword 0x010F by RPDO2 (IPM halt)",
        "NMT start to node 3",
    ]
    assert tracer.frame(0x303, bytes([0x1F, 0x00]), t + 0.4) == []
    assert tracer.flush(t + 0.41) == ["drive 3: controlword 0x001F by RPDO2 (IPM start)"]


def test_the_tracer_says_how_many_records_a_stream_sent():
    tracer = FrameTracer()
    tracer.frame(0x601, bytes([0x2F, 0x60, 0x60, 0, 7, 0, 0, 0]), 0.0)  # mode 7: count from 0
    for k in range(5):
        tracer.frame(0x201, bytes(7) + (b"\x00" if k == 4 else b"\x0a"), 1.0 + k * 1e-4)
    (line,) = tracer.flush(2.0)
    assert line.startswith("flow: 1 burst, +5 PVT records to each of 1 drives (sent 5 per")
    assert line.endswith("end record sent to 1 drives")


class _FakeRosLogger:
    def __init__(self, name="epos2_driver", sink=None):
        self.name, self.sink = name, sink if sink is not None else []

    def get_child(self, name):
        return _FakeRosLogger(f"{self.name}.{name}", self.sink)

    def __getattr__(self, severity):
        return lambda text: self.sink.append((severity, self.name, text))


def test_python_records_go_to_a_child_of_the_node_logger_at_their_level():
    ros = _FakeRosLogger()
    handler = RosLogHandler(ros)
    log = logging.getLogger("epos2_driver.test_bridge")
    log.addHandler(handler)
    log.propagate = False
    try:
        log.setLevel(logging.DEBUG)
        log.debug("d")
        log.warning("w %d", 3)
        logging.getLogger("canopen.x").addHandler(handler)
        logging.getLogger("canopen.x").error("e")
    finally:
        log.removeHandler(handler)
        logging.getLogger("canopen.x").removeHandler(handler)
    assert ros.sink == [
        ("debug", "epos2_driver.test_bridge", "d"),
        ("warning", "epos2_driver.test_bridge", "w 3"),
        ("error", "epos2_driver.canopen.x", "e"),
    ]
    assert python_level(10) == logging.DEBUG and python_level(0) == logging.INFO


def _report(history=(), lost=False, state=State402.OPERATION_ENABLED):
    return DriveReport(
        "wrist_3", 6, state, 0x1237, 0x4000, "16..60", 0.0, 0.01, lost,
        history[-1] if history else None, tuple(history), referenced=True,
    )  # fmt: skip


def test_recover_clears_the_emcy_history_and_the_drive_is_ok_again():
    emcy = DriveFault(6, 0x2310, 0x01, "over-current")
    fault = MotionStatus(MotionState.FAULT, "drive 6 (wrist_3): EMCY 0x2310", 6, "wrist_3")
    before = drive_entry(_report([emcy]), "/r1/epos2_driver", fault)
    assert before.level == ERROR and before.name == "/r1/epos2_driver: wrist_3 (node 6)"
    after = since_recover(_report([emcy]), acknowledged=1)
    entry = drive_entry(after, "/r1/epos2_driver", MotionStatus(MotionState.IDLE, "recovered"))
    values = dict(entry.values)
    assert entry.level == OK and values["last_emcy"] == values["error_history"] == ""
    lost = drive_entry(_report(lost=True), "/r1/epos2_driver", fault)
    assert lost.level == ERROR and lost.message.startswith("lost: ")
    overall = driver_entry("/r1/epos2_driver", "virtual:x", "active", "", fault)
    assert overall.level == ERROR and overall.name == "/r1/epos2_driver: driver"


def test_a_second_driver_is_found_from_the_graph_but_not_a_recorder():
    own = "/epos2_driver"
    status, traj = f"{own}/motion_status", f"{own}/joint_trajectory"
    drivers = {"/other"}  # the nodes that publish a motion status
    assert other_nodes([own, "/a", own], own) == ["/a", own] and other_nodes(["/a"], own) == ["/a"]
    alone = other_drivers(own, status, [own], traj, [own, "/bag_record"], drivers.__contains__)
    assert alone == {}, "a recorder takes the trajectories but is no driver"
    found = other_drivers(
        own, status, [own, own, "/bag_play"], traj, [own, own, "/other"], drivers.__contains__
    )
    assert found == {
        own: "a second /epos2_driver is on the graph (another stack in this ROS domain?)",
        "/bag_play": "/bag_play also publishes /epos2_driver/motion_status: statuses mix",
        "/other": "another driver, /other, takes /epos2_driver/joint_trajectory too",
    }
    assert full_name("epos2_driver", "/") == own and full_name("d", "/r1") == "/r1/d"

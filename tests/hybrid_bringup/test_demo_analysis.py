"""The demo's analysis on synthetic logs made with the driver's own codecs: the paper's line
(conventions §9) through the inverse kinematics, encoded with the description's scalings into
PVT records and status TPDOs, decoded and mapped back through the forward kinematics."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import List, Optional

import numpy as np
import pytest

from epos2_driver.protocol.emcy_codes import BufferStatusBit, EmcyCode, encode_emcy
from epos2_driver.protocol.pvt import encode_pvt, end_record
from epos2_driver.units import axis_scalings
from hybrid_bringup.demo import MoveOutcome
from hybrid_bringup.demo.analysis import analyse, segment_distances
from hybrid_bringup.demo.can_log import read_can_log
from hybrid_bringup.demo.pvt import JointMap, decode_records, joint_knots
from hybrid_bringup.errors import AnalysisError, PvtDecodeError
from hybrid_kinematics import load_robot

ROBOT = load_robot()
NODES = (1, 2, 3, 4, 5, 6, 7)
T0 = 1_797_000_000.0
PERIOD_MS = 20


def line_poses(n: int = 81):
    E = ROBOT.forward(ROBOT.home_joints)
    start, end = E.copy(), E.copy()
    start[1, 3] -= 0.1
    end[1, 3] += 0.1
    s = np.linspace(0.0, 1.0, n)
    s = s * s * (3.0 - 2.0 * s)  # smooth start and stop
    Ts = np.repeat(E[None], n, axis=0)
    Ts[:, 1, 3] = start[1, 3] + s * 0.2
    return start, end, Ts


@dataclass
class SyntheticRun:
    path: Path
    move: MoveOutcome
    joints: np.ndarray  # the knots' exact joints


def _line(t: float, cob: int, data: bytes, direction: str = "T") -> str:
    return f"({t:.6f}) vcan0 {cob:03X}#{data.hex().upper()} {direction}\n"


def write_line_log(
    path: Path,
    *,
    perturb: Optional[tuple] = None,
    emcy: List[bytes] = (),
    drop_record_of: Optional[int] = None,
    actual_offset_counts: int = 0,
    late_answers: bool = False,
) -> SyntheticRun:
    """A can.log of the line: PVT records (RPDO1), SYNC + status TPDOs, optional EMCYs.

    Args:
        perturb: (knot, joint, counts) added to one record's position.
        emcy: EMCY payloads sent by node 3 in the middle of the move.
        drop_record_of: a node that misses its last moving record.
        actual_offset_counts: added to every actual position of wrist_2 (node 5).
        late_answers: log the SYNC after its answers (as a held-up simulator does).
    """
    start, end, Ts = line_poses()
    joints, ok = ROBOT.inverse_many(Ts, 0.0, seed=ROBOT.home_joints)
    assert ok.all()
    velocities = np.gradient(joints, PERIOD_MS * 1e-3, axis=0)
    velocities[0] = velocities[-1] = 0.0
    scalings = axis_scalings(ROBOT.description)
    counts = np.array(
        [[s.position_to_counts(q[j]) for j, s in enumerate(scalings)] for q in joints]
    )
    rpm = np.array([[s.velocity_to_rpm(v[j]) for j, s in enumerate(scalings)] for v in velocities])
    if perturb is not None:
        k, j, dc = perturb
        counts[k, j] += dc
    out = []
    t = T0
    sent_at = T0 - 0.05
    # the PVT records, lockstep: record k to every drive, then the end records
    for k in range(len(joints)):
        for j, node in enumerate(NODES):
            if node == drop_record_of and k == len(joints) - 1:
                continue
            out.append(
                _line(t, 0x200 + node, encode_pvt(int(counts[k, j]), int(rpm[k, j]), PERIOD_MS))
            )
            t += 0.0002
    for j, node in enumerate(NODES):
        out.append(_line(t, 0x200 + node, end_record(int(counts[-1, j]))))
        t += 0.0002
    # the status of every SYNC: the knots' positions as the actual ones (sampled at the knots)
    for k in range(len(joints)):
        t = T0 + 0.1 + k * PERIOD_MS * 1e-3
        answers = []
        for j, node in enumerate(NODES):
            qc = int(counts[k, j]) + (actual_offset_counts if node == 5 else 0)
            status = (0x1437).to_bytes(2, "little") + (0xC000).to_bytes(2, "little")
            answers.append(
                _line(
                    t + 0.0005 + j * 1e-4,
                    0x180 + node,
                    status + qc.to_bytes(4, "little", signed=True),
                    "R",
                )
            )
        sync = _line(t, 0x080, b"")
        out.extend(answers + [sync] if late_answers and k % 3 == 1 else [sync] + answers)
        if k == len(joints) // 2:
            for payload in emcy:
                out.append(_line(t + 0.002, 0x083, payload, "R"))
    ended_at = t + 0.05
    path.write_text("".join(out))
    move = MoveOutcome(
        name="line",
        start_pose=start,
        goal_pose=end,
        sent_at=sent_at,
        ended_at=ended_at,
        succeeded=True,
        error_code=1,
        message="",
        planned_duration=(len(joints) - 1) * PERIOD_MS * 1e-3,
    )
    return SyntheticRun(path, move, joints)


@pytest.fixture
def run(tmp_path):
    return write_line_log(tmp_path / "can.log")


def test_the_knots_decoded_from_the_log_map_back_onto_the_line(run):
    log = read_can_log(run.path)
    analysis = analyse(log, [run.move], ROBOT)
    move = analysis.move("line")
    assert move.commanded_joints.shape == (81, 7)
    # decoded joints: the IK's within one count (leg 0.28 um, wrist 7.9 urad)
    per_count = np.abs(JointMap(ROBOT.description).per_count())
    assert np.all(np.abs(move.commanded_joints - run.joints) <= 0.5 * per_count + 1e-12)
    # and through the FK onto the line, well within 0.1 mm (rounding to counts: a few um)
    assert 0.0 <= move.commanded_max_deviation < 1e-5
    assert move.commanded_final_error[0] < 1e-5
    assert move.commanded_max_orientation_deviation < 1e-4
    assert move.actual_max_deviation < 1e-5 and move.actual.times.size == 81
    assert move.pvt_points == {name: 81 for name in ROBOT.joint_names}
    assert move.end_records == {name: 1 for name in ROBOT.joint_names}
    assert move.frames_sent == 81 * 7 + 7 + 81  # records, end records, SYNCs
    assert analysis.pvt_outside_moves == 0 and analysis.underflows == []


def test_a_knot_off_the_line_is_measured(tmp_path):
    # 200 counts of wrist_2 at a knot: 0.77 mrad (wrist_1 would not do: at y = 0 the tool
    # stands on its axis, the paper's vertical standstill)
    run = write_line_log(tmp_path / "can.log", perturb=(30, 4, 200))
    move = analyse(read_can_log(run.path), [run.move], ROBOT).move("line")
    assert int(np.argmax(move.commanded_deviation)) == 30
    assert 1e-4 < move.commanded_max_deviation < 2e-3


def test_the_actual_positions_come_from_the_status_tpdos(tmp_path):
    run = write_line_log(tmp_path / "can.log", actual_offset_counts=400)
    move = analyse(read_can_log(run.path), [run.move], ROBOT).move("line")
    assert move.commanded_max_deviation < 1e-5  # the records are unchanged
    assert move.actual_max_deviation > 2e-4  # wrist_2 reports 400 counts (1.5 mrad) off
    per_count = JointMap(ROBOT.description).per_count()[4]
    np.testing.assert_allclose(
        move.actual.positions[:, 4] - move.commanded_joints[:, 4], 400 * per_count, atol=1e-9
    )


def test_answers_logged_before_their_sync_still_group_per_sync(tmp_path):
    run = write_line_log(tmp_path / "can.log", late_answers=True)
    move = analyse(read_can_log(run.path), [run.move], ROBOT).move("line")
    assert move.actual.times.size == 81 and move.actual_max_deviation < 1e-5


def test_only_ipm_underflow_emcys_count_as_underflows(tmp_path):
    underflow = encode_emcy(
        EmcyCode.INTERPOLATED_POSITION_MODE,
        0x81,
        int(BufferStatusBit.UNDERFLOW_ERROR | BufferStatusBit.BUFFER_ENABLED).to_bytes(
            2, "little"
        ),
    )
    velocity = encode_emcy(
        EmcyCode.INTERPOLATED_POSITION_MODE,
        0x81,
        int(BufferStatusBit.VELOCITY_ERROR).to_bytes(2, "little"),
    )
    following = encode_emcy(EmcyCode.FOLLOWING_ERROR, 0x81)
    reset = encode_emcy(EmcyCode.NO_ERROR, 0)
    run = write_line_log(tmp_path / "can.log", emcy=[underflow, velocity, following, reset])
    analysis = analyse(read_can_log(run.path), [run.move], ROBOT)
    assert len(analysis.emcy) == 4 and [e.node for e in analysis.emcy] == [3] * 4
    assert len(analysis.underflows) == 1 and analysis.moves[0].underflows == 1
    assert [e.is_ipm_error for e in analysis.emcy] == [True, True, False, False]
    assert analysis.emcy[2].description == "following error"


def test_drives_out_of_lockstep_are_refused_naming_the_nodes(tmp_path):
    run = write_line_log(tmp_path / "can.log", drop_record_of=5)
    with pytest.raises(PvtDecodeError, match=r"different numbers of records .*node 5: 80"):
        analyse(read_can_log(run.path), [run.move], ROBOT)


def test_records_outside_every_move_are_counted(run):
    log = read_can_log(run.path)
    late = MoveOutcome(**{**run.move.__dict__, "sent_at": T0 + 0.5})
    analysis = analyse(log, [late], ROBOT)
    assert analysis.pvt_outside_moves == 81 * 7 + 7
    assert analysis.moves[0].commanded_joints.shape[0] == 0
    assert math.isnan(analysis.moves[0].commanded_max_deviation)


def test_bad_moves_are_refused(run):
    log = read_can_log(run.path)
    bad_pose = MoveOutcome(**{**run.move.__dict__, "goal_pose": np.eye(3)})
    with pytest.raises(AnalysisError, match="goal_pose must be a finite 4x4 pose"):
        analyse(log, [bad_pose], ROBOT)
    backwards = MoveOutcome(**{**run.move.__dict__, "ended_at": run.move.sent_at - 1.0})
    with pytest.raises(AnalysisError, match="is before sent_at"):
        analyse(log, [backwards], ROBOT)
    with pytest.raises(PvtDecodeError, match="node_ids .* has 3 entries"):
        analyse(log, [run.move], ROBOT, node_ids=[1, 2, 3])


def test_knot_times_follow_the_records_time_fields(run):
    log = read_can_log(run.path)
    jm = JointMap(ROBOT.description)
    (knots,) = joint_knots(decode_records(log, jm), jm)
    assert knots.times[0] == 0.0 and knots.times[-1] == pytest.approx(80 * 0.02)
    t, q, qd, qdd = knots.sample(jm, step=0.001)
    np.testing.assert_allclose(q[::20], knots.positions, atol=1e-12)  # through every knot
    np.testing.assert_allclose(qd[::20], knots.velocities, atol=1e-9)


def test_segment_distances():
    a, b = np.zeros(3), np.array([0.0, 1.0, 0.0])
    pts = np.array([[0.0, 0.5, 0.0], [0.3, 0.5, 0.4], [0.0, -1.0, 0.0], [0.0, 2.0, 0.1]])
    np.testing.assert_allclose(segment_distances(pts, a, b), [0.0, 0.5, 1.0, math.hypot(1, 0.1)])
    np.testing.assert_allclose(segment_distances(pts[:1], a, a), [0.5])


def test_node_ids_map_to_joints_with_the_descriptions_scaling():
    jm = JointMap(ROBOT.description, node_ids=[11, 12, 13, 14, 15, 16, 17])
    assert jm.joint_of(13) == 2 and jm.joint_names[2] == "leg_c"
    with pytest.raises(PvtDecodeError, match="node 1 is not one of the robot's drives"):
        jm.joint_of(1)
    with pytest.raises(PvtDecodeError, match="names a node twice"):
        JointMap(ROBOT.description, node_ids=[1, 1, 2, 3, 4, 5, 6])
    # the conventions' leg formula: qc = (q_sync - q) / (0.005 / (2000 * 9)), q_sync(A) = 0.242
    q = jm.positions(np.array([[-208800.0, 0, 0, 0, 0, 0, 0]]))
    assert q[0, 0] == pytest.approx(0.242 + 208800 * 0.005 / 18000)
    v = jm.velocities(np.array([[-3780.0, 0, 0, 0, 0, 0, 0]]))
    assert v[0, 0] == pytest.approx(3780 / 60 / 9 * 0.005)

"""write_report on a synthetic can.log of the line (test_demo_analysis's, made with the driver's
codecs): the PNGs and summary.json it writes, and the errors it names; the pieces of the plots
a reader relies on: the snapshots at even steps along the line, the commanded acceleration,
the joints' deviation at the same y, the paper's values beside ours, titles without raw Unix
times; the demo's table prints summary.json's final error."""

import json
import math

import numpy as np
import pytest
from test_demo_analysis import ROBOT, write_line_log

from hybrid_bringup.demo import MoveOutcome, paper, summary
from hybrid_bringup.demo.analysis import analyse
from hybrid_bringup.demo.can_log import read_can_log
from hybrid_bringup.demo.plots import _title, knot_accelerations, same_y_deviation
from hybrid_bringup.demo.report import PLOT_FILES, SUMMARY_FILE, line_move, write_report
from hybrid_bringup.demo.runner import DemoResult, format_summary
from hybrid_bringup.demo.snapshots import line_snapshots
from hybrid_bringup.demo.summary import MOVE_KEYS, SUMMARY_KEYS
from hybrid_bringup.errors import AnalysisError, CanLogError, ReportError


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("report")
    run = write_line_log(tmp / "can.log")
    out = tmp / "out"
    return out, run, write_report(out, run.path, [run.move], ROBOT)


def test_the_plots_are_pngs_matplotlib_reads_back(report):
    out, _, result = report
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.image as mpimg

    assert result["plots"] == PLOT_FILES
    for name in PLOT_FILES.values():
        path = out / name
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert path.stat().st_size > 20_000, name
        image = mpimg.imread(path)
        assert image.shape[0] > 300 and image.shape[1] > 300
        assert float(np.std(image[..., :3])) > 0.01, f"{name} is blank"


def test_summary_json_is_the_returned_summary_with_its_keys_and_units(report):
    out, run, result = report
    text = (out / SUMMARY_FILE).read_text()
    assert "NaN" not in text and "Infinity" not in text
    data = json.loads(text)
    assert data == result and tuple(data) == SUMMARY_KEYS
    move = data["moves"]["line"]
    assert tuple(move) == MOVE_KEYS
    assert data["can_log"] == "can.log" and data["format"] == summary.FORMAT
    assert data["nodes"] == dict(zip(ROBOT.joint_names, range(1, 8)))
    assert data["pvt_points"] == {n: 81 for n in ROBOT.joint_names}
    assert data["pvt_end_records"] == {n: 1 for n in ROBOT.joint_names}
    assert data["frames"]["sent_by_kind"] == {"rpdo1": 81 * 7 + 7, "sync": 81}
    assert data["frames"]["received_by_kind"] == {"tpdo1": 81 * 7}
    assert data["frames"]["total"] == data["frames"]["sent"] + data["frames"]["received"]
    assert data["buffer_underflows"] == 0 and data["emcy"] == []
    assert 0.0 <= move["commanded_max_deviation_m"] < 1e-5
    assert data["largest_deviation"]["commanded_m"] == move["commanded_max_deviation_m"]
    assert data["largest_deviation"]["move"] == "line"
    assert move["planned_duration_s"] == pytest.approx(1.6)
    assert move["knots_duration_s"] == pytest.approx(1.6)
    assert move["wall_duration_s"] == pytest.approx(run.move.ended_at - run.move.sent_at)
    np.testing.assert_allclose(move["goal_position_m"], run.move.goal_pose[:3, 3])
    # unknown values are null: the synthetic outcome has no result errors
    assert move["result_tool_position_error_m"] is None


def test_every_key_is_documented_in_the_summary_module():
    doc = summary.__doc__
    for key in SUMMARY_KEYS + MOVE_KEYS:
        assert f"``{key}``" in doc, key


def test_moves_of_the_same_name_are_kept_apart(tmp_path):
    run = write_line_log(tmp_path / "can.log")
    first = MoveOutcome(
        **{**run.move.__dict__, "name": "home", "ended_at": run.move.sent_at + 0.01}
    )
    second = MoveOutcome(**{**run.move.__dict__, "name": "home"})
    result = write_report(tmp_path / "out", run.path, [first, second], ROBOT)
    assert list(result["moves"]) == ["home", "home_2"]
    assert result["moves"]["home"]["pvt_points"]["leg_a"] < 81
    assert math.isfinite(result["moves"]["home_2"]["commanded_max_deviation_m"])


def test_errors_name_what_is_wrong(tmp_path):
    run = write_line_log(tmp_path / "can.log")
    with pytest.raises(AnalysisError, match="no moves"):
        write_report(tmp_path / "out", run.path, [], ROBOT)
    bad = tmp_path / "bad.log"
    bad.write_text(run.path.read_text() + "(1.0) vcan0 2O1#00\n")
    lines = len(run.path.read_text().splitlines()) + 1
    with pytest.raises(CanLogError, match=f"bad.log line {lines}: "):
        write_report(tmp_path / "out", bad, [run.move], ROBOT)
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(ReportError, match="cannot create"):
        write_report(blocker / "out", run.path, [run.move], ROBOT)
    never = MoveOutcome(**{**run.move.__dict__, "sent_at": 1.0, "ended_at": 2.0})
    with pytest.raises(AnalysisError, match="no move sent PVT knots"):
        write_report(tmp_path / "out", run.path, [never], ROBOT)


@pytest.fixture(scope="module")
def line(tmp_path_factory):
    run = write_line_log(tmp_path_factory.mktemp("line") / "can.log")
    analysis = analyse(read_can_log(run.path), [run.move], ROBOT)
    return analysis, line_move(analysis)


def test_the_snapshots_stand_at_even_steps_along_the_line(line):
    _, move = line
    a, b = (
        np.asarray(T, dtype=float)[:3, 3]
        for T in (move.outcome.start_pose, move.outcome.goal_pose)
    )
    q = line_snapshots(move.commanded_joints, move.commanded_tool[:, :3, 3], [a, b], 5)
    y = np.array([ROBOT.forward(v)[1, 3] for v in q])
    # the synthetic line, like the paper's, runs -100 .. +100 mm about E_home (y = 0)
    np.testing.assert_allclose(y * 1e3, [-100.0, -50.0, 0.0, 50.0, 100.0], atol=0.01)
    # time-even knots would bunch up at the ends (smooth start and stop)
    k = np.linspace(0, move.commanded_joints.shape[0] - 1, 5).round().astype(int)
    assert abs(move.commanded_tool[k[1], 1, 3] * 1e3 + 50.0) > 5.0


def test_the_commanded_acceleration_is_each_segments_velocity_change():
    t = np.array([0.0, 0.1, 0.12, 0.14])
    v = np.array([[0.0], [0.0], [0.02], [0.03]])
    np.testing.assert_allclose(knot_accelerations(t, v)[:, 0], [0.0, 1.0, 0.5])
    assert knot_accelerations(t[:1], v[:1]).shape == (0, 1)


def test_the_joints_deviation_is_taken_at_the_same_tool_y(line):
    _, move = line
    y, dq = same_y_deviation(move)
    # the synthetic actual samples are the knots: no deviation, anywhere on the line
    assert y.size == move.actual.times.size and np.max(np.abs(dq)) < 1e-9
    shifted = type(move)(
        **{
            **move.__dict__,
            "actual": type(move.actual)(
                move.actual.times, move.actual.counts, move.actual.positions + 1e-5
            ),
        }
    )
    _, dq = same_y_deviation(shifted)
    np.testing.assert_allclose(dq, 1e-5, atol=1e-12)


def test_titles_carry_the_move_and_no_raw_unix_time(line):
    _, move = line
    title = _title(move, "Joint velocities")
    assert "move 'line': 200 mm, planned 1.60 s" in title
    assert str(int(move.outcome.sent_at)) not in title


def test_the_summary_sets_the_papers_values_beside_ours(report):
    _, _, result = report
    values = result["paper"]
    assert values["half_line_m"]["paper"] == 0.1
    assert values["half_line_m"]["run"] == pytest.approx(0.1, abs=1e-6)
    leg_a, leg_b, roll = (values["joints"][n] for n in ("leg_a", "leg_b", "tool_roll"))
    assert leg_a["paper_range"] == [0.24, 0.39] and leg_a["paper_home"] == 0.30
    assert leg_a["description_home"] == pytest.approx(0.30)
    assert leg_a["line_at_home"] == pytest.approx(0.30, abs=1e-6)  # the line passes home
    assert leg_b["paper_home"] is None  # the paper gives no q_B at home
    assert roll["paper_range"] is None and roll["description_range"][1] == pytest.approx(np.pi)
    wrist_2 = values["joints"]["wrist_2"]
    assert wrist_2["paper_home"] == paper.HOME_JOINTS["wrist_2"] == -0.5
    lo, hi = wrist_2["line_range"]
    assert wrist_2["paper_range"][0] <= lo <= hi <= wrist_2["paper_range"][1]


def test_the_table_prints_the_summarys_final_error(report):
    _, run, result = report
    move = MoveOutcome(**{**run.move.__dict__, "tool_position_error": 1.6e-4})
    final = result["moves"]["line"]["final_position_error_m"]
    table = format_summary(DemoResult(moves=[move], summary=result))
    row = table.splitlines()[2].split()
    assert row[0] == "line" and row[4] == f"{final * 1000:.4f}"
    assert "0.1600" not in table  # the result's own error is summary.json's result_tool_...
    assert format_summary(DemoResult(moves=[move])).splitlines()[2].split()[4] == "-"

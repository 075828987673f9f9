"""write_report on a synthetic can.log of the line (test_demo_analysis's, made with the driver's
codecs): the PNGs and summary.json it writes, and the errors it names."""

import json
import math

import numpy as np
import pytest
from test_demo_analysis import ROBOT, write_line_log

from hybrid_bringup.demo import MoveOutcome, summary
from hybrid_bringup.demo.report import PLOT_FILES, SUMMARY_FILE, write_report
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

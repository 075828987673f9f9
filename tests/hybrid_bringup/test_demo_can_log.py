"""The demo's can.log parser: candump -L lines as python-can writes them, classified by COB-ID;
malformed lines are refused naming the line number."""

import can
import pytest

from hybrid_bringup.demo.can_log import (
    CanLog,
    FrameKind,
    classify,
    parse_line,
    parse_lines,
    read_can_log,
)
from hybrid_bringup.errors import BringupError, CanLogError


def _write_with_python_can(path, messages):
    writer = can.CanutilsLogWriter(str(path), channel="vcan0")
    for msg in messages:
        writer.on_message_received(msg)
    writer.stop()


def test_lines_written_by_python_cans_writer_read_back_with_kind_node_and_direction(tmp_path):
    msgs = [
        can.Message(timestamp=100.0, arbitration_id=0x080, data=b"", is_extended_id=False),
        can.Message(
            timestamp=100.001,
            arbitration_id=0x203,
            data=bytes.fromhex("18fcffffd4feff0a"),
            is_extended_id=False,
            is_rx=False,
        ),
        can.Message(
            timestamp=100.002,
            arbitration_id=0x183,
            data=bytes.fromhex("374000c0e8030000"),
            is_extended_id=False,
        ),
        can.Message(timestamp=100.003, arbitration_id=0x77F, data=b"\x05", is_extended_id=False),
        can.Message(timestamp=100.004, arbitration_id=0x705, data=b"\x05", is_extended_id=False),
        can.Message(
            timestamp=100.005,
            arbitration_id=0x701,
            is_remote_frame=True,
            dlc=1,
            is_extended_id=False,
        ),
        can.Message(
            timestamp=100.006, arbitration_id=0x1ABCDEF0, data=b"\x01", is_extended_id=True
        ),
        can.Message(timestamp=100.007, is_error_frame=True),
    ]
    path = tmp_path / "can.log"
    _write_with_python_can(path, msgs)
    log = read_can_log(path)
    assert len(log) == len(msgs)
    kinds = [(f.kind, f.node) for f in log]
    assert kinds == [
        (FrameKind.SYNC, None),
        (FrameKind.RPDO1, 3),
        (FrameKind.TPDO1, 3),
        (FrameKind.MASTER_HEARTBEAT, 127),
        (FrameKind.HEARTBEAT, 5),
        (FrameKind.HEARTBEAT, 1),
        (FrameKind.OTHER, None),
        (FrameKind.ERROR, None),
    ]
    rpdo = log.frames[1]
    assert rpdo.data == bytes.fromhex("18fcffffd4feff0a") and rpdo.direction == "T"
    assert rpdo.timestamp == pytest.approx(100.001) and rpdo.line_number == 2
    assert log.frames[2].direction == "R" and log.frames[5].remote and log.frames[6].extended
    assert log.sent_by_master == 3  # SYNC, RPDO1, master heartbeat
    assert log.counts_by_kind(sent_by_master=True) == {
        "master_heartbeat": 1,
        "rpdo1": 1,
        "sync": 1,
    }
    assert log.counts_by_kind(sent_by_master=False)["heartbeat"] == 2
    assert [f.line_number for f in log.of_kind(FrameKind.HEARTBEAT, node=5)] == [5]
    assert len(log.between(100.001, 100.002)) == 2
    assert log.start == pytest.approx(100.0) and log.end == pytest.approx(100.007)


@pytest.mark.parametrize(
    "cob_id, kind, node, master",
    [
        (0x000, FrameKind.NMT, None, True),
        (0x080, FrameKind.SYNC, None, True),
        (0x081, FrameKind.EMCY, 1, False),
        (0x187, FrameKind.TPDO1, 7, False),
        (0x282, FrameKind.TPDO2, 2, False),
        (0x383, FrameKind.TPDO3, 3, False),
        (0x484, FrameKind.TPDO4, 4, False),
        (0x201, FrameKind.RPDO1, 1, True),
        (0x302, FrameKind.RPDO2, 2, True),
        (0x407, FrameKind.RPDO3, 7, True),
        (0x505, FrameKind.RPDO4, 5, True),
        (0x586, FrameKind.SDO_RESPONSE, 6, False),
        (0x606, FrameKind.SDO_REQUEST, 6, True),
        (0x707, FrameKind.HEARTBEAT, 7, False),
        (0x77F, FrameKind.MASTER_HEARTBEAT, 127, True),
        (0x100, FrameKind.OTHER, None, False),
        (0x180, FrameKind.OTHER, None, False),
    ],
)
def test_every_cob_id_of_the_connection_set_is_classified(cob_id, kind, node, master):
    assert classify(cob_id) == (kind, node)
    assert kind.sent_by_master is master
    if kind not in (FrameKind.OTHER, FrameKind.ERROR):
        assert kind.from_drive is not master


def test_the_master_heartbeat_follows_the_master_node_id():
    assert classify(0x77F, master_node_id=100) == (FrameKind.HEARTBEAT, 127)
    assert classify(0x764, master_node_id=100) == (FrameKind.MASTER_HEARTBEAT, 100)
    frame = parse_line("(1.0) can0 764#05", 1, master_node_id=100)
    assert frame is not None and frame.sent_by_master


def test_candump_lines_without_direction_and_can_fd_are_read():
    frames = list(parse_lines(["(1.5) can0 181#0102", "", "(2.0) can0 201##1AABB  "]))
    assert [f.direction for f in frames] == [None, None]
    assert frames[0].data == b"\x01\x02" and frames[1].data == b"\xaa\xbb"
    assert [f.line_number for f in frames] == [1, 3]


@pytest.mark.parametrize(
    "line, reason",
    [
        ("1797199122.2 vcan0 601#2F", "not a candump -L frame"),
        ("(1797199122.2) vcan0", "not a candump -L frame"),
        ("(abc) vcan0 601#2F", "not a candump -L frame"),
        ("(1.0) vcan0 601#2F6", "not an even number of hex digits"),
        ("(1.0) vcan0 601#ZZ", "not an even number of hex digits"),
        ("(1.0) vcan0 6011#00", "has 4 hex digits, not 3 or 8"),
        ("(1.0) vcan0 801#00", "11-bit identifier 801 is above 7FF"),
        ("(1.0) vcan0 601#RX", "remote frame length"),
        ("(1.0) vcan0 601#00 X", "not a candump -L frame"),
    ],
)
def test_a_malformed_line_is_refused_naming_its_number_and_what_is_wrong(tmp_path, line, reason):
    path = tmp_path / "can.log"
    path.write_text(f"(1.0) vcan0 080#\n\n(1.1) vcan0 181#00 R\n{line}\n(1.2) vcan0 080#\n")
    with pytest.raises(CanLogError) as info:
        read_can_log(path)
    err = info.value
    assert isinstance(err, BringupError)
    assert err.line_number == 4 and err.path == path and reason in err.reason
    text = str(err)
    assert f"{path} line 4: " in text and reason in text and line.strip()[:20] in text


def test_a_missing_file_a_directory_and_a_binary_file_are_named(tmp_path):
    with pytest.raises(CanLogError, match="no such file"):
        read_can_log(tmp_path / "nope.log")
    with pytest.raises(CanLogError, match="is a directory"):
        read_can_log(tmp_path)
    binary = tmp_path / "bin.log"
    binary.write_bytes(b"(1.0) vcan0 080#\n\xff\xfe\x00")
    with pytest.raises(CanLogError, match="not a text file"):
        read_can_log(binary)


def test_an_empty_log_has_no_frames(tmp_path):
    path = tmp_path / "can.log"
    path.write_text("\n\n")
    log = read_can_log(path)
    assert len(log) == 0 and log.sent_by_master == 0 and log.counts_by_kind() == {}
    assert isinstance(log, CanLog)

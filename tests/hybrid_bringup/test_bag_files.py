"""The bag modules without DDS: real serialized messages written to a rosbag2 bag (MCAP,
version 9) and read back byte for byte, by this package's reader, by rosbags' readers and by
the ``mcap`` library's reader; the message definitions from the installed interfaces; info.
"""

import re
import sys
from pathlib import Path

import pytest

_SRC = str(Path(__file__).resolve().parents[2] / "src" / "hybrid_bringup")
if _SRC not in sys.path:
    sys.path.insert(0, _SRC)

from builtin_interfaces.msg import Duration, Time  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from rosbags.highlevel import AnyReader  # noqa: E402
from rosbags.rosbag2 import Reader  # noqa: E402
from ruamel.yaml import YAML  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402

from hybrid_bringup.bags import (  # noqa: E402
    BagReader,
    BagWriter,
    InterfaceTypes,
    TopicQos,
    bag_info,
    format_info,
)
from hybrid_bringup.errors import (  # noqa: E402
    BagError,
    BagExistsError,
    BagReadError,
    InterfaceNotFoundError,
)
from hybrid_interfaces.msg import MotionStatus  # noqa: E402

T0 = 1_767_000_000_000_000_000  # ns, a recording in 2025
LATCHED = TopicQos(reliability="reliable", durability="transient_local", depth=1)
TOPICS = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/epos2_driver/joint_trajectory": "trajectory_msgs/msg/JointTrajectory",
    "/epos2_driver/motion_status": "hybrid_interfaces/msg/MotionStatus",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
}


_TYPES = InterfaceTypes()


def _wire(msg, msgtype):
    """The bytes a DDS subscriber receives for ``msg``: serialize_message's CDR without the
    slack this rclpy build leaves after the message (up to 8 uninitialised bytes, which a
    typed publisher does not send; rosbags' deserializer refuses more than 3 extra bytes).
    """
    data = serialize_message(msg)
    _TYPES.ensure(msgtype)
    msgdef = _TYPES.typestore.get_msgdef(msgtype)
    _, pos = msgdef.deserialize_cdr_le(data[4:], 0, msgdef.cls, _TYPES.typestore)
    return data[: 4 + pos]


def _joint_state(i):
    msg = JointState()
    msg.header.stamp = Time(sec=1000 + i, nanosec=500)
    msg.name = ["leg_a", "leg_b", "leg_c", "wrist_1", "wrist_2", "wrist_3", "tool_roll"]
    msg.position = [0.3 + 1e-4 * i, 0.314, 0.3, 0.0, -0.5, 0.0, 0.01 * i]
    return msg


def _trajectory():
    msg = JointTrajectory()
    msg.header.stamp = Time(sec=1767000001, nanosec=250_000_000)
    msg.joint_names = ["leg_a", "leg_b"]
    for k in range(3):
        pt = JointTrajectoryPoint(positions=[0.3 + 0.01 * k, 0.31], velocities=[0.0, 0.0])
        pt.time_from_start = Duration(sec=0, nanosec=20_000_000 * k)
        msg.points.append(pt)
    return msg


def _status():
    return MotionStatus(state=MotionStatus.FINISHED, reason="done", trajectory_seq=3)


def _diagnostics():
    arr = DiagnosticArray()
    arr.status = [
        DiagnosticStatus(
            level=DiagnosticStatus.OK,
            name="/epos2_driver: drive 1",
            values=[KeyValue(key="statusword", value="0x0437")],
        )
    ]
    return arr


@pytest.fixture
def recorded(tmp_path):
    """A bag of 10 joint states (every 20 ms), a trajectory, a latched status, diagnostics."""
    path = tmp_path / "bag"
    sent = []  # (topic, stamp_ns, bytes)
    for i in range(10):
        sent.append(
            ("/joint_states", T0 + i * 20_000_000, _wire(_joint_state(i), TOPICS["/joint_states"]))
        )
    sent.append(
        (
            "/epos2_driver/motion_status",
            T0 + 5_000_000,
            _wire(_status(), TOPICS["/epos2_driver/motion_status"]),
        )
    )
    sent.append(
        (
            "/epos2_driver/joint_trajectory",
            T0 + 30_000_000,
            _wire(_trajectory(), TOPICS["/epos2_driver/joint_trajectory"]),
        )
    )
    sent.append(("/diagnostics", T0 + 100_000_000, _wire(_diagnostics(), TOPICS["/diagnostics"])))
    sent.append(("/diagnostics", T0 + 180_000_000, _wire(_diagnostics(), TOPICS["/diagnostics"])))
    with BagWriter(path) as bag:
        for topic, msgtype in TOPICS.items():
            qos = [LATCHED] if topic.endswith("motion_status") else [TopicQos()]
            bag.add_topic(topic, msgtype, qos)
        for topic, stamp, data in sent:
            bag.write(topic, data, stamp)
    sent.sort(key=lambda m: m[1])
    return path, sent


def test_bytes_times_and_counts_read_back_unchanged(recorded):
    path, sent = recorded
    with BagReader(path) as bag:
        got = [(m.topic, m.stamp_ns, m.data) for m in bag.messages()]
        assert got == sent  # byte for byte, in time order
        assert bag.message_count == 14
        assert bag.start_ns == T0 and bag.end_ns == T0 + 180_000_000
        topics = bag.topics()
        assert {t: topics[t].msgtype for t in topics} == TOPICS
        assert topics["/joint_states"].count == 10 and topics["/diagnostics"].count == 2
        assert topics["/epos2_driver/motion_status"].qos == [LATCHED]
        only = [m.topic for m in bag.messages(topics=["/diagnostics"])]
        assert only == ["/diagnostics"] * 2
    # and the bytes are the messages: they deserialize to what was sent
    traj = next(d for t, _, d in sent if t.endswith("joint_trajectory"))
    back = deserialize_message(traj, JointTrajectory)
    assert back.header.stamp.nanosec == 250_000_000 and back.points[2].positions[0] == 0.32


def test_metadata_is_version_9_with_mcap_storage_and_the_offered_qos(recorded):
    path, _ = recorded
    meta = YAML(typ="safe").load((path / "metadata.yaml").read_text())
    info = meta["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["message_count"] == 14
    assert len(info["relative_file_paths"]) == 1
    assert info["relative_file_paths"][0].endswith(".mcap")
    by_topic = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    status = by_topic["/epos2_driver/motion_status"]["topic_metadata"]
    assert status["serialization_format"] == "cdr"
    assert status["offered_qos_profiles"][0]["durability"] == "transient_local"
    assert status["offered_qos_profiles"][0]["reliability"] == "reliable"
    assert status["type_description_hash"].startswith("RIHS01_")


def test_rosbags_readers_open_and_decode_it(recorded):
    path, sent = recorded
    with Reader(path) as reader:
        assert reader.message_count == 14
        assert {c.topic: c.msgtype for c in reader.connections} == TOPICS
    with AnyReader([path]) as reader:  # decodes with the definitions stored in the bag
        decoded = {}
        for connection, _, raw in reader.messages():
            decoded.setdefault(connection.topic, reader.deserialize(raw, connection.msgtype))
    assert decoded["/epos2_driver/motion_status"].reason == "done"
    assert decoded["/epos2_driver/motion_status"].state == MotionStatus.FINISHED
    assert list(decoded["/joint_states"].name)[6] == "tool_roll"
    assert decoded["/diagnostics"].status[0].values[0].value == "0x0437"


def test_the_mcap_library_sees_ros2msg_schemas_and_cdr_channels(recorded):
    path, sent = recorded
    (mcap_file,) = path.glob("*.mcap")
    with open(mcap_file, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        assert set(schemas) == set(TOPICS.values())
        for schema in schemas.values():
            assert schema.encoding == "ros2msg"
        motion = schemas["hybrid_interfaces/msg/MotionStatus"].data.decode()
        assert "uint8 FINISHED=2" in motion and "MSG: std_msgs/Header" in motion
        assert "float64[] resampling_error" in motion
        channels = {c.topic: c for c in summary.channels.values()}
        assert set(channels) == set(TOPICS)
        assert all(c.message_encoding == "cdr" for c in channels.values())
        assert summary.statistics.message_count == 14
        got = [(ch.topic, m.log_time, bytes(m.data)) for _, ch, m in reader.iter_messages()]
    assert sorted(got, key=lambda m: m[1]) == sent


def test_info_names_storage_times_and_each_topic(recorded):
    path, _ = recorded
    info = bag_info(path)
    assert info.storage == "mcap" and info.version == 9 and info.message_count == 14
    assert info.duration_s == pytest.approx(0.18, abs=1e-9)
    assert info.start_ns == T0 and info.end_ns == T0 + 180_000_000
    counts = {t.name: (t.msgtype, t.count, t.serialization_format) for t in info.topics}
    assert counts["/joint_states"] == ("sensor_msgs/msg/JointState", 10, "cdr")
    text = re.sub(r" +", " ", format_info(info))
    assert "Storage id: mcap" in text and "Duration: 0.180000000s" in text
    assert "Messages: 14" in text
    assert (
        "Topic: /epos2_driver/motion_status | Type: hybrid_interfaces/msg/MotionStatus | "
        "Count: 1 | Serialization Format: cdr | QoS: reliable, transient_local"
    ) in text


def test_definitions_and_hashes_are_the_installed_ones():
    types = InterfaceTypes()
    for msgtype in (*TOPICS.values(), "hybrid_interfaces/action/MoveLinear_FeedbackMessage"):
        assert types.type_hash(msgtype).startswith("RIHS01_")
        # rosbags' hash of the definitions read = the hash rosidl generated at build time:
        # every field of every nested type was read as installed
        installed = types.installed_hash(msgtype)
        assert installed is not None and installed == types.typestore.hash_rihs01(msgtype)
    assert types.installed_hash("sensor_msgs/msg/JointState") is not None
    assert "hybrid_interfaces/action/MoveLinear_Feedback" in types.typestore.fielddefs
    assert "hybrid_interfaces/srv/PlanLinear_Request" not in types.typestore.fielddefs
    types.ensure("hybrid_interfaces/srv/PlanLinear_Response")
    assert "trajectory_msgs/msg/JointTrajectory" in types.typestore.fielddefs


@pytest.mark.parametrize(
    "msgtype, words",
    [
        ("no_such_pkg/msg/Thing", "not installed"),
        ("sensor_msgs/msg/NoSuchType", "no definition"),
        ("sensor_msgs/JointState", "not a ROS 2 type name"),
        ("hybrid_interfaces/srv/PlanLinear", "ends in one of _Request, _Response"),
    ],
)
def test_an_unknown_type_is_named(msgtype, words):
    with pytest.raises(InterfaceNotFoundError, match=words) as err:
        InterfaceTypes().ensure(msgtype)
    assert msgtype.split("/")[0] in str(err.value)


def test_an_existing_folder_is_never_overwritten_and_bad_use_is_refused(tmp_path):
    (tmp_path / "old").mkdir()
    with pytest.raises(BagExistsError, match="exists already"):
        BagWriter(tmp_path / "old")
    with BagWriter(tmp_path / "new") as bag:
        bag.add_topic("/joint_states", "sensor_msgs/msg/JointState")
        bag.add_topic("/joint_states", "sensor_msgs/msg/JointState")  # again: fine
        with pytest.raises(BagError, match="recorded as sensor_msgs/msg/JointState already"):
            bag.add_topic("/joint_states", "std_msgs/msg/String")
        with pytest.raises(BagError, match="was not added"):
            bag.write("/other", b"\x00\x01\x00\x00", T0)
        with pytest.raises(BagError, match="absolute"):
            bag.add_topic("relative", "std_msgs/msg/String")
    with pytest.raises(BagError, match="closed"):
        bag.write("/joint_states", serialize_message(_joint_state(0)), T0)
    assert bag_info(tmp_path / "new").message_count == 0


def test_not_a_bag_is_a_clear_error(tmp_path):
    with pytest.raises(BagReadError, match="no such bag folder"):
        BagReader(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagReadError, match="no metadata.yaml"):
        BagReader(tmp_path / "empty")
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "metadata.yaml").write_text("rosbag2_bagfile_information: {version: 9}\n")
    with pytest.raises(BagReadError, match="cannot be opened"):
        BagReader(bad)
    (tmp_path / "file.mcap").write_bytes(b"junk")
    with pytest.raises(BagReadError, match="not a folder"):
        BagReader(tmp_path / "file.mcap")

"""The replay's timing without DDS: rate factor, topic selection, start offset, /clock ticks,
bad options, and the --restamp rewrite of header.stamp; the recorder's QoS choice; what is
left out of a replay into a running stack (command topics, topics published live)."""

import sys
from pathlib import Path

import pytest

_SRC = str(Path(__file__).resolve().parents[2] / "src" / "hybrid_bringup")
if _SRC not in sys.path:
    sys.path.insert(0, _SRC)

from builtin_interfaces.msg import Time  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402

from hybrid_bringup.bags import ReplayOptions, TopicQos, plan_replay, zero_header_stamp  # noqa: E402
from hybrid_bringup.bags.recording import (  # noqa: E402
    normalize_topic,
    selected,
    subscription_qos,
)
from hybrid_bringup.bags.replay import (  # noqa: E402
    COMMAND_TYPES,
    ClockTick,
    ScheduledMessage,
    clock_ticks,
    select_topics,
)
from hybrid_bringup.errors import BagError, ReplayOptionError  # noqa: E402

T0 = 5_000_000_000_000
#: /a every 100 ms for 1 s, /b at 0.25 s and 0.75 s (bag time, ns)
STAMPS = sorted(
    [(T0 + k * 100_000_000, "/a") for k in range(11)]
    + [(T0 + 250_000_000, "/b"), (T0 + 750_000_000, "/b")]
)


@pytest.mark.parametrize("rate", [1.0, 2.0, 0.5])
def test_each_message_is_due_at_its_bag_time_over_the_rate(rate):
    plan = plan_replay(STAMPS, T0, ReplayOptions(rate=rate))
    assert len(plan.messages) == len(STAMPS)
    for m, (stamp, topic) in zip(plan.messages, STAMPS):
        assert m.topic == topic and m.stamp_ns == stamp
        assert m.due == pytest.approx((stamp - T0) * 1e-9 / rate, abs=1e-12)
    assert plan.duration == pytest.approx(1.0 / rate)
    assert plan.clock == []


def test_topic_selection_and_start_offset():
    plan = plan_replay(STAMPS, T0, ReplayOptions(topics=("/b",)))
    assert [(m.topic, round(m.due, 9)) for m in plan.messages] == [("/b", 0.25), ("/b", 0.75)]
    # 0.3 s in: the first message due at once is the one at 0.3 s, times count from there
    plan = plan_replay(STAMPS, T0, ReplayOptions(start_offset=0.3, rate=2.0))
    assert plan.start_ns == T0 + 300_000_000
    assert plan.messages[0].stamp_ns == T0 + 300_000_000 and plan.messages[0].due == 0.0
    assert plan.messages[-1].due == pytest.approx(0.35)
    assert all(m.stamp_ns >= plan.start_ns for m in plan.messages)


@pytest.mark.parametrize("rate", [1.0, 2.0, 0.5])
def test_clock_ticks_carry_the_bag_time_monotonic_up_to_the_last_message(rate):
    plan = plan_replay(STAMPS, T0, ReplayOptions(rate=rate, clock_hz=100.0))
    ticks = plan.clock
    assert ticks[0] == ClockTick(due=0.0, stamp_ns=T0)
    stamps = [t.stamp_ns for t in ticks]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))  # strictly increasing
    dues = [t.due for t in ticks]
    assert all(b - a == pytest.approx(0.01) for a, b in zip(dues, dues[1:]))  # 100 Hz wall
    # bag time advances rate times as fast as wall time
    for t in ticks:
        assert t.stamp_ns - T0 == pytest.approx(t.due * rate * 1e9, abs=1)
    assert stamps[-1] >= STAMPS[-1][0] and stamps[-2] < STAMPS[-1][0]
    # merged: a tick goes before a message due at the same time, both in time order
    events = list(plan.events())
    assert len(events) == len(ticks) + len(STAMPS)
    assert [e.due for e in events] == sorted(e.due for e in events)
    first_msg = next(i for i, e in enumerate(events) if isinstance(e, ScheduledMessage))
    assert isinstance(events[first_msg - 1], ClockTick) and events[first_msg - 1].due == 0.0
    # each message arrives with the clock at (or past, by < 1 tick) its own time
    clock = None
    for e in events:
        if isinstance(e, ClockTick):
            clock = e.stamp_ns
        else:
            assert clock is not None and 0 <= e.stamp_ns - clock < rate / 100.0 * 1e9


def test_clock_ticks_of_a_short_span():
    assert [t.stamp_ns for t in clock_ticks(0, 0, 10.0, 1.0)] == [0]
    assert [t.stamp_ns for t in clock_ticks(0, 250_000_000, 10.0, 1.0)] == [
        0,
        100_000_000,
        200_000_000,
        300_000_000,
    ]


@pytest.mark.parametrize(
    "options, words",
    [
        (ReplayOptions(rate=0.0), "--rate 0.0: must be a positive"),
        (ReplayOptions(rate=float("nan")), "--rate nan"),
        (ReplayOptions(start_offset=-1.0), "--start-offset -1.0"),
        (ReplayOptions(clock_hz=0.0), "--clock 0.0"),
        (ReplayOptions(topics=("/a", "/nope")), r"/nope not in the bag \(it has /a, /b\)"),
    ],
)
def test_bad_options_are_named(options, words):
    with pytest.raises(ReplayOptionError, match=words):
        plan_replay(STAMPS, T0, options)


def test_out_of_order_stamps_are_refused():
    with pytest.raises(ReplayOptionError, match="out of time order at message 1"):
        plan_replay([(T0 + 10, "/a"), (T0, "/a")], T0, ReplayOptions())


def test_restamp_zeroes_the_header_stamp_and_nothing_else():
    msg = JointTrajectory()
    msg.header.stamp = Time(sec=1767000123, nanosec=456_000_000)
    msg.header.frame_id = "base_link"
    msg.joint_names = ["leg_a"]
    msg.points = [JointTrajectoryPoint(positions=[0.3], velocities=[0.1])]
    data = serialize_message(msg)
    out = zero_header_stamp(data)
    assert len(out) == len(data) and out[:4] == data[:4] and out[12:] == data[12:]
    back = deserialize_message(out, JointTrajectory)
    assert (back.header.stamp.sec, back.header.stamp.nanosec) == (0, 0)
    assert back.header.frame_id == "base_link" and list(back.points[0].velocities) == [0.1]
    with pytest.raises(ReplayOptionError, match="cannot hold a header stamp"):
        zero_header_stamp(b"\x00\x01\x00\x00")
    with pytest.raises(ReplayOptionError, match="not a CDR message"):
        zero_header_stamp(b"\x07" * 16)


def test_the_recorder_matches_its_publishers_qos():
    latched = TopicQos(reliability="reliable", durability="transient_local", depth=1)
    volatile = TopicQos(reliability="reliable", durability="volatile", depth=10)
    lossy = TopicQos(reliability="best_effort", durability="volatile", depth=5)
    q = subscription_qos([latched])
    assert (q.reliability, q.durability) == ("reliable", "transient_local") and q.depth >= 1
    q = subscription_qos([latched, volatile])  # one volatile publisher: volatile
    assert (q.reliability, q.durability) == ("reliable", "volatile")
    q = subscription_qos([volatile, lossy])  # a best-effort publisher: best effort
    assert q.reliability == "best_effort"
    deep = TopicQos(depth=1000)
    assert subscription_qos([deep]).depth == 1000
    assert normalize_topic("joint_states") == "/joint_states"
    with pytest.raises(BagError, match="not a valid ROS name"):
        normalize_topic("/bad topic")
    assert selected("/x", ["/x"], False) and not selected("/y", ["/x"], False)
    assert selected("/y", [], True)
    assert not selected("/a/_action/feedback", [], True)  # hidden, as in ros2 bag --all
    with pytest.raises(BagError, match="durability 'sticky'"):
        TopicQos(durability="sticky")


# --- what is safe to replay into a running stack --------------------------------------------

BAG_TOPICS = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/epos2_driver/joint_trajectory": "trajectory_msgs/msg/JointTrajectory",
    "/epos2_driver/motion_status": "hybrid_interfaces/msg/MotionStatus",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
}


def test_by_default_command_topics_and_live_topics_are_left_out_in_one_line():
    live = {
        "/joint_states": {"/epos2_driver"},
        "/epos2_driver/motion_status": {"/epos2_driver"},
        "/rosout": {"/epos2_driver"},
    }
    chosen = select_topics(BAG_TOPICS, None, live)
    assert chosen.replayed == ("/diagnostics",)
    assert chosen.commands == ("/epos2_driver/joint_trajectory",)
    assert chosen.live == {
        "/epos2_driver/motion_status": ("/epos2_driver",),
        "/joint_states": ("/epos2_driver",),
    }
    line = chosen.skipped_line()
    assert "\n" not in line and len(line) < 240
    assert line == (
        "not replaying /epos2_driver/joint_trajectory (command topic: old motions); "
        "/epos2_driver/motion_status, /joint_states (published live by /epos2_driver): "
        "name a topic in --topics to replay it anyway"
    )


def test_into_an_empty_graph_everything_but_the_commands_is_replayed():
    chosen = select_topics(BAG_TOPICS, None, {})
    assert chosen.replayed == (
        "/diagnostics",
        "/epos2_driver/motion_status",
        "/joint_states",
    )
    assert chosen.commands == ("/epos2_driver/joint_trajectory",) and not chosen.live


def test_topics_named_are_replayed_whatever_they_are():
    live = {"/joint_states": {"/epos2_driver"}}
    named = ["/joint_states", "/epos2_driver/joint_trajectory"]
    chosen = select_topics(BAG_TOPICS, named, live)
    assert chosen.replayed == ("/epos2_driver/joint_trajectory", "/joint_states")
    assert chosen.skipped_line() == ""


def test_a_bag_without_commands_or_live_topics_says_nothing():
    chosen = select_topics({"/joint_states": "sensor_msgs/msg/JointState"}, None, {"/x": {"/a"}})
    assert chosen.replayed == ("/joint_states",) and chosen.skipped_line() == ""
    assert "trajectory_msgs/msg/JointTrajectory" in COMMAND_TYPES

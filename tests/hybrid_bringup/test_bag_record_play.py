"""bag_record and bag_play through DDS, as installed executables (localhost, this process's
ROS_DOMAIN_ID): a latched message published before the recorder started is recorded, every
message's bytes are stored as sent, SIGINT closes a readable bag; replay at rate 1 and 2
keeps the recorded spacing (tolerance below), delivers the same bytes, and --clock drives
/clock from the bag's time; bad arguments get exit code 2 and one line. Into a graph with a
live publisher, bag_play leaves out that topic and every command topic (one line) unless
they are named in --topics, and refuses --clock beside another /clock.
"""

import signal
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from ros_helpers import NodeProcess  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402

from hybrid_bringup.bags import BagReader, BagWriter, TopicQos  # noqa: E402
from hybrid_interfaces.msg import MotionStatus  # noqa: E402

JS, STATUS = "/bagtest/joint_states", "/bagtest/motion_status"
LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
N, PERIOD = 25, 0.04  # joint states sent, s between them
#: Replay timing tolerance: every interval between two received messages within 25 ms of
#: the recorded interval / rate, the whole span within 40 ms (loaded 2-core machine).
INTERVAL_TOL, SPAN_TOL = 0.025, 0.040


class Client:
    def __init__(self):
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node("bag_test_client", context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)

    def spin(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.005)

    def spin_until(self, predicate, timeout, what, proc=None):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.005)
            if predicate():
                return
        pytest.fail(f"timed out waiting for {what}" + (f":\n{proc.output()}" if proc else ""))

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)


@pytest.fixture(scope="module")
def client():
    c = Client()
    yield c
    c.close()


@pytest.fixture(scope="module")
def recorded(client, tmp_path_factory):
    """Record a latched status (sent before the recorder ran) and N joint states."""
    tmp = tmp_path_factory.mktemp("bag")
    node = client.node
    status_pub = node.create_publisher(MotionStatus, STATUS, LATCHED)
    status = serialize_message(MotionStatus(state=MotionStatus.FINISHED, reason="latched"))
    status_pub.publish(status)  # published as bytes: received exactly as these
    js_pub = node.create_publisher(JointState, JS, 10)
    bag = tmp / "rec"
    rec = NodeProcess("hybrid_bringup", "bag_record", ["-o", str(bag), JS, STATUS], log_dir=tmp)
    try:
        client.spin_until(
            lambda: rec.output().count("subscribed to") == 2, 20.0, "subscriptions", rec
        )
        client.spin_until(lambda: js_pub.get_subscription_count() > 0, 10.0, "match", rec)
        client.spin(0.3)
        sent = []
        for i in range(N):
            msg = JointState(name=["leg_a", "tool_roll"], position=[0.3 + 1e-3 * i, 0.01 * i])
            msg.header.stamp.sec = 100 + i
            data = serialize_message(msg)
            js_pub.publish(data)
            sent.append(data)
            client.spin(PERIOD)
        client.spin(0.5)
        rec.proc.send_signal(signal.SIGINT)
        code = rec.wait(15.0)
    finally:
        rec.stop()
    out = rec.log_path.read_text()
    node.destroy_publisher(js_pub)
    node.destroy_publisher(status_pub)
    return bag, code, out, status, sent


def test_the_recorder_says_what_it_records_and_closes_on_sigint(recorded):
    bag, code, out, _, _ = recorded
    assert code == 0, out
    assert f"recording to {bag}" in out
    assert (
        f"subscribed to {STATUS} [hybrid_interfaces/msg/MotionStatus] (reliable, "
        "transient_local)" in out
    )
    assert f"subscribed to {JS} [sensor_msgs/msg/JointState] (reliable, volatile)" in out
    assert f"closed {bag}: {N + 1} messages on 2 topics" in out
    assert (bag / "metadata.yaml").is_file()


def test_the_bag_holds_the_bytes_sent_including_the_latched_one(recorded):
    bag, _, _, status, sent = recorded
    with BagReader(bag) as reader:
        assert reader.version == 9 and reader.storage == "mcap"
        got = {JS: [], STATUS: []}
        for m in reader.messages():
            got[m.topic].append(m)
        topics = reader.topics()
    assert [m.data for m in got[STATUS]] == [status]
    assert [m.data for m in got[JS]] == sent
    assert topics[STATUS].qos[0].durability == "transient_local"
    # receive times follow the sending period
    stamps = [m.stamp_ns * 1e-9 for m in got[JS]]
    gaps = [b - a for a, b in zip(stamps, stamps[1:])]
    assert all(0.0 < g < PERIOD + 0.05 for g in gaps), gaps


@pytest.mark.parametrize("rate", [1.0, 2.0])
def test_play_keeps_the_recorded_timing_and_bytes(recorded, client, tmp_path, rate):
    bag, _, _, status, sent = recorded
    with BagReader(bag) as reader:
        recorded_times = [m.stamp_ns * 1e-9 for m in reader.messages(topics=[JS])]
    arrivals, statuses = [], []
    sub = client.node.create_subscription(
        JointState, JS, lambda d: arrivals.append((time.monotonic(), d)), 100, raw=True
    )
    ssub = client.node.create_subscription(
        MotionStatus, STATUS, statuses.append, LATCHED, raw=True
    )
    args = [str(bag), "--rate", str(rate), "--wait-for-subscribers", "10"]
    play = NodeProcess("hybrid_bringup", "bag_play", args, log_dir=tmp_path)
    try:
        client.spin_until(lambda: not play.alive(), 30.0, "bag_play to end", play)
        client.spin(0.3)
        assert play.wait(1.0) == 0, play.output()
    finally:
        play.stop()
        client.node.destroy_subscription(sub)
        client.node.destroy_subscription(ssub)
    assert f"done: {N + 1} messages published" in play.log_path.read_text()
    assert [d for _, d in arrivals] == sent and statuses == [status]
    t = [a for a, _ in arrivals]
    want = [(b - a) / rate for a, b in zip(recorded_times, recorded_times[1:])]
    got = [b - a for a, b in zip(t, t[1:])]
    errors = [abs(g - w) for g, w in zip(got, want)]
    print(f"rate {rate}: largest interval error {max(errors) * 1e3:.1f} ms")
    assert max(errors) < INTERVAL_TOL, (errors, got, want)
    span = (recorded_times[-1] - recorded_times[0]) / rate
    assert abs((t[-1] - t[0]) - span) < SPAN_TOL


def test_clock_drives_clock_from_the_bags_time(recorded, client, tmp_path):
    bag, _, _, _, _ = recorded
    with BagReader(bag) as reader:
        start, end = reader.start_ns, reader.end_ns
    ticks = []
    sub = client.node.create_subscription(
        Clock, "/clock", lambda m: ticks.append((time.monotonic(), m.clock)), 100
    )
    args = [
        str(bag),
        "--clock",
        "50",
        "--rate",
        "2",
        "--topics",
        JS,
        "--wait-for-subscribers",
        "10",
    ]
    play = NodeProcess("hybrid_bringup", "bag_play", args, log_dir=tmp_path)
    try:
        client.spin_until(lambda: not play.alive(), 30.0, "bag_play to end", play)
        client.spin(0.3)
        assert play.wait(1.0) == 0, play.output()
    finally:
        play.stop()
        client.node.destroy_subscription(sub)
    stamps = [c.sec * 1_000_000_000 + c.nanosec for _, c in ticks]
    assert stamps and all(b > a for a, b in zip(stamps, stamps[1:]))
    # the bag's first message's time, then up to (just past) its last
    first_js = start  # the latched status is the bag's first message, /joint_states later
    assert stamps[0] >= first_js and stamps[-1] >= end - 1
    # 50 Hz of wall time, bag time at twice the wall time
    wall = ticks[-1][0] - ticks[0][0]
    assert len(ticks) == pytest.approx(wall * 50 + 1, rel=0.15)
    assert (stamps[-1] - stamps[0]) * 1e-9 == pytest.approx(2 * wall, rel=0.1, abs=0.05)


def test_bad_arguments_exit_2_with_one_line(recorded, tmp_path):
    bag, _, _, _, _ = recorded
    cases = [
        ("bag_record", ["-o", str(bag), JS], "exists already"),
        ("bag_play", [str(tmp_path / "nope")], "no such bag folder"),
        ("bag_play", [str(bag), "--rate", "0"], "--rate 0.0: must be a positive number"),
        ("bag_play", [str(bag), "--topics", "/nope"], "/nope not in the bag"),
        ("bag_play", [str(bag), "--start-offset", "100"], "--start-offset 100: nothing to replay"),
        ("bag_info", [str(tmp_path)], "no metadata.yaml"),
    ]
    for exe, args, words in cases:
        proc = NodeProcess("hybrid_bringup", exe, args, log_dir=tmp_path)
        try:
            assert proc.wait(20.0) == 2, proc.output()
        finally:
            proc.stop()
        out = proc.log_path.read_text()
        assert words in out and "Traceback" not in out, out


def test_with_use_sim_time_the_recorder_records_before_any_clock(client, tmp_path):
    # bag_play --clock starts its /clock only once its topics have subscribers: a recorder on
    # sim time must find and subscribe to them while no /clock runs yet.
    pub = client.node.create_publisher(JointState, JS, 10)
    bag = tmp_path / "simtime"
    rec = NodeProcess(
        "hybrid_bringup",
        "bag_record",
        ["-o", str(bag), JS, "--ros-args", "-p", "use_sim_time:=true"],
        log_dir=tmp_path,
    )
    try:
        client.spin_until(lambda: "subscribed to" in rec.output(), 20.0, "subscription", rec)
        client.spin_until(lambda: pub.get_subscription_count() > 0, 10.0, "match", rec)
        client.spin(0.3)
        for i in range(5):
            pub.publish(JointState(name=["leg_a"], position=[0.3 + 1e-3 * i]))
            client.spin(PERIOD)
        client.spin(0.5)
        rec.proc.send_signal(signal.SIGINT)
        assert rec.wait(15.0) == 0, rec.output()
    finally:
        rec.stop()
        client.node.destroy_publisher(pub)
    assert f"closed {bag}: 5 messages on 1 topics" in rec.log_path.read_text()


TRAJ = "/bagtest/joint_trajectory"


@pytest.fixture(scope="module")
def stack_bag(tmp_path_factory):
    """A bag as the demo records one: joint states, a trajectory, a (latched) status."""
    path = tmp_path_factory.mktemp("stackbag") / "bag"
    t0 = time.time_ns()
    traj = JointTrajectory(joint_names=["leg_a"])
    traj.points = [JointTrajectoryPoint(positions=[0.31])]
    traj.points[0].time_from_start.sec = 1
    with BagWriter(path) as bag:
        bag.add_topic(JS, "sensor_msgs/msg/JointState")
        bag.add_topic(TRAJ, "trajectory_msgs/msg/JointTrajectory")
        bag.add_topic(
            STATUS,
            "hybrid_interfaces/msg/MotionStatus",
            [TopicQos(durability="transient_local", depth=1)],
        )
        for i in range(3):
            msg = JointState(name=["leg_a"], position=[0.3 + 1e-3 * i])
            bag.write(JS, serialize_message(msg), t0 + i * 50_000_000)
        bag.write(TRAJ, serialize_message(traj), t0 + 60_000_000)
        status = MotionStatus(state=MotionStatus.FINISHED, reason="old")
        bag.write(STATUS, serialize_message(status), t0 + 120_000_000)
    return path


def replay(client, bag, args, tmp_path, listen):
    """Run bag_play on ``bag`` while counting what arrives on the ``listen`` topics."""
    got = {topic: [] for topic in listen}
    subs = [
        client.node.create_subscription(kind, topic, got[topic].append, qos, raw=True)
        for topic, (kind, qos) in listen.items()
    ]
    play = NodeProcess("hybrid_bringup", "bag_play", [str(bag), *args], log_dir=tmp_path)
    try:
        client.spin_until(lambda: not play.alive(), 40.0, "bag_play to end", play)
        client.spin(0.3)
        code = play.wait(1.0)
    finally:
        play.stop()
        for sub in subs:
            client.node.destroy_subscription(sub)
    return code, play.log_path.read_text(), {t: len(m) for t, m in got.items()}


LISTEN = {
    JS: (JointState, 10),
    TRAJ: (JointTrajectory, 10),
    STATUS: (MotionStatus, LATCHED),
}


def test_into_a_live_graph_the_live_topic_and_the_commands_are_left_out(
    stack_bag, client, tmp_path
):
    live = client.node.create_publisher(JointState, JS, 10)  # a running driver's joint states
    try:
        args = ["--wait-for-subscribers", "10"]
        code, out, got = replay(client, stack_bag, args, tmp_path, LISTEN)
    finally:
        client.node.destroy_publisher(live)
    assert code == 0, out
    line = (
        f"bag_play: not replaying {TRAJ} (command topic: old motions); {JS} (published live "
        "by /bag_test_client): name a topic in --topics to replay it anyway"
    )
    assert line in out.splitlines(), out
    assert got == {JS: 0, TRAJ: 0, STATUS: 1}, out
    assert "done: 1 messages published" in out


def test_topics_named_are_replayed_even_beside_a_live_publisher(stack_bag, client, tmp_path):
    live = client.node.create_publisher(JointState, JS, 10)
    try:
        args = ["--topics", JS, TRAJ, "--wait-for-subscribers", "10"]
        code, out, got = replay(client, stack_bag, args, tmp_path, LISTEN)
    finally:
        client.node.destroy_publisher(live)
    assert code == 0, out
    assert "not replaying" not in out
    assert got == {JS: 3, TRAJ: 1, STATUS: 0}, out


def test_clock_is_refused_beside_another_clock(stack_bag, client, tmp_path):
    other = client.node.create_publisher(Clock, "/clock", 10)
    try:
        code, out, got = replay(client, stack_bag, ["--clock"], tmp_path, {})
    finally:
        client.node.destroy_publisher(other)
    assert code == 2, out
    assert out.strip().splitlines() == [
        "bag_play: error: --clock: /clock is published by /bag_test_client already (two "
        "clocks would fight)"
    ]

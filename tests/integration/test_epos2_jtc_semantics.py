"""joint_trajectory_controller semantics, as a client sees them through DDS.

The installed ``epos2_driver_sim`` (driver node + seven simulated drives) runs in its own
process with a candump log of the bus (``can_log``); the test is a plain rclpy client. What
went on the bus is read back from the log: every PVT record (0x201..0x207) decoded, per drive,
in the order sent, and every EMCY (0x081..0x087).

* trajectories as JTC takes them: point times off the ms grid, a single goal point, a first
  point later than 0, no velocities, ``header.stamp`` in the future and in the past;
* a new trajectory replaces the running one from the splice point, and an empty one stops the
  motion, both without a position jump, an underflow or a fault on the bus;
* every status names its trajectory (``trajectory_seq``, ``trajectory_stamp``) and the one that
  moves (``active_seq``); a rejection while moving says what still moves;
* a 60,000-point trajectory is planned while ``/joint_states`` keeps coming, one point more is
  rejected.
"""

import os
import sys
import time
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from builtin_interfaces.msg import Duration, Time  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402

from epos2_driver.protocol.hermite import end_accelerations  # noqa: E402
from epos2_driver.protocol.pvt import decode_pvt  # noqa: E402
from epos2_driver.trajectory_message import MAX_TRAJECTORY_POINTS  # noqa: E402
from hybrid_description import load_description  # noqa: E402
from hybrid_interfaces.msg import MotionStatus  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from epos2_node_client import Spinner, recover_if_faulted  # noqa: E402
from ros_helpers import NodeProcess, call  # noqa: E402

NAMES = ["leg_a", "leg_b", "leg_c", "wrist_1", "wrist_2", "wrist_3", "tool_roll"]
FINAL = (
    MotionStatus.FINISHED,
    MotionStatus.FAULT,
    MotionStatus.REJECTED,
    MotionStatus.HALTED,
    MotionStatus.REPLACED,
)
# resampling tolerance of the driver (trajectory_plan.ResampleTolerance)
TOLERANCE = np.array([1e-5] * 3 + [1e-4] * 4)


def latched(depth=1):
    return QoSProfile(
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )


class Client(Spinner):
    """The test's subscriptions and publisher; spun on demand."""

    def __init__(self, node):
        self.node = node
        self.statuses = []
        self.status_times = []
        self.joint_states = []  # (receive time.monotonic(), header stamp s, positions)
        # a deep reader queue: statuses published back to back are all kept (the writer is
        # latched with depth 1)
        node.create_subscription(
            MotionStatus, "/epos2_driver/motion_status", self._on_status, latched(depth=100)
        )
        # deep queue: no sample is lost while this process is busy (e.g. publishing 10 MB)
        node.create_subscription(JointState, "/joint_states", self._on_joint_state, 5000)
        self.traj_pub = node.create_publisher(
            JointTrajectory, "/epos2_driver/joint_trajectory", 10
        )
        self.last_seq = 0
        self.init = node.create_client(Trigger, "/epos2_driver/init")
        self.halt = node.create_client(Trigger, "/epos2_driver/halt")
        self.recover = node.create_client(Trigger, "/epos2_driver/recover")

    def _on_status(self, msg):
        self.statuses.append(msg)
        self.status_times.append(time.monotonic())

    def _on_joint_state(self, msg):
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.joint_states.append((time.monotonic(), stamp, np.array(msg.position)))

    def position(self):
        self.spin(0.1)
        return self.joint_states[-1][2].copy()

    def now(self):
        return self.node.get_clock().now().nanoseconds * 1e-9

    def message(self, times, positions, velocities=None, stamp=None):
        msg = JointTrajectory()
        msg.joint_names = list(NAMES)
        if stamp is not None:
            msg.header.stamp = Time(sec=int(stamp), nanosec=int(round((stamp % 1) * 1e9)))
        for k, t in enumerate(times):
            pt = JointTrajectoryPoint()
            pt.positions = [float(x) for x in positions[k]]
            if velocities is not None:
                pt.velocities = [float(x) for x in velocities[k]]
            ns = int(round(t * 1e9))
            pt.time_from_start = Duration(sec=ns // 10**9, nanosec=ns % 10**9)
            msg.points.append(pt)
        return msg

    def send(self, msg):
        self.spin_once(0.01)
        n = len(self.statuses)
        self.last_seq = max([s.trajectory_seq for s in self.statuses] + [0])
        self.traj_pub.publish(msg)
        return n

    def statuses_of(self, seq, since=0):
        return [s for s in self.statuses[since:] if s.trajectory_seq == seq]

    def seq_of_next(self, since, timeout=20.0):
        """The number the driver gave the trajectory published last (a number not seen yet)."""

        def new():
            seqs = [s.trajectory_seq for s in self.statuses[since:]]
            return [q for q in seqs if q > self.last_seq]

        self.wait_for(lambda: new(), timeout, "a status of the new trajectory")
        return min(new())

    def final_of(self, seq, timeout=20.0):
        self.wait_for(
            lambda: any(s.state in FINAL for s in self.statuses_of(seq)), timeout, f"end of {seq}"
        )
        return next(s for s in self.statuses_of(seq) if s.state in FINAL)


@pytest.fixture(scope="module")
def ros(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("epos2_jtc")
    log = tmp / "bus.log"
    rclpy.init()
    node = rclpy.create_node("epos2_jtc_test_client")
    proc = NodeProcess(
        "epos2_sim",
        "epos2_driver_sim",
        [
            "--ros-args",
            "-p",
            f"can_channel:=jtc-{os.getpid()}",
            "-p",
            f"can_log:={log}",
            "-p",
            "joint_state_rate:=50.0",
            # generous: the simulated drives share this loaded 2-core machine with the tests
            "-p",
            "heartbeat_timeout:=3.0",
            "-p",
            "status_timeout:=2.0",
        ],
        log_dir=tmp,
    )
    client = Client(node)
    if not client.init.wait_for_service(timeout_sec=30.0):
        out = proc.output()
        proc.stop()
        pytest.fail("epos2_driver_sim did not come up:\n" + out)
    res = call(node, client.init, Trigger.Request(), timeout=30.0)
    assert res.success, res.message + proc.output()
    client.wait_for(lambda: len(client.joint_states) > 3, 10.0, "/joint_states")
    # The node's first trajectory message arrives typed and switches the subscription to
    # serialized messages (driver_node._on_trajectory): spend it on an empty trajectory.
    n = client.send(client.message([], []))
    assert "no motion to stop" in client.final_of(client.seq_of_next(n)).reason
    yield client, proc, log
    proc.stop()
    node.destroy_node()
    rclpy.shutdown()


@pytest.fixture(autouse=True)
def recovered(ros):
    """Each test starts from idle drives: one that ended in a FAULT does not spoil the next."""
    client, proc, _ = ros
    recover_if_faulted(client, proc)
    yield


@pytest.fixture(scope="module")
def robot():
    d = load_description()
    from epos2_driver.units import axis_scalings

    return axis_scalings(d), d.joint_limits


# ------------------------------------------------------------------ the bus log
def log_lines(log):
    try:
        return Path(log).read_text().splitlines()
    except FileNotFoundError:
        return []


def bus_since(log, line0):
    """PVT records per node id (in the order sent) and EMCY codes, from line ``line0`` on."""
    records = {n: [] for n in range(1, 8)}
    emcy = []
    for line in log_lines(log)[line0:]:
        parts = line.split()
        if len(parts) < 3 or "#" not in parts[2]:
            continue
        cob, data = parts[2].split("#")
        cob_id, payload = int(cob, 16), bytes.fromhex(data)
        if 0x201 <= cob_id <= 0x207 and len(payload) == 8:
            records[cob_id - 0x200].append(decode_pvt(payload))
        elif 0x081 <= cob_id <= 0x087 and len(payload) >= 2:
            code = int.from_bytes(payload[:2], "little")
            if code:
                emcy.append((cob_id - 0x80, code))
    return records, emcy


def continuity(records, axes, limits):
    """Per joint: largest acceleration of the drive's cubics beyond what rounding to qc and rpm
    explains (SI), largest |v|, largest position step per ms, and the number of end records,
    over the records sent."""
    out = {}
    for j, (axis, lim) in enumerate(zip(axes, limits)):
        recs = records[j + 1]
        worst_a = worst_v = worst_step = 0.0
        start, ends = 0, 0
        for k, r in enumerate(recs + [None]):
            if r is not None and not r.is_end:
                continue
            motion = recs[start:k]
            start, ends = k + 1, ends + (r is not None)
            if len(motion) < 2:
                continue
            p = axis.counts_to_position_array([m.position for m in motion])
            v = axis.rpm_to_velocity_array([m.velocity for m in motion])
            T = np.array([m.time_ms for m in motion[1:]]) / 1000.0
            assert np.all((T >= 0.001) & (T <= 0.255)), "a record's time is outside 1..255 ms"
            a0, a1 = end_accelerations(p[:-1], v[:-1], p[1:], v[1:], T)
            # what the rounding to whole qc (1 qc over a segment) and rpm (0.5 rpm at each end)
            # alone can add to the cubic's acceleration, in SI
            qc = 1.0 / abs(axis.counts_per_unit)
            rpm = abs(axis.rpm_to_velocity(0.5))
            rounding = 6.0 * qc / T**2 + 6.0 * rpm / T
            excess = np.maximum(np.abs(a0), np.abs(a1)) - rounding
            worst_a = max(worst_a, float(excess.max()))
            worst_v = max(worst_v, float(np.abs(v).max()))
            worst_step = max(worst_step, float((np.abs(np.diff(p)) / (T * 1000.0)).max()))
        out[axis.name] = (worst_a, worst_v, worst_step, ends, lim)
    return out


def assert_smooth(records, emcy, axes, limits, statuses):
    """No jump, no underflow, no fault: accelerations and velocities within the limits."""
    assert emcy == [], f"EMCY on the bus: {emcy}"
    assert not [s for s in statuses if s.state == MotionStatus.FAULT]
    figures = continuity(records, axes, limits)
    print(
        "bus log: "
        + "; ".join(
            f"{name} accel {acc:.3g} (limit {lim.acceleration:g}), |v| {vel:.3g}, "
            f"step/ms {step:.3g}"
            for name, (acc, vel, step, _, lim) in figures.items()
        )
    )
    for name, (acc, vel, step, _, lim) in figures.items():
        assert acc <= lim.acceleration * 1.001 + 1e-9, (name, acc, lim.acceleration)
        assert vel <= lim.velocity * 1.000001, (name, vel)
        assert step <= lim.velocity * 1.5e-3, (name, step)  # per ms: no jump
    return figures


def cosine(times, duration, start, amplitude):
    phase = np.pi * np.clip(np.asarray(times), 0, duration) / duration
    pos = start + np.asarray(amplitude) * (1 - np.cos(phase))[:, None] / 2
    vel = np.asarray(amplitude) * (np.pi / (2 * duration)) * np.sin(phase)[:, None]
    vel[-1] = 0.0
    return pos, vel


AMP = np.array((0.004, -0.004, 0.003, 0.15, 0.1, -0.15, 0.2))


# ------------------------------------------------------------------ 1. what JTC accepts
def test_01_points_off_the_ms_grid_are_resampled_within_the_tolerance(ros, robot):
    client, _, log = ros
    axes, limits = robot
    start = client.position()
    rng = np.random.default_rng(7)
    t = np.sort(rng.uniform(0.0, 1.6, 120))
    t[0], t[-1] = 0.0, 1.6
    pos, vel = cosine(t, 1.6, start, AMP)
    line0 = len(log_lines(log))
    n = client.send(client.message(t, pos, vel))
    seq = client.seq_of_next(n)
    final = client.final_of(seq)
    assert final.state == MotionStatus.FINISHED, final.reason
    moving = client.statuses_of(seq)[0]
    assert moving.state == MotionStatus.MOVING and moving.active_seq == seq
    error = np.array(final.resampling_error)
    print("resampling error per joint:", np.array2string(error, precision=3))
    assert error.shape == (7,) and np.all(error <= TOLERANCE) and error.max() > 0
    client.spin(0.3)
    assert np.allclose(client.position(), pos[-1], atol=2e-5)
    records, emcy = bus_since(log, line0)
    assert_smooth(records, emcy, axes, limits, client.statuses[n:])
    # one motion, as many knots on the bus as the status says (plus the end record)
    assert all(len(records[j]) == final.points_total + 1 for j in range(1, 8))


def test_02_a_single_goal_point_without_velocities(ros, robot):
    client, _, log = ros
    axes, limits = robot
    start = client.position()
    goal = start + np.array((0.003, 0.002, -0.002, 0.1, -0.1, 0.1, -0.2))
    line0 = len(log_lines(log))
    n = client.send(client.message([2.0], [goal]))
    seq = client.seq_of_next(n)
    final = client.final_of(seq)
    assert final.state == MotionStatus.FINISHED, final.reason
    client.spin(0.3)
    assert np.allclose(client.position(), goal, atol=2e-5)
    records, emcy = bus_since(log, line0)
    assert_smooth(records, emcy, axes, limits, client.statuses[n:])
    # the first record is where the drives were, at rest
    first = [records[j][0] for j in range(1, 8)]
    assert [p.velocity for p in first] == [0] * 7
    assert [p.position for p in first] == [a.position_to_counts(q) for a, q in zip(axes, start)]


def test_03_a_first_point_later_than_zero_and_no_velocities(ros, robot):
    client, _, log = ros
    axes, limits = robot
    start = client.position()
    t = 0.5 + np.arange(0, 151) * 0.01  # points from 0.5 s to 2.0 s
    pos, _ = cosine(t - 0.5, 1.5, start + AMP / 8, AMP)
    line0 = len(log_lines(log))
    n = client.send(client.message(t, pos))
    seq = client.seq_of_next(n)
    final = client.final_of(seq)
    assert final.state == MotionStatus.FINISHED, final.reason
    assert final.points_total >= len(t) + 1  # the start state, then the points
    client.spin(0.3)
    assert np.allclose(client.position(), pos[-1], atol=2e-5)
    records, emcy = bus_since(log, line0)
    assert_smooth(records, emcy, axes, limits, client.statuses[n:])


def test_04_a_stamp_in_the_future_delays_the_start(ros, robot):
    client, _, _ = ros
    start = client.position()
    t = np.arange(0, 51) * 0.02
    pos, vel = cosine(t, 1.0, start, -AMP)
    stamp = client.now() + 1.5
    n = client.send(client.message(t, pos, vel, stamp=stamp))
    seq = client.seq_of_next(n)
    moving = client.statuses_of(seq)[0]
    assert moving.state == MotionStatus.MOVING
    assert moving.trajectory_stamp.sec == int(stamp)
    final = client.final_of(seq)
    assert final.state == MotionStatus.FINISHED, final.reason
    # /joint_states: still at the start until the stamp, moving after it
    wall_offset = time.time() - time.monotonic()
    js = [(r + wall_offset, p) for r, _, p in client.joint_states]
    before = [p for w, p in js if stamp - 1.2 < w < stamp - 0.05]
    after = [p for w, p in js if stamp + 0.3 < w < stamp + 0.9]
    assert before and after
    assert max(np.abs(p - start).max() for p in before) < 1e-6
    assert min(np.abs(p - start).max() for p in after) > 1e-3


def test_05_a_stamp_in_the_past_skips_what_is_past_and_one_that_ended_is_rejected(ros, robot):
    client, _, log = ros
    start = client.position()
    # a hold of 2 s, then a move; sent 0.5 s after its stamp: the past part is skipped, the
    # motion ends on time (stamp + 3.0 s), not 0.5 s late
    t = np.arange(0, 151) * 0.02
    pos, vel = cosine(np.clip(t - 2.0, 0, None), 1.0, start, AMP)
    stamp = client.now() - 0.5
    n = client.send(client.message(t, pos, vel, stamp=stamp))
    seq = client.seq_of_next(n)
    final = client.final_of(seq)
    assert final.state == MotionStatus.FINISHED, final.reason
    finished_at = client.status_times[client.statuses.index(final)]
    wall = finished_at + time.time() - time.monotonic()
    assert abs(wall - (stamp + 3.0)) < 0.3, wall - (stamp + 3.0)
    # a trajectory that ended before it arrived: rejected, nothing on the bus
    line0 = len(log_lines(log))
    n = client.send(client.message(t, pos, vel, stamp=client.now() - 5.0))
    seq = client.seq_of_next(n)
    final = client.final_of(seq)
    assert final.state == MotionStatus.REJECTED and "ends in the past" in final.reason
    client.spin(0.2)
    assert bus_since(log, line0)[0] == {n: [] for n in range(1, 8)}


# ------------------------------------------------------------------ 2. replace, stop
def test_06_a_new_trajectory_replaces_the_running_one_without_a_jump(ros, robot):
    client, _, log = ros
    axes, limits = robot
    start = client.position()
    t = np.arange(0, 201) * 0.02
    pos, vel = cosine(t, 4.0, start, AMP * 1.5)
    line0 = len(log_lines(log))
    n = client.send(client.message(t, pos, vel))
    first = client.seq_of_next(n)
    client.wait_for(
        lambda: any(s.state == MotionStatus.MOVING for s in client.statuses_of(first)),
        10,
        "MOVING",
    )
    client.spin(1.0)
    # B: from about where A will be in 1.5 s, at rest, back to the start in 2 s (positions
    # only); its first point lies 1.5 s ahead: the drives blend into it from the splice
    goal = pos[125]
    tb = 1.5 + np.arange(0, 101) * 0.02
    pb, _ = cosine(tb - 1.5, 2.0, goal, start - goal)
    n = client.send(client.message(tb, pb))
    second = client.seq_of_next(n)
    assert second == first + 1
    final = client.final_of(second)
    assert final.state == MotionStatus.FINISHED, final.reason
    replaced = client.final_of(first)
    assert replaced.state == MotionStatus.REPLACED, replaced.reason
    assert replaced.active_seq == second and f"replaced by trajectory {second}" in replaced.reason
    assert replaced.points_sent < replaced.points_total
    client.spin(0.3)
    assert np.allclose(client.position(), start, atol=2e-5)
    records, emcy = bus_since(log, line0)
    figures = assert_smooth(records, emcy, axes, limits, client.statuses[n:])
    # A and B are one motion on the bus: a single end record per drive
    assert all(f[3] == 1 for f in figures.values()), figures


def test_07_an_empty_trajectory_stops_the_motion_smoothly(ros, robot):
    client, _, log = ros
    axes, limits = robot
    start = client.position()
    t = np.arange(0, 151) * 0.02
    pos, vel = cosine(t, 3.0, start, -AMP * 1.5)
    line0 = len(log_lines(log))
    n = client.send(client.message(t, pos, vel))
    first = client.seq_of_next(n)
    client.wait_for(
        lambda: any(s.state == MotionStatus.MOVING for s in client.statuses_of(first)),
        10,
        "MOVING",
    )
    client.spin(1.2)
    n = client.send(client.message([], []))
    stop = client.seq_of_next(n)
    final = client.final_of(stop)
    assert final.state == MotionStatus.FINISHED and "stopped (empty trajectory)" in final.reason
    assert client.final_of(first).state == MotionStatus.REPLACED
    client.spin(0.5)
    here = client.position()
    assert not np.allclose(here, pos[-1], atol=1e-3), "the motion was not stopped"
    client.spin(0.3)
    assert np.allclose(client.position(), here, atol=1e-7), "still moving after the stop"
    records, emcy = bus_since(log, line0)
    figures = assert_smooth(records, emcy, axes, limits, client.statuses[n:])
    assert all(f[3] == 1 for f in figures.values())
    # an empty trajectory while idle: nothing to stop
    n = client.send(client.message([], []))
    idle = client.final_of(client.seq_of_next(n))
    assert idle.state == MotionStatus.FINISHED and "no motion to stop" in idle.reason


# ------------------------------------------------------------------ 3. status identity
def test_08_a_rejection_while_moving_says_what_still_moves(ros, robot):
    client, _, _ = ros
    start = client.position()
    t = np.arange(0, 151) * 0.02
    pos, vel = cosine(t, 3.0, start, AMP)
    n = client.send(client.message(t, pos, vel))
    moving = client.seq_of_next(n)
    client.wait_for(
        lambda: any(s.state == MotionStatus.MOVING for s in client.statuses_of(moving)),
        10,
        "MOVING",
    )
    client.spin(0.5)
    bad = pos.copy()
    bad[:, 0] = 0.5  # leg_a beyond its limit
    stamp = client.now() + 0.7
    n = client.send(client.message(t, bad, vel, stamp=stamp))
    refused = client.seq_of_next(n)
    rejected = client.final_of(refused)
    assert rejected.state == MotionStatus.REJECTED
    assert rejected.active_seq == moving
    assert f"still executing trajectory {moving}" in rejected.reason
    assert (rejected.trajectory_stamp.sec, rejected.trajectory_stamp.nanosec) == (
        int(stamp),
        int(round((stamp % 1) * 1e9)),
    )
    # a subscriber that joins now gets a latched status that does not mislead it
    late = []
    sub = client.node.create_subscription(
        MotionStatus, "/epos2_driver/motion_status", late.append, latched()
    )
    client.wait_for(lambda: late, 5.0, "latched status")
    assert late[-1].active_seq == moving
    client.node.destroy_subscription(sub)
    # the next progress status is MOVING for the old trajectory again
    i = client.statuses.index(rejected)
    client.wait_for(
        lambda: any(
            s.state == MotionStatus.MOVING and s.trajectory_seq == moving
            for s in client.statuses[i + 1 :]
        ),
        5.0,
        "MOVING of the old trajectory",
    )
    final = client.final_of(moving)
    assert final.state == MotionStatus.FINISHED and final.active_seq == 0
    assert np.allclose(client.position(), pos[-1], atol=2e-5)


# ------------------------------------------------------------------ 4. large trajectories
def test_09_a_large_trajectory_does_not_stall_joint_states(ros, robot):
    client, _, log = ros
    start = client.position()
    n_points = MAX_TRAJECTORY_POINTS
    t = np.arange(n_points) * 0.01
    pos, vel = cosine(t, t[-1], start, AMP / 10)
    msg = client.message(t, pos, vel)
    client.spin(0.3)
    n = client.send(msg)
    sent_at = time.monotonic()
    seq = client.seq_of_next(n, timeout=60.0)
    client.wait_for(
        lambda: any(s.state != MotionStatus.IDLE for s in client.statuses_of(seq)), 60, "status"
    )
    status = client.statuses_of(seq)[0]
    planned_at = client.status_times[client.statuses.index(status)]
    assert status.state == MotionStatus.MOVING, status.reason
    assert status.points_total == n_points
    # /joint_states kept coming while the trajectory was checked (node-side stamps)
    client.spin(0.3)
    stamps = [s for r, s, _ in client.joint_states if sent_at - 1.0 <= r <= planned_at + 0.3]
    gaps = np.diff(stamps)
    print(
        f"60,000 points: MOVING {planned_at - sent_at:.2f} s after publishing; "
        f"/joint_states largest gap {gaps.max():.3f} s over {len(stamps)} messages"
    )
    assert len(stamps) > 10 and gaps.max() < 0.5, gaps.max()
    res = call(client.node, client.halt, Trigger.Request())
    assert res.success, res.message
    halted = client.final_of(seq)
    assert halted.state == MotionStatus.HALTED and halted.trajectory_seq == seq
    # one point more than the maximum: rejected, nothing sent
    client.spin(1.0)
    t1 = np.arange(n_points + 1) * 0.01
    pos1, vel1 = cosine(t1, t1[-1], client.position(), AMP / 10)
    line0 = len(log_lines(log))
    n = client.send(client.message(t1, pos1, vel1))
    seq = client.seq_of_next(n, timeout=60.0)
    rejected = client.final_of(seq, timeout=60.0)
    assert rejected.state == MotionStatus.REJECTED
    assert f"{n_points + 1} points, more than the {n_points}" in rejected.reason
    client.spin(0.2)
    assert bus_since(log, line0)[0] == {n: [] for n in range(1, 8)}

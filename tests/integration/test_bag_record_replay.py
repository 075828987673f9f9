"""The issue's replay claim through DDS and CAN: a bag of one MoveLinear, replayed into a
fresh driver, puts the same PVT records on the bus.

The installed ``epos2_driver_sim`` (driver and seven simulated drives, ``can_log`` on) and
``trajectory_server`` run one MoveLinear goal (home -> E_home - 0.05 m along y) while
``bag_record`` records the driver's trajectory input ``/epos2_driver/joint_trajectory``,
``/joint_states``, ``/epos2_driver/motion_status`` and ``/diagnostics``. Then a fresh
``epos2_driver_sim`` with its own CAN log is brought to active at home and ``bag_play``
replays only the trajectory topic into it, with ``--restamp``: the recorded
``header.stamp`` (the server's ``now + start_delay``) lies in the past at replay time, which
the driver would answer with "trajectory ends in the past", so the replay sets it to zero
(JTC semantics: start now). The RPDO1 frames (COB-ID 0x200 + node id, one 8-byte PVT record
each, protocol.pvt) of both logs are decoded per node: the replay's records are the
original's, record for record, after the original's leading hold at rest - the
``start_delay`` wait the stamp asked for, which a zero stamp does not have; the test checks
that hold too (position at the start, velocity 0, as long as the stamp's lead less the
driver's start latency).
"""

import os
import signal
import struct

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from epos2_node_client import read_can_log, sim_process, starved  # noqa: E402
from ros_helpers import NodeProcess, call  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402
from test_trajectory_server_client import (  # noqa: E402
    ServerClient,
    own_domain,
    server_process,
)

from epos2_driver.protocol.pvt import decode_pvt  # noqa: E402
from hybrid_bringup.bags import BagReader  # noqa: E402
from hybrid_interfaces.msg import MotionStatus  # noqa: E402
from hybrid_kinematics import load_robot  # noqa: E402

TRAJ = "/epos2_driver/joint_trajectory"
ATTEMPTS = 3
TOPICS = [TRAJ, "/joint_states", "/epos2_driver/motion_status", "/diagnostics"]
NODE_IDS = range(1, 8)
PERIOD = 0.02
robot = load_robot()
TARGET = robot.forward(robot.home_joints)
TARGET[1, 3] -= 0.05


def _driver(tmp, name, log):
    return sim_process(tmp, f"bagreplay-{name}-{os.getpid()}", ["-p", f"can_log:={log}"])


def pvt_records(log):
    """node id -> [(position qc, velocity rpm, time ms)] of the RPDO1 frames, in bus order."""
    records = {n: [] for n in NODE_IDS}
    for _, cob, data in read_can_log(log):
        node = cob - 0x200
        if node in records and len(data) == 8:
            p = decode_pvt(data)
            records[node].append((p.position, p.velocity, p.time_ms))
    return records


def _rest_prefix(records):
    """The records after the start record that hold the start position at rest."""
    start = records[0][0]
    n = 1
    while n < len(records) and records[n][0] == start and records[n][1] == 0 and records[n][2]:
        n += 1
    return records[1:n]


def _init(client):
    assert call(client.node, client.init, Trigger.Request(), timeout=20.0).success
    assert client.state() == "active"
    np.testing.assert_allclose(client.joints(), robot.home_joints, atol=1e-6)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bag_replay")
    domain = own_domain(29)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("bag_replay_test_client", context=ctx)
    client = ServerClient(node)
    bag = tmp / "bag"
    procs = []
    try:
        # --- the original: a MoveLinear through the server, recorded
        driver = _driver(tmp, "a", tmp / "original.log")
        procs.append(driver)
        server = server_process(tmp, "-p", f"default_period:={PERIOD}")
        procs.append(server)
        client.wait_until_up(driver)
        client.wait_for_server(server)
        _init(client)
        rec = NodeProcess("hybrid_bringup", "bag_record", ["-o", str(bag), *TOPICS], log_dir=tmp)
        procs.append(rec)
        client.wait_for(
            lambda: rec.output().count("subscribed to") == len(TOPICS), 20.0, "the recorder"
        )
        client.spin(0.5)
        run = client.move_to(TARGET, acceleration_scaling=0.8)
        client.standstill()
        client.spin(0.5)
        rec.proc.send_signal(signal.SIGINT)
        assert rec.wait(15.0) == 0, rec.output()
        server.stop()
        driver.stop()
        # --- the replay: a fresh driver at home, only the trajectory topic replayed; again
        # with another fresh driver when the simulator starved (see ServerClient.Starved:
        # on two loaded cores the simulated drives miss the master's heartbeat now and then)
        for attempt in range(ATTEMPTS):
            replay_log = tmp / f"replay-{attempt}.log"
            driver = _driver(tmp, f"b{attempt}", replay_log)
            procs.append(driver)
            client.statuses.clear()
            client.joint_states.clear()
            client.wait_until_up(driver)
            _init(client)
            n = len(client.statuses)
            play = NodeProcess(
                "hybrid_bringup",
                "bag_play",
                [str(bag), "--topics", TRAJ, "--restamp", TRAJ, "--wait-for-subscribers", "10"],
                log_dir=tmp,
            )
            procs.append(play)
            client.wait_for(lambda: not play.alive(), 30.0, "bag_play to end")  # noqa: B023
            assert play.wait(1.0) == 0, play.output()
            final = client.next_final_status(n, timeout=30.0)
            if final.state == MotionStatus.FAULT and starved(final.reason):
                print(f"replay attempt {attempt + 1}: the simulator starved ({final.reason})")
                driver.stop()
                continue
            break
        client.standstill()
        replay_joints = client.joints()
        driver.stop()
        yield {
            "bag": bag,
            "run": run,
            "final": final,
            "replay_joints": replay_joints,
            "original": pvt_records(tmp / "original.log"),
            "replay": pvt_records(replay_log),
            "play_output": play.output(),
        }
    finally:
        for proc in reversed(procs):
            proc.stop()
        client.close()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        domain.undo()


def test_the_bag_holds_the_run(runs):
    with BagReader(runs["bag"]) as bag:
        assert bag.version == 9 and bag.storage == "mcap"
        topics = bag.topics()
    assert set(topics) == set(TOPICS)
    assert topics[TRAJ].msgtype == "trajectory_msgs/msg/JointTrajectory"
    assert topics[TRAJ].count >= 1  # one per goal (more if the server had to restamp)
    assert topics["/joint_states"].count > 10 and topics["/diagnostics"].count >= 1
    assert topics["/epos2_driver/motion_status"].count >= 2  # latched IDLE, MOVING, FINISHED


def test_the_replayed_trajectory_ends_where_the_original_did(runs):
    assert runs["final"].state == MotionStatus.FINISHED, runs["final"]
    np.testing.assert_allclose(
        runs["replay_joints"], runs["run"].result.final_joint_state.position, atol=1e-6
    )


def test_the_replay_puts_the_same_pvt_records_on_the_bus(runs):
    original, replay = runs["original"], runs["replay"]
    # the trajectory's lead: header.stamp (server: now + start_delay) over its receive time
    with BagReader(runs["bag"]) as bag:
        first = next(bag.messages(topics=[TRAJ]))
    sec, nsec = struct.unpack_from("<iI", first.data, 4)
    lead_ms = (sec * 1_000_000_000 + nsec - first.stamp_ns) * 1e-6
    holds = set()
    for node in NODE_IDS:
        a, b = original[node], replay[node]
        assert b and b[-1][2] == 0, f"node {node}: no PVT sequence with its end record"
        # the start record: same position, at rest (its time field: the next segment's)
        assert a[0][:2] == b[0][:2] and b[0][1] == 0
        # after it, records at rest at the start position: the original's hold (the stamp's
        # lead less the driver's start latency, in steps of at most 100 ms); the replay (zero
        # stamp: start now) may hold too, as long as its set-up took (measured: 0 ms to
        # several hundred on a loaded machine)
        hold_a, hold_b = _rest_prefix(a), _rest_prefix(b)
        assert all(0 < t <= 100 for _, _, t in hold_a + hold_b), (hold_a, hold_b)
        # from the first moving record to the end record: identical
        assert a[1 + len(hold_a) :] == b[1 + len(hold_b) :], f"node {node}: records differ"
        # a slow first segment (0 rpm, same count) looks like rest too, in both runs alike:
        # the difference of the two holds is the stamp's wait, the same for every drive
        holds.add(sum(t for _, _, t in hold_a) - sum(t for _, _, t in hold_b))
    assert len(holds) == 1, holds  # every drive waited the same whole ms
    (hold,) = holds
    assert lead_ms - 1000 - 2 <= hold <= lead_ms - 300 + 2, (hold, lead_ms)
    motion = [len(replay[n]) - 1 for n in NODE_IDS]
    print(
        f"moving + end records per node {motion}; original held {hold} ms (lead {lead_ms:.1f} ms)"
    )

"""ik_server under load: 4 clients x 500 concurrent compute_ik calls, every one answered.

The clients do what docs/kinematics.md tells a client with many requests in flight to do:
give the client the same QoS depth as the server's ``service_qos_depth`` (rmw_fastrtps drops
the oldest requests and answers beyond the KEEP_LAST depth on either side).
"""

import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile, qos_profile_services_default  # noqa: E402
from ros_helpers import NodeProcess, call, share  # noqa: E402

from hybrid_interfaces.srv import ComputeIK  # noqa: E402
from hybrid_kinematics import load_robot  # noqa: E402
from hybrid_kinematics.rotations import matrix_to_quaternion  # noqa: E402

ROBOT = load_robot()
CLIENTS = 4
CALLS = 500
DEFAULT_DEPTH = 4096  # ik_server's default service_qos_depth
ROBOT_YAML = str(share("hybrid_description") / "config" / "robot.yaml")


def client_qos(depth):
    base = qos_profile_services_default
    return QoSProfile(
        history=base.history,
        depth=depth,
        reliability=base.reliability,
        durability=base.durability,
    )


def requests_and_answers(n):
    """n distinct reachable poses (tool0 moved along y and z, tool_roll varied), their joints."""
    T0 = ROBOT.forward(ROBOT.home_joints)
    out = []
    for k in range(n):
        T = T0.copy()
        # y +-0.08 m, z -0.04..0 m, tool_roll +-0.1 rad: inside the drives' count limits
        # (legs A/C end at 0.339 m, B at 0.341 m).
        T[1, 3] += -0.08 + 0.16 * (k % 97) / 96
        T[2, 3] += -0.04 + 0.04 * (k // 97) / (n // 97 + 1)
        roll = -0.1 + 0.2 * (k % 7) / 6
        expected = ROBOT.inverse(T, tool_roll=roll).joints
        req = ComputeIK.Request()
        req.pose_stamped.header.frame_id = "base_link"
        p = req.pose_stamped.pose
        p.position.x, p.position.y, p.position.z = (float(v) for v in T[:3, 3])
        o = p.orientation
        o.x, o.y, o.z, o.w = matrix_to_quaternion(T[:3, :3])
        req.tool_roll = roll
        out.append((req, expected))
    return out


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    log_dir = tmp_path_factory.mktemp("ik_load")
    servers = {
        "ik_server": NodeProcess(
            "hybrid_kinematics",
            "ik_server",
            ["--ros-args", "--params-file", ROBOT_YAML],
            log_dir=log_dir,
        ),
        "ik_server_shallow": NodeProcess(
            "hybrid_kinematics",
            "ik_server",
            [
                "--ros-args",
                "-r",
                "__node:=ik_server_shallow",
                "--params-file",
                ROBOT_YAML,
                "-p",
                "service_qos_depth:=10",
            ],
            log_dir=log_dir,
        ),
    }
    yield ctx, servers
    for server in servers.values():
        server.stop()
    rclpy.shutdown(context=ctx)


def spin_until_all_done(ctx, nodes, futures, timeout, stall=None):
    """Spin until every future is done, ``timeout`` passed, or (``stall``) no progress."""
    executor = SingleThreadedExecutor(context=ctx)
    for node in nodes:
        executor.add_node(node)
    start = last_progress = time.monotonic()
    done = 0
    try:
        while done < len(futures) and time.monotonic() - start < timeout:
            executor.spin_once(timeout_sec=0.05)
            now_done = sum(f.done() for f in futures)
            if now_done > done:
                done, last_progress = now_done, time.monotonic()
            elif stall is not None and time.monotonic() - last_progress > stall:
                break
    finally:
        executor.shutdown()
    return done, time.monotonic() - start


def test_four_clients_500_concurrent_calls_each_get_the_right_answer(graph):
    ctx, servers = graph
    work = requests_and_answers(CLIENTS * CALLS)
    nodes = [rclpy.create_node(f"load_client_{i}", context=ctx) for i in range(CLIENTS)]
    clients = [
        n.create_client(ComputeIK, "/ik_server/compute_ik", qos_profile=client_qos(DEFAULT_DEPTH))
        for n in nodes
    ]
    try:
        for c in clients:
            assert c.wait_for_service(timeout_sec=30.0), servers["ik_server"].output()
        # All 2000 requests in flight at once, the clients interleaved.
        futures = [None] * len(work)
        for k in range(CALLS):
            for i, c in enumerate(clients):
                n = i * CALLS + k
                futures[n] = c.call_async(work[n][0])
        done, seconds = spin_until_all_done(ctx, nodes, futures, timeout=120.0)
        print(f"\n{done}/{len(futures)} answered in {seconds:.2f} s")
        assert done == len(futures), f"{len(futures) - done} requests never answered"
        for n, (future, (_, expected)) in enumerate(zip(futures, work)):
            res = future.result()
            assert res.error_code == ComputeIK.Response.SUCCESS, (n, res.message)
            assert np.allclose(res.solution.position, expected, atol=1e-9), n
        assert servers["ik_server"].alive()
    finally:
        for n in nodes:
            n.destroy_node()


def test_a_shallow_service_qos_depth_drops_requests_beyond_it(graph):
    """The parameter is what the services use: at depth 10 a burst of 500 loses requests."""
    ctx, servers = graph
    work = requests_and_answers(CALLS)
    node = rclpy.create_node("shallow_client", context=ctx)
    client = node.create_client(
        ComputeIK, "/ik_server_shallow/compute_ik", qos_profile=client_qos(DEFAULT_DEPTH)
    )
    try:
        assert client.wait_for_service(timeout_sec=30.0), servers["ik_server_shallow"].output()
        futures = [client.call_async(req) for req, _ in work]
        done, _ = spin_until_all_done(ctx, [node], futures, timeout=60.0, stall=3.0)
        assert 10 <= done < CALLS
        for future in futures:
            if future.done():
                assert future.result().error_code == ComputeIK.Response.SUCCESS
            else:
                client.remove_pending_request(future)
        # The node still serves: one request at a time is never dropped.
        res = call(node, client, work[0][0], attempts=3)
        assert res.error_code == ComputeIK.Response.SUCCESS
        assert "service QoS depth 10" in servers["ik_server_shallow"].output()
    finally:
        node.destroy_node()

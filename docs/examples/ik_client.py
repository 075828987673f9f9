#!/usr/bin/env python3
"""Forward and inverse kinematics from a running ``ik_server``, as your own node asks for them.

Start the server first (docs/user-guide.md, section 5, "Starting one node at a time", or the
whole stack with bringup, section 4), then::

    python docs/examples/ik_client.py

It asks for the tool pose at the home joints (``~/compute_fk``), moves that pose 5 cm along
the base's y axis and asks for the joints that reach it (``~/compute_ik``). Exit code 0 when
both answers are SUCCESS, 1 otherwise.
"""

import sys

import rclpy
from rclpy.node import Node

from hybrid_interfaces.srv import ComputeFK, ComputeIK
from hybrid_kinematics import load_robot


def call(node: Node, client, request, timeout: float = 5.0, attempts: int = 3):
    """Call a service and wait for the answer; resend if none came (idempotent requests).

    The first request right after ``wait_for_service`` can be lost while DDS discovery is
    still matching the reply channel, hence the retries.
    """
    for _ in range(attempts):
        future = client.call_async(request)
        rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
        if future.done():
            return future.result()
        client.remove_pending_request(future)
    raise TimeoutError(f"no answer from {client.srv_name} after {attempts} attempts")


def main() -> int:
    robot = load_robot()  # joint names and home pose from hybrid_description/config/robot.yaml
    rclpy.init()
    node = rclpy.create_node("ik_example")
    try:
        fk = node.create_client(ComputeFK, "/ik_server/compute_fk")
        ik = node.create_client(ComputeIK, "/ik_server/compute_ik")
        for client in (fk, ik):
            if not client.wait_for_service(timeout_sec=10.0):
                print(f"{client.srv_name} is not available: is ik_server running?")
                return 1

        request = ComputeFK.Request()
        request.joint_state.name = list(robot.joint_names)
        request.joint_state.position = [float(q) for q in robot.home_joints]
        answer = call(node, fk, request)
        if answer.error_code != ComputeFK.Response.SUCCESS:
            print(f"compute_fk failed: {answer.error_code} {answer.message}")
            return 1
        p = answer.tool_pose.pose.position
        print(f"tool0 at home: x={p.x:.4f} y={p.y:.4f} z={p.z:.4f} m (frame base_link)")

        goal = ComputeIK.Request()
        goal.pose_stamped = answer.tool_pose  # same orientation ...
        goal.pose_stamped.pose.position.y += 0.05  # ... 5 cm along y
        goal.tool_roll = 0.0
        solution = call(node, ik, goal)
        if solution.error_code != ComputeIK.Response.SUCCESS:
            print(f"compute_ik failed: {solution.error_code} {solution.message}")
            return 1
        joints = ", ".join(
            f"{n}={q:.5f}" for n, q in zip(solution.solution.name, solution.solution.position)
        )
        alpha, beta, h = solution.platform
        print(f"joints for y + 0.05 m: {joints}")
        print(f"platform: alpha={alpha:.5f} rad, beta={beta:.5f} rad, h={h:.5f} m")
        print(f"inverse condition: {solution.inverse_condition:.4f}")
        return 0
    finally:
        node.destroy_node()
        rclpy.shutdown()


if __name__ == "__main__":
    sys.exit(main())

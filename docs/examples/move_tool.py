#!/usr/bin/env python3
"""Move the tool with a MoveLinear goal to a running ``trajectory_server``, as your node would.

Start the driver (simulated drives or real ones) and the server first (docs/user-guide.md,
section 4, "Starting the stack: bringup", or section 5 for one node at a time), then::

    python docs/examples/move_tool.py            # 2 cm along +y, orientation and roll held
    python docs/examples/move_tool.py -0.02      # and back

The goal is relative (an offset in base_link from where the tool is), with the server's
default scalings, cubic time law and knot period (``default_period``: 10 ms in the server's
shipped file, 20 ms under the shipped ``bringup_sim.yaml``). Progress is printed from the action's
feedback: while the server plans, then every tenth of the motion, with how far the tool is off
the planned path and how far it lags behind the plan along it. Exit code 0 when the result is
SUCCEEDED / SUCCESS, 1 otherwise.
"""

import sys

import rclpy
from action_msgs.msg import GoalStatus
from rclpy.action import ActionClient

from hybrid_interfaces.action import MoveLinear


def main() -> int:
    dy = float(sys.argv[1]) if len(sys.argv) > 1 else 0.02
    rclpy.init()
    node = rclpy.create_node("move_tool_example")
    try:
        client = ActionClient(node, MoveLinear, "/trajectory_server/move_linear")
        if not client.wait_for_server(timeout_sec=10.0):
            print("/trajectory_server/move_linear is not available: is trajectory_server running?")
            return 1
        goal = MoveLinear.Goal(relative=True)  # identity orientation offset: keep it
        goal.target.header.frame_id = "base_link"
        goal.target.pose.position.y = dy
        goal.tool_roll_mode = MoveLinear.Goal.TOOL_ROLL_HOLD

        shown = [-2]  # the last tenth of the motion printed (-1: "planning")

        def on_feedback(message) -> None:
            fb = message.feedback
            if fb.state == MoveLinear.Feedback.STATE_PLANNING:
                if shown[0] < -1:
                    shown[0] = -1
                    print("  planning")
                return
            tenth = int(fb.progress * 10)
            if tenth > shown[0]:
                shown[0] = tenth
                print(
                    f"  {fb.progress:4.0%} done, {fb.time_left:.2f} s left,"
                    f" tool off the path by {fb.path_deviation * 1e6:.1f} um"
                    f" and {fb.path_lag * 1e3:.0f} ms ({fb.path_lag_distance * 1e3:.2f} mm)"
                    " behind the plan"
                )

        sent = client.send_goal_async(goal, feedback_callback=on_feedback)
        rclpy.spin_until_future_complete(node, sent, timeout_sec=10.0)
        handle = sent.result()
        if handle is None or not handle.accepted:
            print("the goal was not accepted")
            return 1
        done = handle.get_result_async()
        rclpy.spin_until_future_complete(node, done, timeout_sec=60.0)
        if not done.done():
            print("no result within 60 s; cancelling")
            handle.cancel_goal_async()
            return 1
        status, result = done.result().status, done.result().result
        ok = status == GoalStatus.STATUS_SUCCEEDED and result.error_code == result.SUCCESS
        print(
            f"{'SUCCEEDED' if ok else 'FAILED'}: code {result.error_code} ({result.message}); "
            f"{result.duration:.3f} s; final tool error {result.tool_position_error * 1e6:.1f} um"
        )
        return 0 if ok else 1
    finally:
        node.destroy_node()
        rclpy.shutdown()


if __name__ == "__main__":
    sys.exit(main())

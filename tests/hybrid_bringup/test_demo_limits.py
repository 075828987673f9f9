"""The demo's motion under the effective joint limits (joint limits cut to the drives' counts).

The robot's limits the planner checks are the joint limits of robot.yaml intersected with what
the drives' count limits allow (legs A/C end at 0.339222 m, wrist_2 at 0.0077 rad). The demo's
moves, the paper's line home y -/+ 0.1 m, must keep inside them and plan as before.
"""

from pathlib import Path

import numpy as np
import pytest

from hybrid_bringup.bringup.config import load_config
from hybrid_bringup.demo.experiment import experiment_moves
from hybrid_kinematics import load_robot
from hybrid_trajectory import plan_linear

CONFIG_DIR = Path(__file__).resolve().parents[2] / "src" / "hybrid_bringup" / "config"


@pytest.fixture(scope="module")
def demo_plans():
    """(move name, plan under the effective limits, plan under the joint limits alone)."""
    robot = load_robot()
    server = load_config(CONFIG_DIR / "demo.yaml").node("trajectory_server").parameters
    kwargs = {
        "period": float(server["default_period"]),
        "acceleration_scaling": float(server["default_acceleration_scaling"]),
        "time_law": "cubic",
    }
    mechanism = robot.with_limits(drive_counts=False)
    return robot, [
        (
            move.name,
            plan_linear(robot, move.start_pose, move.goal_pose, **kwargs),
            plan_linear(mechanism, move.start_pose, move.goal_pose, **kwargs),
        )
        for move in experiment_moves(robot)
    ]


def test_the_demos_plans_are_unchanged_by_the_drive_count_limits(demo_plans):
    _, plans = demo_plans
    assert [name for name, _, _ in plans] == ["to_line_start", "line", "back_home"]
    for name, ours, mechanism in plans:
        assert np.array_equal(ours.times, mechanism.times), name
        assert np.array_equal(ours.positions, mechanism.positions), name
        assert np.array_equal(ours.velocities, mechanism.velocities), name


def test_the_demos_motion_keeps_inside_the_effective_limits(demo_plans):
    robot, plans = demo_plans
    assert robot.check_limits(robot.home_joints) == []
    q = np.vstack([ours.positions for _, ours, _ in plans])
    room = np.minimum(q - robot.lower, robot.upper - q).min(axis=0)
    # The legs reach 0.3250 m (A, C) and 0.3264 m (B): 14 mm short of their drives' ends.
    assert np.all(room[:3] > 0.01), room
    # wrist_2 runs from -0.5 to -0.555 rad, far from its 0.0077 rad end.
    assert np.all(room[3:] > 0.0), room

"""Joint-space moves (all joints together; Ruckig jerk-limited) and stop-and-go waypoints."""

import numpy as np
import pytest

from hybrid_trajectory import plan_joints, plan_waypoints


@pytest.fixture(scope="module")
def goal(robot, line):
    _, start, _ = line
    # tool_roll -0.3: the line's start allows about [-0.45, 0.1] rad under the drives' counts.
    q = robot.inverse(start, tool_roll=-0.3).joints
    q[3] += 0.2
    return q


def limits(robot):
    lim = robot.description.limits
    return np.array(lim.velocity), np.array(lim.acceleration)


@pytest.mark.parametrize("law", ["cubic", "quintic", "ruckig"])
def test_all_joints_start_and_arrive_together_within_limits(robot, goal, law):
    home = robot.home_joints
    plan = plan_joints(robot, home, goal, time_law=law, velocity_scaling=0.7)
    assert np.allclose(plan.positions[0], home) and np.allclose(plan.positions[-1], goal)
    assert np.all(plan.velocities[[0, -1]] == 0.0)
    moving = np.abs(goal - home) > 1e-9
    inner = plan.positions[1:-1][:, moving]
    # every moving joint has left its start at the first knot and reaches its goal only at the end
    assert np.all(np.abs(inner - home[moving]) > 0) and np.all(np.abs(inner - goal[moving]) > 0)
    vmax, amax = limits(robot)
    assert np.all(np.abs(plan.velocities) <= 0.7 * vmax * (1 + 1e-6))
    assert np.all(np.abs(plan.accelerations) <= amax * (1 + 1e-6))
    ratio = (np.abs(plan.velocities) / (0.7 * vmax)).max()
    ratio = max(ratio, (np.abs(plan.accelerations) / amax).max())
    assert ratio > 0.9


def test_ruckig_is_jerk_limited(robot, goal):
    plan = plan_joints(robot, robot.home_joints, goal, time_law="ruckig", period=0.005)
    _, amax = limits(robot)
    jerk = np.abs(np.diff(plan.accelerations, axis=0)) / 0.005
    assert np.all(jerk <= amax / 0.1 * (1 + 1e-6))


def test_a_move_to_where_the_robot_is_is_one_period_at_rest(robot):
    home = robot.home_joints
    plan = plan_joints(robot, home, home)
    assert plan.duration == pytest.approx(0.01)
    assert np.allclose(plan.positions, home)


def test_waypoints_stop_at_each_pose(robot, line):
    E, start, end = line
    plan = plan_waypoints(robot, [E, start, end, E], velocity_scaling=0.5)
    segments = plan.info["segments"]
    assert len(segments) == 3
    assert np.isclose(segments[-1][1], plan.duration)
    for _, t_end in segments:
        k = int(np.argmin(np.abs(plan.times - t_end)))
        assert np.allclose(plan.velocities[k], 0.0)
    assert np.all(np.diff(plan.times) > 0)
    assert np.allclose(robot.forward(plan.positions[-1]), E, atol=1e-9)
    steps = np.abs(np.diff(plan.positions, axis=0)).max(axis=0)
    vmax, _ = limits(robot)
    assert np.all(steps <= vmax * 0.5 * 0.01 * 1.01)  # continuous: no jump between knots

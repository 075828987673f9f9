"""plan_linear on the paper's line (conventions §9): positions, velocities, accelerations, tf."""

import numpy as np
import pytest

from hybrid_description import JOINT_NAMES
from hybrid_trajectory import plan_linear
from hybrid_trajectory.hermite import hermite_end_accelerations


def cubic(tau):
    return 3 * tau**2 - 2 * tau**3


def line_pose(start, end, u):
    T = start.copy()
    T[:3, 3] = start[:3, 3] + u * (end[:3, 3] - start[:3, 3])
    return T


def ik_along(robot, start, end, u, roll=0.0):
    """Joints of the interpolated poses by the scalar inverse, seeded by the previous one."""
    out, seed = [], robot.home_joints
    for x in u:
        q = robot.inverse(line_pose(start, end, x), tool_roll=roll, seed=seed).joints
        out.append(q)
        seed = q
    return np.array(out)


def limits(robot):
    lim = robot.description.limits
    return np.array(lim.velocity), np.array(lim.acceleration)


def test_the_public_api_shapes_and_ends(robot, line, line_plan):
    plan = line_plan
    N = len(plan)
    assert plan.times.shape == (N,) and plan.positions.shape == (N, 7)
    assert plan.velocities.shape == (N, 7) and plan.accelerations.shape == (N, 7)
    assert plan.times[0] == 0.0 and np.isclose(plan.times[-1], plan.duration)
    assert np.allclose(np.diff(plan.times), 0.01)  # the default period
    assert np.all(plan.velocities[[0, -1]] == 0.0)  # at rest at both ends
    msg = plan.to_joint_trajectory()
    assert list(msg.joint_names) == list(JOINT_NAMES)
    assert len(msg.points) == N
    last = msg.points[-1].time_from_start
    assert np.isclose(last.sec + last.nanosec * 1e-9, plan.duration)
    assert np.allclose(msg.points[5].velocities, plan.velocities[5])


def test_samples_are_the_inverse_kinematics_of_the_interpolated_pose(robot, line, line_plan):
    _, start, end = line
    plan = line_plan
    u = cubic(plan.times / plan.duration)
    q = ik_along(robot, start, end, u)
    assert np.max(np.abs(q - plan.positions)) < 1e-9
    assert np.allclose(plan.tool_positions, [line_pose(start, end, x)[:3, 3] for x in u])


def test_velocities_and_accelerations_agree_with_finite_differences(robot, line, line_plan):
    _, start, end = line
    plan = line_plan
    tf, h = plan.duration, 1e-4
    rows = np.arange(3, len(plan) - 3, 7)
    t = plan.times[rows]
    qm, q0, qp = (ik_along(robot, start, end, cubic((t + d) / tf)) for d in (-h, 0.0, h))
    vel = (qp - qm) / (2 * h)
    acc = (qp - 2 * q0 + qm) / h**2
    vmax, amax = limits(robot)
    assert np.all(np.abs(vel - plan.velocities[rows]) <= 1e-6 * vmax)
    assert np.all(np.abs(acc - plan.accelerations[rows]) <= 1e-4 * amax)


@pytest.fixture(scope="module")
def dense_line(robot, line):
    """The line's joints at 40001 values of tau (cubic law): the brute-force reference."""
    _, start, end = line
    tau = np.linspace(0.0, 1.0, 40001)
    E = np.broadcast_to(start, (len(tau), 4, 4)).copy()
    E[:, :3, 3] = start[:3, 3] + cubic(tau)[:, None] * (end[:3, 3] - start[:3, 3])
    q, ok = robot.inverse_many(E, 0.0)
    assert ok.all()
    return tau, q


@pytest.mark.parametrize("scaling", [1.0, 0.5, 0.2])
def test_duration_is_the_shortest_by_a_brute_force_search(robot, line, dense_line, scaling):
    _, start, end = line
    tau, q = dense_line
    vmax, amax = limits(robot)
    vmax, amax = vmax * scaling, amax * scaling
    dtau = tau[1] - tau[0]
    # Joint velocity and acceleration per unit tau at every dense sample; at duration tf they
    # are these divided by tf and tf^2.
    dq = np.abs(np.diff(q, axis=0) / dtau).max(axis=0)
    ddq = np.abs(np.diff(q, 2, axis=0) / dtau**2).max(axis=0)

    def feasible(tf):
        return np.all(dq / tf <= vmax) and np.all(ddq / tf**2 <= amax)

    candidates = np.arange(0.5, 12.0, 0.001)
    brute = candidates[np.argmax([feasible(tf) for tf in candidates])]
    plan = plan_linear(robot, start, end, velocity_scaling=scaling, acceleration_scaling=scaling)
    assert abs(plan.info["minimum_duration"] - brute) < 0.002
    # rounded up to whole periods, never shorter
    assert plan.duration >= plan.info["minimum_duration"] - 1e-12
    assert plan.duration - plan.info["minimum_duration"] < 0.01 + 1e-9


@pytest.mark.parametrize("law", ["cubic", "quintic", "toppra"])
def test_limits_reached_but_never_exceeded_between_samples(robot, line, law):
    _, start, end = line
    plan = plan_linear(robot, start, end, time_law=law, velocity_scaling=0.8)
    vmax, amax = limits(robot)
    vmax = vmax * 0.8
    # The drives' motion between knots at 0.1 ms: velocities by the Hermite, accelerations by
    # finite differences of it.
    t = np.linspace(0.0, plan.duration, int(plan.duration / 1e-4) + 1)
    q, qd = plan.sample(t)
    assert np.all(np.abs(qd) <= vmax * (1 + 1e-6)), np.abs(qd / vmax).max(0)
    assert np.all(np.abs(plan.velocities) <= vmax * (1 + 1e-9))
    assert np.all(np.abs(plan.accelerations) <= amax * (1 + 1e-9))
    # The drives' cubics between the knots (what the driver checks) stay inside the limits too.
    a0, a1 = hermite_end_accelerations(plan.times, plan.positions, plan.velocities)
    cubics = np.maximum(np.abs(a0), np.abs(a1))
    assert np.all(cubics <= amax * (1 + 1e-9))
    ratio = max(
        (np.abs(plan.velocities) / vmax).max(),
        (np.abs(plan.accelerations) / amax).max(),
        (cubics / amax).max(),
    )
    assert ratio >= 0.97  # at least one limit is reached (within 3 %)


def test_time_optimal_law_is_faster_than_the_cubic(robot, line, line_plan):
    _, start, end = line
    fast = plan_linear(robot, start, end, time_law="toppra")
    assert fast.duration < 0.95 * line_plan.duration
    quintic = plan_linear(robot, start, end, time_law="quintic")
    assert np.allclose(quintic.accelerations[[0, -1]], 0.0, atol=1e-9)


def test_cartesian_speed_limit_slows_the_line(robot, line):
    _, start, end = line
    plan = plan_linear(robot, start, end, max_cartesian_speed=0.02)
    speed = np.linalg.norm(np.gradient(plan.tool_positions, plan.times, axis=0), axis=1)
    assert plan.info["limiting"] == "cartesian speed"
    assert speed.max() <= 0.02 * 1.01
    assert np.isclose(plan.info["minimum_duration"], 0.2 * 1.5 / 0.02)


def test_tool_roll_interpolated_and_auto(robot, line):
    E, start, end = line
    held = plan_linear(robot, start, end, tool_roll=0.0)
    # (0.0, 0.5) would take leg_b past its drive's end, 0.340722 m, at the line's end.
    turned = plan_linear(robot, start, end, tool_roll=(0.0, 0.3))
    assert np.isclose(turned.positions[0, 6], 0.0) and np.isclose(turned.positions[-1, 6], 0.3)
    # At the line's start the drives' count limits allow tool_roll in about [-0.45, 0.1] rad.
    seed = robot.inverse(start, tool_roll=0.1).joints
    auto = plan_linear(robot, start, end, tool_roll="auto", seed=seed)
    roll = auto.positions[:, 6]
    assert np.isclose(roll[0], 0.1)  # starts from the robot's tool_roll
    assert np.all((roll >= robot.lower[6]) & (roll <= robot.upper[6]))
    assert np.max(np.abs(np.diff(roll))) < 0.05  # continuous

    def worst_margin(plan):
        q = plan.positions
        m = np.minimum(q[:, :6] - robot.lower[:6], robot.upper[:6] - q[:, :6])
        m = m / (robot.upper[:6] - robot.lower[:6])
        cond = robot.inverse_condition_many(q)
        return np.minimum(m.min(axis=1), cond).min()

    # the criterion: auto keeps the worst joint margin / inverse condition at least as good
    assert worst_margin(auto) >= worst_margin(held) - 0.01
    assert worst_margin(auto) >= worst_margin(turned) - 0.01


def test_rotation_is_slerped_about_one_axis(robot, line):
    E, start, _ = line
    from scipy.spatial.transform import Rotation

    goal = start.copy()
    goal[:3, :3] = start[:3, :3] @ Rotation.from_euler("z", 0.3).as_matrix()
    plan = plan_linear(robot, start, goal, velocity_scaling=0.5)
    u = cubic(plan.times / plan.duration)
    for k in range(0, len(plan), max(1, len(plan) // 10)):
        T = robot.forward(plan.positions[k])
        expected = start[:3, :3] @ Rotation.from_euler("z", 0.3 * u[k]).as_matrix()
        assert np.allclose(T[:3, :3], expected, atol=1e-9)
        assert np.allclose(T[:3, 3], start[:3, 3], atol=1e-9)


def test_home_and_the_papers_line_are_inside_the_effective_limits(robot, line, line_plan):
    """The home pose and every sample of the paper's line (home y -/+ 0.1 m) keep inside the
    joint limits cut to the drives' count limits, with room to spare."""
    assert robot.check_limits(robot.home_joints) == []
    q = line_plan.positions
    room = np.minimum(q - robot.lower, robot.upper - q).min(axis=0)
    # leg_a/leg_c reach 0.325 m of 0.339222 m, leg_b 0.3264 m of 0.340722 m.
    assert np.all(room[:3] > 0.01)
    assert np.all(room[3:] > 0.0)

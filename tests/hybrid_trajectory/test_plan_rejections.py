"""Every infeasible request raises a specific PlanningError (a ValueError) naming what fails."""

import numpy as np
import pytest

from hybrid_trajectory import (
    BranchJumpError,
    InvalidRequestError,
    LimitExceededError,
    PlanningError,
    SingularPathError,
    UnreachablePathError,
    plan_joints,
    plan_linear,
)
from hybrid_trajectory.validation import MotionSamples, validate_samples


def test_every_planning_error_is_a_value_error():
    for cls in (InvalidRequestError, UnreachablePathError, LimitExceededError):
        assert issubclass(cls, PlanningError) and issubclass(cls, ValueError)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"velocity_scaling": 0.0}, "velocity_scaling must be in \\(0, 1\\]"),
        ({"velocity_scaling": 1.5}, "velocity_scaling"),
        ({"acceleration_scaling": float("nan")}, "acceleration_scaling"),
        ({"period": 0.0005}, "whole number of milliseconds from 1 to 255"),
        ({"period": 0.0105}, "whole number of milliseconds"),
        ({"period": 0.3}, "1 to 255 ms"),
        ({"time_law": "linear"}, "unknown time law 'linear'"),
        ({"time_law": "ruckig"}, "unknown time law 'ruckig'"),  # a joint-space law
        ({"tool_roll": "best"}, "tool_roll must be"),
        ({"tool_roll": (0.0, float("inf"))}, "tool_roll as a pair"),
        ({"max_deviation": -1e-5}, "max_deviation must be positive"),
        ({"min_inverse_condition": 1.5}, "min_inverse_condition"),
    ],
)
def test_malformed_requests_are_named(robot, line, kwargs, match):
    _, start, end = line
    with pytest.raises(InvalidRequestError, match=match):
        plan_linear(robot, start, end, **kwargs)


def test_non_finite_and_non_rigid_poses(robot, line):
    _, start, end = line
    bad = end.copy()
    bad[0, 3] = np.nan
    with pytest.raises(InvalidRequestError, match="goal_T"):
        plan_linear(robot, start, bad)
    scaled = start.copy()
    scaled[:3, :3] *= 2.0
    with pytest.raises(InvalidRequestError, match="start_T"):
        plan_linear(robot, scaled, end)


def test_a_path_leaving_the_workspace_names_the_first_failing_time_and_limit(robot, line):
    E, start, _ = line
    far = start.copy()
    far[1, 3] += 0.6  # the line runs out of leg stroke / passive range on the way
    with pytest.raises(UnreachablePathError) as info:
        plan_linear(robot, start, far)
    err = info.value
    assert err.time is not None and 0.0 < err.time
    assert "at t = " in str(err)
    assert err.joint  # names the limit (e.g. "leg_a", "leg_c gamma_y")
    assert err.value is not None and err.bound is not None


def test_an_unreachable_start_is_reported_at_time_zero(robot, line):
    _, start, end = line
    up = start.copy()
    up[2, 3] += 1.0
    with pytest.raises(UnreachablePathError, match="start pose is not reachable"):
        plan_linear(robot, up, end)


def test_singularity_threshold(robot, line):
    _, start, end = line
    with pytest.raises(SingularPathError, match="inverse condition") as info:
        plan_linear(robot, start, end, min_inverse_condition=0.99)
    assert info.value.time == 0.0 and info.value.bound == 0.99


def _samples(robot, n=50):
    t = np.linspace(0.0, 0.49, n)
    q = np.tile(robot.home_joints, (n, 1))
    platform = np.tile(np.array(robot.home_platform), (n, 1))
    return MotionSamples(t, q, np.zeros((n, 7)), np.zeros((n, 7)), platform, np.ones(n, bool))


def test_validation_names_velocity_acceleration_and_branch_jumps(robot):
    s = _samples(robot)
    validate_samples(robot, s, 0.01)  # at rest at home: fine
    vmax = robot.description.limits.velocity
    s.qd[20, 1] = 1.5 * vmax[1]
    with pytest.raises(LimitExceededError, match="velocity") as info:
        validate_samples(robot, s, 0.01)
    assert info.value.joint == "leg_b" and np.isclose(info.value.time, s.times[20])
    s = _samples(robot)
    s.qdd[10, 5] = -100.0
    with pytest.raises(LimitExceededError, match="acceleration") as info:
        validate_samples(robot, s, 0.01)
    assert info.value.joint == "wrist_3"
    s = _samples(robot)
    s.q[30:, 3] += np.pi  # another wrist branch from sample 30 on
    with pytest.raises(BranchJumpError) as info:
        validate_samples(robot, s, 0.01)
    assert info.value.joint == "wrist_1" and np.isclose(info.value.time, s.times[30])


def test_the_earliest_failure_is_reported(robot):
    s = _samples(robot)
    s.qd[40, 0] = 1.0
    s.qdd[12, 6] = 100.0
    with pytest.raises(LimitExceededError) as info:
        validate_samples(robot, s, 0.01)
    assert info.value.joint == "tool_roll" and info.value.limit == "acceleration"


def test_joint_moves_reject_bad_joints(robot):
    home = robot.home_joints
    with pytest.raises(InvalidRequestError, match="7 finite joint values"):
        plan_joints(robot, home, home[:6])
    bad = home.copy()
    bad[4] = 0.05  # wrist_2 inside its 0.1 rad joint limit, beyond its drive's 2000 qc
    with pytest.raises(UnreachablePathError) as info:
        plan_joints(robot, home, bad)
    assert info.value.joint == "wrist_2" and info.value.bound == pytest.approx(0.0076699, abs=1e-7)
    assert info.value.source == "drive counts: 2000 qc"
    assert str(info.value) == (
        "the goal joints are outside the robot's limits: "
        "wrist_2 = 0.05 rad above its upper limit 0.0076699 rad (drive counts: 2000 qc)"
    )
    with pytest.raises(InvalidRequestError, match="unknown time law 'toppra'"):
        plan_joints(robot, home, home, time_law="toppra")


def test_a_line_beyond_the_drive_counts_is_refused_naming_leg_a(robot, line):
    """Home -> y + 0.15 m: leg_a would reach 0.346 m, inside its 0.390 m joint limit.

    Its drive stops at -350000 qc = 0.242 + 350000 * 0.005 / (2000 * 9) = 0.339222 m: the
    planner refuses the line (nothing to publish), naming leg_a and the drive counts.
    """
    home = line[0]
    goal = home.copy()
    goal[1, 3] += 0.15
    mechanism = plan_linear(robot.with_limits(drive_counts=False), home, goal)
    assert mechanism.positions[:, 0].max() == pytest.approx(0.3458, abs=1e-4)
    with pytest.raises(UnreachablePathError) as info:
        plan_linear(robot, home, goal)
    err = info.value
    assert (err.joint, err.limit, err.source) == ("leg_a", "position", "drive counts: -350000 qc")
    assert err.bound == pytest.approx(0.242 + 350000 * 0.005 / 18000, abs=1e-15)
    assert err.value > err.bound and 0.0 < err.time < mechanism.duration
    text = str(err)
    assert text.startswith("the path leaves the robot's limits (at t = ")
    assert text.endswith("m above its upper limit 0.339222 m (drive counts: -350000 qc)")
    assert ": leg_a = 0.3392" in text  # the first sample past the bound


def test_positions_are_checked_before_velocities(robot):
    """A motion that leaves a position limit is refused for it, even after a velocity excess."""
    s = _samples(robot)
    s.qd[5, 0] = 10.0  # leg_a far too fast at t = 0.05 s ...
    s.q[30:, 0] = 0.5  # ... and past its limit from t = 0.3 s
    s.ok[30:] = False
    with pytest.raises(UnreachablePathError) as info:
        validate_samples(robot, s, 0.01)
    assert info.value.joint == "leg_a" and info.value.limit == "position"
    assert np.isclose(info.value.time, s.times[30])
    assert "leg_a = 0.5 m above its upper limit 0.339222 m (drive counts: -350000 qc)" in str(
        info.value
    )

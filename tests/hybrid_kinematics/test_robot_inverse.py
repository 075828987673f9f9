"""Whole-robot forward/inverse kinematics (conventions §3, §6) and limit reporting."""

import math

import numpy as np
import pytest
from conftest import random_joints_inside_limits

from hybrid_kinematics import (
    WORKING_MODES,
    ForwardKinematicsError,
    InvalidJointsError,
    InvalidPoseError,
    UnreachableError,
)
from hybrid_kinematics.rotations import rot_y


def test_home_pose_matches_conventions_section9(robot):
    q = robot.home_joints
    assert np.allclose(q, [0.30, math.hypot(0.094, 0.30), 0.30, 0.0, -0.5, 0.0, 0.0], atol=1e-15)
    T = robot.forward(q)
    # ^O H_E = ^O H_P . Trans(h_x, 0, h_z) . Rz Ry Rz . (^E H_W)^-1 . Rz(th4),
    # written out independently.
    T_OP = np.eye(4)
    T_OP[2, 3] = 0.30
    T_PS = np.eye(4)
    T_PS[:3, 3] = (0.0, 0.0, 0.09)
    T_SW = np.eye(4)
    T_SW[:3, :3] = rot_y(-0.5)
    T_EW = np.eye(4)
    T_EW[:3, :3] = rot_y(-math.pi / 4)
    T_EW[:3, 3] = (0.3253, 0.0, -0.2645)
    expected = T_OP @ T_PS @ T_SW @ np.linalg.inv(T_EW)
    assert np.allclose(T, expected, atol=1e-14), "forward kinematics chain of conventions §3"


def test_round_trip_thousands_of_configurations_with_seed(robot):
    Q = random_joints_inside_limits(robot, 3000, seed=11)
    worst = 0.0
    for q in Q:
        T = robot.forward(q)
        sol = robot.inverse(T, tool_roll=q[6], seed=q)
        worst = max(worst, np.abs(sol.joints - q).max())
    assert worst < 1e-9, f"inverse(forward(q)) differs from q by {worst:.3g}"


def test_round_trip_default_seed_reproduces_pose(robot):
    Q = random_joints_inside_limits(robot, 1000, seed=12)
    for q in Q:
        T = robot.forward(q)
        sol = robot.inverse(T, tool_roll=q[6])
        assert np.abs(robot.forward(sol.joints) - T).max() < 1e-9
        assert np.allclose(sol.joints[:3], q[:3], atol=1e-9), (
            "legs are unique in the prototype's working mode"
        )
        assert not robot.check_limits(sol.joints)


def test_platform_reported_with_solution(robot):
    q = random_joints_inside_limits(robot, 1, seed=13)[0]
    sol = robot.inverse(robot.forward(q), tool_roll=q[6], seed=q)
    assert np.allclose(robot.exechon.leg_lengths(*sol.platform), q[:3], atol=1e-12)
    assert sol.working_mode == (1, 1)
    assert 0.0 < sol.inverse_condition <= 1.0


def test_wrist_branch_nearest_seed(robot):
    q = np.array([*robot.home_joints[:3], 0.3, -0.05, 0.2, 0.0])
    T = robot.forward(q)
    # The other branch: theta1 + pi, -theta2, theta3 - pi -> (3.44, 0.05, -2.94): outside limits.
    sol = robot.inverse(T, tool_roll=0.0, seed=q)
    assert sol.wrist_branch == 2 and np.allclose(sol.joints, q, atol=1e-12)
    # A pose whose two branches are both inside the limits (wrist_2 within +-0.0077 rad, its
    # drive's upper count limit): the nearer one wins.
    q2 = np.array([*robot.home_joints[:3], 1.0, 0.005, 1.5, 0.0])
    T2 = robot.forward(q2)
    other = np.array([*q2[:3], 1.0 - math.pi, -0.005, 1.5 - math.pi, 0.0])
    assert np.abs(robot.forward(other) - T2).max() < 1e-12
    assert np.allclose(robot.inverse(T2, seed=q2).joints, q2, atol=1e-12)
    assert np.allclose(robot.inverse(T2, seed=other).joints, other, atol=1e-12)


def test_singular_wrist_keeps_theta1(robot):
    """Algorithm 1 at r33 = 1 (theta2 = 0).

    theta1 stays at its current value, theta3 absorbs the rest.
    """
    q = np.array([*robot.home_joints[:3], 0.4, 0.0, 0.7, 0.0])
    T = robot.forward(q)
    seed = np.array([*robot.home_joints[:3], -0.2, -0.1, 0.0, 0.0])
    sol = robot.inverse(T, tool_roll=0.0, seed=seed)
    assert sol.wrist_singular and sol.wrist_branch == 0
    assert sol.joints[3] == pytest.approx(-0.2) and sol.joints[4] == pytest.approx(0.0, abs=1e-12)
    assert sol.joints[5] == pytest.approx(0.4 + 0.7 - (-0.2), abs=1e-9), (
        "theta1 + theta3 must equal 1.1 rad"
    )
    assert np.abs(robot.forward(sol.joints) - T).max() < 1e-12
    assert sol.inverse_condition == pytest.approx(0.0, abs=1e-9), (
        "a singular wrist is a singularity"
    )


def test_unreachable_stroke_names_limit_and_value(robot):
    q = robot.home_joints.copy()
    T = robot.forward(q)
    T[2, 3] += 0.12  # lift the tool 12 cm: legs past their 0.390 m joint limit
    with pytest.raises(UnreachableError) as info:
        robot.inverse(T)
    msg = str(info.value)
    assert isinstance(info.value, ValueError)
    assert "leg_a = 0.42 m above its upper limit 0.339222 m (drive counts: -350000 qc)" in msg
    assert "leg_c = 0.42 m above its upper limit 0.339222 m (drive counts: -350000 qc)" in msg
    assert {v.name for v in info.value.violations} >= {"leg_a", "leg_b", "leg_c"}
    # The paper's mechanism (joint limits alone) names the joint limit instead.
    with pytest.raises(UnreachableError) as info:
        robot.with_limits(drive_counts=False).inverse(T)
    assert "leg_a = 0.42 m above its upper limit 0.39 m (joint limit)" in str(info.value)


def _pose_of_leg_a(robot, leg_a):
    """tool0 at the home orientation, moved along y until leg_a is ``leg_a`` (bisection)."""
    home = robot.forward(robot.home_joints)
    mech = robot.with_limits(drive_counts=False)
    lo, hi = 0.0, 0.2
    for _ in range(60):
        T = home.copy()
        T[1, 3] += 0.5 * (lo + hi)
        if mech.inverse(T).joints[0] < leg_a:
            lo = 0.5 * (lo + hi)
        else:
            hi = 0.5 * (lo + hi)
    return T


def test_inverse_refuses_what_the_drives_refuse(robot):
    """A pose needing leg_a = 0.343 m: inside the 0.390 m joint limit, beyond the drive counts.

    leg_a's drive ends at -350000 qc = 0.242 + 350000 * 0.005 / (2000 * 9) = 0.339222 m.
    """
    T = _pose_of_leg_a(robot, 0.343)
    assert robot.with_limits(drive_counts=False).inverse(T).joints[0] == pytest.approx(0.343)
    with pytest.raises(UnreachableError) as info:
        robot.inverse(T)
    assert str(info.value) == (
        "pose outside the robot's limits: "
        "leg_a = 0.343 m above its upper limit 0.339222 m (drive counts: -350000 qc)"
    )
    (v,) = info.value.violations
    assert (v.name, v.source) == ("leg_a", "drive counts: -350000 qc")
    # The batch inverse refuses the same pose, and accepts it for the mechanism.
    _, ok = robot.inverse_many(T[None], 0.0)
    _, ok_mech = robot.with_limits(drive_counts=False).inverse_many(T[None], 0.0)
    assert not ok[0] and ok_mech[0]


def test_inverse_refuses_wrist_2_beyond_its_drive_counts(robot):
    # wrist_2 = 0.038 rad: inside its 0.10 rad joint limit, beyond its drive's upper count
    # limit 2000 qc = 2000 * 2 pi / (16384 * 100) = 0.0076699 rad.
    q = np.array([*robot.home_joints[:3], 0.3, 0.038, 0.2, 0.0])
    T = robot.forward(q)
    assert np.allclose(robot.with_limits(drive_counts=False).inverse(T, seed=q).joints, q)
    with pytest.raises(UnreachableError) as info:
        robot.inverse(T, seed=q)
    assert "wrist_2 = 0.038 rad above its upper limit 0.0076699 rad (drive counts: 2000 qc)" in (
        str(info.value)
    )


def test_unreachable_wrist_and_tool_roll_named(robot):
    q = np.array([*robot.home_joints[:3], 0.0, -0.5, 2.5, 0.0])  # wrist_3 beyond 2.0 rad
    T = robot.forward(q)
    with pytest.raises(
        UnreachableError, match=r"wrist_3 = 2\.5 rad above its upper limit 2 rad \(joint limit\)"
    ):
        robot.inverse(T, seed=q)
    with pytest.raises(UnreachableError, match="tool_roll = 3.5 rad above its upper limit"):
        robot.inverse(robot.forward(robot.home_joints), tool_roll=3.5)


def test_unreachable_far_pose(robot):
    T = np.eye(4)
    T[:3, 3] = (3.0, 0.0, 0.0)
    with pytest.raises(UnreachableError):
        robot.inverse(T)


def test_passive_limit_violation_reported(robot):
    # Tilt the platform to alpha = 2.35 rad: legs A and C beyond gamma_x = 40 deg.
    legs = robot.exechon.leg_lengths(2.35, 0.0, 0.30)
    q = np.array([*legs, 0.0, -0.5, 0.0, 0.0])
    T = robot.frames(q, platform=(2.35, 0.0, 0.30))["tool0"]
    with pytest.raises(UnreachableError, match="leg_a gamma_x"):
        robot.inverse(T)


@pytest.mark.parametrize("mode", WORKING_MODES)
def test_working_modes_through_inverse(robot, mode):
    """Every mode reproduces the pose when limits allow; others report the violated limits."""
    T = robot.forward(robot.home_joints)
    if mode == (1, 1):
        assert np.allclose(
            robot.inverse(T, working_mode=mode).joints, robot.home_joints, atol=1e-12
        )
    else:
        with pytest.raises(UnreachableError) as info:
            robot.inverse(T, working_mode=mode)
        assert info.value.violations, "the message must name the limits violated in that mode"


def test_invalid_working_mode(robot):
    with pytest.raises(ValueError, match="working_mode"):
        robot.inverse(robot.forward(robot.home_joints), working_mode=(2, 1))


@pytest.mark.parametrize(
    "bad, match",
    [
        (np.full((4, 4), np.nan), "non-finite"),
        (np.eye(3), "4x4"),
        (np.diag([2.0, 1.0, 1.0, 1.0]), "orthonormal"),
        (np.diag([-1.0, 1.0, 1.0, 1.0]), "orthonormal"),
        (np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [1, 0, 0, 1]], float), "bottom row"),
    ],
)
def test_invalid_pose_rejected(robot, bad, match):
    with pytest.raises(InvalidPoseError, match=match):
        robot.inverse(bad)


def test_invalid_joints_rejected(robot):
    with pytest.raises(InvalidJointsError, match="7 joints"):
        robot.forward([0.3, 0.3])
    with pytest.raises(InvalidJointsError, match="wrist_2=nan"):
        robot.forward([0.3, 0.31, 0.3, 0.0, math.nan, 0.0, 0.0])
    with pytest.raises(InvalidJointsError):
        robot.inverse(robot.forward(robot.home_joints), seed=[0.0] * 6)
    with pytest.raises(InvalidJointsError, match="tool_roll"):
        robot.inverse(robot.forward(robot.home_joints), tool_roll=math.inf)


def test_forward_with_impossible_leg_lengths_raises(robot):
    with pytest.raises(ForwardKinematicsError):
        robot.forward([0.10, 0.30, 0.60, 0.0, 0.0, 0.0, 0.0])


def test_choose_tool_roll_maximises_margin(robot):
    q = np.array([*robot.exechon.leg_lengths(1.75, 0.2, 0.33), 0.6, -0.6, -0.4, 0.9])
    T = robot.forward(q)
    sol = robot.inverse(T, tool_roll=None, seed=q)
    assert robot.lower[6] <= sol.joints[6] <= robot.upper[6]
    assert np.abs(robot.forward(sol.joints) - T).max() < 1e-9
    margin = robot._margin(sol.joints)
    # No sampled tool_roll does better than the chosen one.
    for roll in np.linspace(-math.pi, math.pi, 721):
        try:
            other = robot.inverse(T, tool_roll=roll, seed=q)
        except UnreachableError:
            continue
        assert robot._margin(other.joints) <= margin + 1e-6
    assert margin > robot._margin(q)


def test_choose_tool_roll_unreachable_names_limits(robot):
    T = robot.forward(robot.home_joints)
    T[2, 3] += 0.4
    with pytest.raises(UnreachableError, match="no tool_roll"):
        robot.inverse(T, tool_roll=None)


def test_inverse_many_matches_inverse(robot):
    Q = random_joints_inside_limits(robot, 500, seed=14)
    Ts = np.array([robot.forward(q) for q in Q])
    joints, ok = robot.inverse_many(Ts, Q[:, 6], seed=Q)
    assert ok.all()
    assert np.abs(joints - Q).max() < 1e-9
    joints0, ok0 = robot.inverse_many(Ts, Q[:, 6])
    for n in range(0, 500, 25):
        assert np.allclose(joints0[n], robot.inverse(Ts[n], tool_roll=Q[n, 6]).joints, atol=1e-12)


def test_inverse_many_flags_bad_rows(robot):
    T = robot.forward(robot.home_joints)
    far = T.copy()
    far[2, 3] += 0.12
    nan = T.copy()
    nan[0, 0] = np.nan
    skew = T.copy()
    skew[:3, :3] *= 1.1
    joints, ok = robot.inverse_many(np.stack([T, far, nan, skew]), [0.0, 0.0, 0.0, 0.0])
    assert ok.tolist() == [True, False, False, False]
    assert np.allclose(joints[0], robot.home_joints)
    joints, ok = robot.inverse_many(np.stack([T, T]), [0.0, 3.5])
    assert ok.tolist() == [True, False], "tool_roll outside its limits must fail"


def test_experiment_line_of_section9_is_inside_all_limits(robot):
    """E_home +- 0.1 m along j_b at constant orientation: every point inside all limits."""
    E = robot.forward(robot.home_joints)
    Ts = np.repeat(E[None], 201, axis=0)
    Ts[:, 1, 3] += np.linspace(-0.1, 0.1, 201)
    joints, ok = robot.inverse_many(Ts, np.zeros(201))
    assert ok.all()
    for n in (0, 100, 200):
        assert not robot.check_limits(joints[n])

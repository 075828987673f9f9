"""The Exechon module against the kinematic contract (conventions §3, §4, §5, §7).

Each test names the equation it checks; a failure points at that equation.
"""

import math

import numpy as np
import pytest

from hybrid_kinematics import WORKING_MODES, ForwardKinematicsError, UnreachableError, load_robot
from hybrid_kinematics.workspace import platform_workspace

ROBOT = load_robot()
#: The paper's mechanism: strokes are the joint limits of robot.yaml (0.240..0.390 m).
EX = ROBOT.with_limits(drive_counts=False).exechon


def random_platforms(n, seed=0):
    """Platform parameters spread over (and beyond) the reachable set."""
    rng = np.random.default_rng(seed)
    return np.column_stack(
        [rng.uniform(1.0, 2.3, n), rng.uniform(-0.65, 0.65, n), rng.uniform(0.22, 0.41, n)]
    )


def test_eq6_platform_axes_are_a_right_handed_orthonormal_frame():
    for alpha, beta, h in random_platforms(500):
        R = EX.platform_frame(alpha, beta, h)[:3, :3]
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-14), "Eq. 6: i, j, k not orthonormal"
        assert np.allclose(np.cross(R[:, 0], R[:, 1]), R[:, 2], atol=1e-14), "Eq. 6: k != i x j"


def test_eq6_home_platform_is_base_frame_lifted_by_h():
    T = EX.platform_frame(math.pi / 2, 0.0, 0.30)
    assert np.allclose(T[:3, :3], np.eye(3), atol=1e-15)
    assert np.allclose(T[:3, 3], [0.0, 0.0, 0.30], atol=1e-15)


def leg_vectors(alpha, beta, h):
    """(3, 3): row L = platform joint point - base joint point of leg L (A, B, C)."""
    return np.array(EX.platform_points(alpha, beta, h)) - np.array(EX.base_points())


def test_eq7_8_leg_lengths_equal_point_distances():
    """q_A, q_B, q_C of Eq. 7-8 (with t2 = d_b c_a c_b + h) are the joint point distances.

    |P4A - P1A|, |P5B - P1B|, |P4C - P1C|.
    """
    worst = 0.0
    for alpha, beta, h in random_platforms(3000, seed=1):
        q = np.array(EX.leg_lengths(alpha, beta, h))
        worst = max(worst, np.abs(q - np.linalg.norm(leg_vectors(alpha, beta, h), axis=1)).max())
    assert worst < 1e-14, f"Eq. 7-8 leg lengths differ from the point distances by {worst:.3g} m"


def test_eq7_8_home_leg_lengths():
    qa, qb, qc = EX.leg_lengths(math.pi / 2, 0.0, 0.30)
    assert qa == pytest.approx(0.30, abs=1e-15) and qc == pytest.approx(0.30, abs=1e-15)
    assert qb == pytest.approx(math.hypot(0.18 - 0.086, 0.30), abs=1e-15)


def test_loop_constraints_legs_a_c_in_plane_and_leg_b_perpendicular_to_j():
    """Legs A and C lie in the plane of normal i; leg B is perpendicular to j.

    (j is leg B's revolute axis.)
    """
    for alpha, beta, h in random_platforms(2000, seed=2):
        T = EX.platform_frame(alpha, beta, h)
        i, j = T[:3, 0], T[:3, 1]
        V = leg_vectors(alpha, beta, h)
        assert abs(V[0] @ i) < 1e-15 and abs(V[2] @ i) < 1e-15, "legs A/C left the plane pi_alpha"
        assert abs(V[1] @ j) < 1e-15, "leg B is not perpendicular to j"
        # The base joints of A and C lie on j_b, leg B's on i_b.
        assert EX.base_points()[0][0] == 0.0 and EX.base_points()[1][1] == 0.0


@pytest.mark.parametrize("mode", WORKING_MODES)
def test_eq1_5_inverse_from_wrist_centre_in_each_working_mode(mode):
    """Eq. 1-5 invert S = P + h_x i + h_z k.

    With t0^2 = S_x^2 + S_z^2 and s_a = (S_z r + h_x S_x)/t0^2.
    """
    rng = np.random.default_rng(3)
    hits = 0
    for alpha, beta, h in random_platforms(2000, seed=4):
        S = EX.wrist_centre(alpha, beta, h)
        sol = EX.inverse(S, mode)
        assert np.allclose(EX.wrist_centre(*sol), S, atol=1e-13), (
            f"Eq. 1-5, mode {mode}: S not reproduced"
        )
        assert EX.working_mode_of(*sol) == mode, f"Eq. 1-5: solution is not of mode {mode}"
        if EX.working_mode_of(alpha, beta, h) == mode:
            hits += 1
            assert np.allclose(sol, (alpha, beta, h), atol=1e-12), (
                "Eq. 1-5 did not return the generating pose"
            )
    if mode == (1, 1):
        assert hits == 2000, "every sampled platform should be of the prototype's mode (+1, +1)"
    del rng


def test_eq1_5_corrected_s_alpha_with_nonzero_h_x():
    """s_a = (S_z r + h_x S_x) / t0^2 (the paper prints h_x S_z): visible only when h_x != 0."""
    import dataclasses

    from hybrid_kinematics import ExechonModule

    g = dataclasses.replace(ROBOT.geometry, h_x=0.04)
    ex = ExechonModule(g, ROBOT.joint_limits[:3], ROBOT.description.passive_limits)
    worst_printed = 0.0
    for alpha, beta, h in random_platforms(500, seed=7):
        S = ex.wrist_centre(alpha, beta, h)
        assert np.allclose(ex.inverse(S), (alpha, beta, h), atol=1e-12), "Eq. 1-5 with h_x != 0"
        t0sq = S[0] ** 2 + S[2] ** 2
        r = math.sqrt(t0sq - g.h_x**2)
        printed = (S[2] * r + g.h_x * S[2]) / t0sq
        worst_printed = max(worst_printed, abs(printed - math.sin(alpha)))
    assert worst_printed > 1e-3, (
        "the printed s_alpha should be measurably wrong, else this test proves nothing"
    )


def test_eq1_5_four_modes_give_four_distinct_platforms():
    S = EX.wrist_centre(1.7, 0.2, 0.3)
    sols = [EX.inverse(S, m) for m in WORKING_MODES]
    for a in range(4):
        for b in range(a + 1, 4):
            assert max(abs(x - y) for x, y in zip(sols[a], sols[b])) > 1e-3


def test_eq1_5_point_on_axis_is_unreachable():
    with pytest.raises(UnreachableError, match="out of reach"):
        EX.inverse((0.0, 0.1, 0.0))


def test_forward_converges_to_1e_12_from_home_seed():
    worst = 0.0
    for alpha, beta, h in random_platforms(2000, seed=5):
        q = EX.leg_lengths(alpha, beta, h)
        sol = EX.forward(q)
        worst = max(worst, np.abs(np.array(EX.leg_lengths(*sol)) - q).max())
        assert np.allclose(sol, (alpha, beta, h), atol=1e-9)
    assert worst <= 1e-12, f"forward kinematics residual {worst:.3g} m > 1e-12 m"


def test_forward_from_explicit_seed():
    q = EX.leg_lengths(1.9, -0.3, 0.35)
    sol = EX.forward(q, seed=(1.8, -0.2, 0.33))
    assert np.allclose(sol, (1.9, -0.3, 0.35), atol=1e-10)


def test_forward_reports_non_convergence():
    # Legs A and C cannot differ by more than |d_c - d_a| + |p_c - p_a| in an assembly.
    with pytest.raises(ForwardKinematicsError, match="did not converge") as info:
        EX.forward((0.10, 0.30, 0.60))
    assert info.value.residual > 1e-6
    assert info.value.leg_lengths == (0.10, 0.30, 0.60)


def test_forward_all_lists_every_solution_in_univocal_ranges():
    q = EX.leg_lengths(1.8, 0.25, 0.32)
    sols = EX.forward_all(q)
    assert any(np.allclose(s, (1.8, 0.25, 0.32), atol=1e-9) for s in sols)
    for s in sols:
        assert np.abs(np.array(EX.leg_lengths(*s)) - q).max() <= 1e-12
        assert 0 < s.alpha < math.pi and -math.pi / 2 < s.beta < math.pi / 2 and s.h > 0
    # distinct
    for a in range(len(sols)):
        for b in range(a + 1, len(sols)):
            assert max(abs(x - y) for x, y in zip(sols[a], sols[b])) > 1e-7


def test_eq22_23_passive_angles_definition():
    alpha, beta, h = 1.7, 0.3, 0.31
    V = leg_vectors(alpha, beta, h)
    ang = EX.passive_angles(alpha, beta, h)
    for L in range(3):
        assert ang.gamma_x[L] == pytest.approx(math.atan2(V[L, 0], V[L, 2]), abs=1e-15)
        assert ang.gamma_y[L] == pytest.approx(math.atan2(V[L, 1], V[L, 2]), abs=1e-15)
    # Legs A and C lie in pi_alpha, so their gamma_x is alpha - pi/2.
    assert ang.gamma_x[0] == pytest.approx(alpha - math.pi / 2, abs=1e-14)
    # The leg vectors behind the angles are the joint points' differences everywhere.
    worst = 0.0
    for alpha, beta, h in random_platforms(3000, seed=1):
        V = leg_vectors(alpha, beta, h)
        ang = EX.passive_angles(alpha, beta, h)
        worst = max(
            worst,
            np.abs(np.array(ang.gamma_x) - np.arctan2(V[:, 0], V[:, 2])).max(),
            np.abs(np.array(ang.gamma_y) - np.arctan2(V[:, 1], V[:, 2])).max(),
        )
    assert worst < 1e-14, f"passive angles differ from the joint points' by {worst:.3g} rad"


def test_eq22_23_passive_limit_violation_named_with_value():
    # alpha = 2.4 rad puts gamma_x of legs A and C at 47.5 deg > 40 deg.
    violations = EX.check_limits((2.4, 0.0, 0.30))
    names = [v.name for v in violations]
    assert "leg_a gamma_x" in names and "leg_c gamma_x" in names
    text = str(next(v for v in violations if v.name == "leg_a gamma_x"))
    assert "0.829 rad (47.5 deg) > 0.698 rad (40.0 deg)" in text


def test_stroke_violation_message_format():
    violations = EX.check_limits((math.pi / 2, 0.0, 0.40))
    texts = [str(v) for v in violations]
    assert "leg_a = 0.4 m above its upper limit 0.39 m (joint limit)" in texts
    assert "leg_c = 0.4 m above its upper limit 0.39 m (joint limit)" in texts
    assert violations[0].excess == pytest.approx(0.40 - 0.39, abs=1e-12)
    assert violations[0].source == "joint limit"


def test_robot_strokes_end_at_the_drive_count_limits():
    # The robot's own module (effective limits): legs A and C end at 0.339222 m, where the
    # drives' count limit -350000 qc is (0.242 + 350000 * 0.005 / 18000); leg_b (0.352 m
    # here) at 0.340722 m (its zero is 0.2435 m).
    violations = ROBOT.exechon.check_limits((math.pi / 2, 0.0, 0.34))
    assert [v.name for v in violations] == ["leg_a", "leg_b", "leg_c"]
    assert violations[1].bound == pytest.approx(0.2435 + 350000 * 0.005 / 18000, abs=1e-15)
    assert str(violations[0]) == (
        "leg_a = 0.34 m above its upper limit 0.339222 m (drive counts: -350000 qc)"
    )
    assert violations[0].source == "drive counts: -350000 qc"
    assert violations[0].bound == pytest.approx(0.242 + 350000 * 0.005 / 18000, abs=1e-15)


def test_batch_functions_match_scalar():
    P = random_platforms(300, seed=6)
    legs = EX.leg_lengths_batch(P)
    ok = EX.within_limits_batch(P, legs)
    for n, p in enumerate(P):
        assert np.allclose(legs[n], EX.leg_lengths(*p), atol=1e-15)
        assert ok[n] == (not EX.check_limits(p)), f"batch and scalar limit checks disagree at {p}"
    S = np.array([EX.wrist_centre(*p) for p in P])
    sol, valid = EX.inverse_batch(S)
    assert valid.all() and np.allclose(sol, P, atol=1e-12)


def test_section7_reachable_ranges_of_the_prototype():
    """Strokes + passive limits + OP_z >= 0 give the reachable ranges of §7.

    alpha ~[1.05, 2.26], beta ~[-0.61, 0.61], h ~[0.241, 0.388].
    """
    ws = platform_workspace(EX, samples_per_axis=70)
    b = ws.bounds
    assert b["alpha"][0] == pytest.approx(1.05, abs=0.03) and b["alpha"][1] == pytest.approx(
        2.26, abs=0.03
    )
    assert b["beta"][0] == pytest.approx(-0.61, abs=0.03) and b["beta"][1] == pytest.approx(
        0.61, abs=0.03
    )
    assert b["h"][0] == pytest.approx(0.241, abs=0.005) and b["h"][1] == pytest.approx(
        0.388, abs=0.005
    )

"""Reachable workspace: margins, the two methods, their agreement, membership, convergence.

Resolutions are coarse (5-20 mm) so that most tests take seconds; one test runs both methods
at the default 2 mm (about 20 s); docs/workspace.md has the figures at 2 mm.
"""

import math

import numpy as np
import pytest

from hybrid_kinematics.workspace import (
    EmptyWorkspaceError,
    ReachabilityGrid,
    WorkspaceSpec,
    _PointModel,
    compare,
    constraint_margins,
    grid_workspace,
    point_jacobian_det,
    reachable,
    sample_workspace,
    spec_for,
)
from hybrid_kinematics.workspace_limits import (
    BOX_ALPHA,
    BOX_BETA,
    CONSTRAINT_SETS,
    COUNTS_SUFFIX,
    MECHANISM_SETS,
    constraint_set,
    min_margin,
)
from hybrid_kinematics.workspace_mesh import enclosed_volume

#: Test resolution of the S set (m).
RES = 0.008
#: Agreement of the two methods required at the test resolution: the volumes within
#: 0.5 % and the boundaries within 1.5 steps (measured at 8 mm: -0.03 %, 7.3 mm; at 2 mm:
#: -0.003 %, 1.7 mm; docs/workspace.md).
VOLUME_TOLERANCE_PERCENT = 0.5
HAUSDORFF_STEPS = 1.5
#: Method 1's boundary comes from smoothed occupancies, which round the set's thin edges
#: off: its mesh volume is ~1 % low at 8 mm (0.1 % at 2 mm).
MESH_VOLUME_TOLERANCE_PERCENT = 2.0
#: The S volume under strokes+passive from method 1 at 2 mm: 16.4400 l, its twice-the-step
#: estimate differing by 0.0025 l (1 mm: 16.4390 l; method 2 at 2 mm: 16.4394 l).
S_VOLUME_REFERENCE_L = 16.4400


@pytest.fixture(scope="module")
def s_results(robot):
    spec = WorkspaceSpec("S", "strokes+passive")
    return sample_workspace(robot, spec, RES), grid_workspace(robot, spec, RES)


def _random_platforms(n, seed):
    rng = np.random.default_rng(seed)
    a = rng.uniform(-math.pi, math.pi, n)
    b = rng.uniform(-math.pi, math.pi, n)
    h = rng.uniform(-0.6, 0.6, n)
    half = n // 2  # half of them near the reachable set
    a[:half] = rng.uniform(0.9, 2.4, half)
    b[:half] = rng.uniform(-0.8, 0.8, half)
    h[:half] = rng.uniform(0.2, 0.42, half)
    return a, b, h


@pytest.mark.parametrize("constraints", ["strokes+passive", "strokes+passive+counts"])
def test_margins_equal_the_robots_limit_checks(robot, constraints):
    cs = constraint_set(constraints)
    ex = _PointModel(robot, WorkspaceSpec("S", constraints)).exechon
    # The paper's set has the joint limits' strokes, +counts the drives' (the robot's own).
    assert ex.stroke_upper == (
        tuple(robot.upper[:3]) if cs.counts else robot.description.limits.upper[:3]
    )
    a, b, h = _random_platforms(200_000, 1)
    P = np.stack([a, b, h], axis=1)
    m = min_margin(ex, cs, a, b, h, robot.characteristic_length)
    ref = ex.within_limits_batch(P, ex.leg_lengths_batch(P)) & ex.in_working_mode_batch(P)
    assert np.count_nonzero(ref) > (5_000 if cs.counts else 20_000)  # 8847 and 28k inside
    assert np.array_equal(m >= 0.0, ref)


@pytest.mark.parametrize("point", ["P", "S", "tool0"])
@pytest.mark.parametrize("constraints", CONSTRAINT_SETS)
def test_closed_form_h_intervals_equal_the_margins(robot, point, constraints):
    model = _PointModel(robot, WorkspaceSpec(point, constraints))
    a, b, h = _random_platforms(100_000, 2)
    lower, upper, ex_lo, ex_hi = model.h_intervals(a, b)
    inside = (h >= lower) & (h <= upper) & ~np.any((h > ex_lo) & (h < ex_hi), axis=0)
    ref = model.sample_margin(a, b, h) >= 0.0
    assert np.count_nonzero(ref) > (1_000 if model.cs.counts else 5_000)
    assert np.array_equal(inside, ref)


def test_point_jacobian_det_matches_finite_differences(robot):
    rng = np.random.default_rng(3)
    a, b, h = rng.uniform(1.0, 2.2, 50), rng.uniform(-0.6, 0.6, 50), rng.uniform(0.25, 0.38, 50)
    for offsets in ((0.0, 0.0), (0.0, 0.09), (0.04, 0.09)):
        _, det = point_jacobian_det(robot.exechon, offsets, a, b, h)
        eps = 1e-6
        cols = []
        for n in range(3):
            args_p, args_m = [a, b, h], [a, b, h]
            args_p[n], args_m[n] = args_p[n] + eps, args_m[n] - eps
            Xp, _ = point_jacobian_det(robot.exechon, offsets, *args_p)
            Xm, _ = point_jacobian_det(robot.exechon, offsets, *args_m)
            cols.append((Xp - Xm) / (2 * eps))
        ref = np.linalg.det(np.stack(cols, axis=2))
        np.testing.assert_allclose(det, ref, rtol=1e-6, atol=1e-12)


@pytest.mark.parametrize("drive_counts", [False, True])
def test_reachable_matches_the_robots_inverse_kinematics(robot, drive_counts):
    # tool0 at the home orientation and tool_roll 0: the set is exactly where inverse_many
    # answers ok: the paper's mechanism's under strokes+passive, the robot's own (the joint
    # limits cut to the drives' count limits) under strokes+passive+counts.
    E = robot.forward(robot.home_joints)
    rng = np.random.default_rng(4)
    pts = E[:3, 3] + rng.uniform(-0.25, 0.25, (20_000, 3))
    Ts = np.repeat(E[None], len(pts), axis=0)
    Ts[:, :3, 3] = pts
    _, ok = robot.with_limits(drive_counts).inverse_many(Ts, 0.0)
    constraints = "strokes+passive+counts" if drive_counts else "strokes+passive"
    got = robot.reachable(pts, point="tool0", constraints=constraints)
    assert 0.02 < ok.mean() < 0.9
    assert np.array_equal(got, ok)


def test_known_points_inside_and_outside(robot):
    home = robot.frames(robot.home_joints, platform=robot.home_platform)
    S, P, E = (home[k][:3, 3] for k in ("wrist_center", "platform", "tool0"))
    assert robot.reachable(S, point="S")[0]
    assert robot.reachable(P, point="P")[0]
    assert robot.reachable(E, point="tool0")[0]
    far = np.array([[0.0, 0.0, 1.5], [0.0, 0.0, -0.3], [0.6, 0.0, 0.4], [np.nan, 0.0, 0.4]])
    assert not np.any(robot.reachable(far, point="S"))
    # The home S is above the lowest h: 2 cm lower still inside, 25 cm lower not.
    assert robot.reachable(S - [0.0, 0.0, 0.02], point="S")[0]
    assert not robot.reachable(S - [0.0, 0.0, 0.25], point="S")[0]


def test_adding_constraints_never_grows_the_set(robot):
    rng = np.random.default_rng(5)
    pts = np.array([0.05, 0.0, 0.38]) + rng.uniform(-0.35, 0.35, (50_000, 3))
    for point in ("P", "S", "tool0"):
        sets = {cs: reachable(robot, pts, WorkspaceSpec(point, cs)) for cs in CONSTRAINT_SETS}
        for wide, narrow in zip(MECHANISM_SETS, MECHANISM_SETS[1:]):
            for suffix in ("", COUNTS_SUFFIX):
                assert np.count_nonzero(sets[narrow + suffix]) > 0
                assert not np.any(sets[narrow + suffix] & ~sets[wide + suffix])
                assert np.count_nonzero(sets[narrow + suffix]) < np.count_nonzero(
                    sets[wide + suffix]
                )
        for name in MECHANISM_SETS:  # the drives' count limits cut every set
            assert not np.any(sets[name + COUNTS_SUFFIX] & ~sets[name])
            assert np.count_nonzero(sets[name + COUNTS_SUFFIX]) < np.count_nonzero(sets[name])
    volumes = [
        sample_workspace(robot, WorkspaceSpec("S", cs), 0.012).volume_l for cs in MECHANISM_SETS
    ]
    assert volumes[0] > volumes[1] > volumes[2] > 0.0


def test_methods_agree_within_the_stated_tolerance(s_results):
    sampling, grid = s_results
    a = compare(sampling, grid)
    assert abs(a.volume_difference_percent) < VOLUME_TOLERANCE_PERCENT
    assert abs(a.mesh_volume_difference_percent) < MESH_VOLUME_TOLERANCE_PERCENT
    assert a.distances.hausdorff < HAUSDORFF_STEPS * RES
    for res in s_results:
        assert abs(res.volume_l - S_VOLUME_REFERENCE_L) / S_VOLUME_REFERENCE_L < 0.005
        assert abs(res.mesh_volume_l - S_VOLUME_REFERENCE_L) / S_VOLUME_REFERENCE_L < 0.02
        assert res.mesh_volume_l == pytest.approx(1e3 * enclosed_volume(res.mesh))
    # Same ranges and extents to a sampling step.
    for name in ("alpha_range", "beta_range"):
        np.testing.assert_allclose(getattr(sampling, name), getattr(grid, name), atol=0.01)
    np.testing.assert_allclose(sampling.h_range, grid.h_range, atol=0.002)
    np.testing.assert_allclose(sampling.extents_m, grid.extents_m, atol=RES)


@pytest.mark.parametrize(
    "point, constraints", [("P", "strokes+passive"), ("tool0", "strokes+passive+box")]
)
def test_methods_agree_for_p_and_tool0(robot, point, constraints):
    spec = WorkspaceSpec(point, constraints)
    s, g = sample_workspace(robot, spec, 0.01), grid_workspace(robot, spec, 0.01)
    a = compare(s, g)
    assert abs(a.volume_difference_percent) < 1.0
    assert a.distances.hausdorff < 3 * 0.01


def test_paper_parameter_ranges(s_results):
    sampling, _ = s_results
    # Conventions §7: roughly alpha [1.05, 2.26], beta [-0.61, 0.61], h [0.241, 0.388].
    assert sampling.alpha_range[0] == pytest.approx(1.05, abs=0.01)
    assert sampling.alpha_range[1] == pytest.approx(2.26, abs=0.015)
    assert sampling.beta_range[1] == pytest.approx(0.61, abs=0.015)
    assert sampling.beta_range[0] == pytest.approx(-sampling.beta_range[1], abs=1e-9)
    assert sampling.h_range[0] == pytest.approx(0.240, abs=0.002)
    assert sampling.h_range[1] == pytest.approx(0.390, abs=0.002)


def test_volume_converges_as_the_resolution_refines(robot):
    spec = WorkspaceSpec("S", "strokes+passive")
    errors = []
    for res in (0.02, 0.01, 0.005):
        r = sample_workspace(robot, spec, res)
        errors.append(abs(r.volume_l - S_VOLUME_REFERENCE_L))
        # Within three times the error estimate, or 0.05 %.
        assert errors[-1] < 3 * r.volume_error_l + 5e-4 * S_VOLUME_REFERENCE_L
    assert errors[-1] < errors[0]
    assert errors[-1] / S_VOLUME_REFERENCE_L < 5e-4


def test_reachability_grid_error_bound(robot, s_results):
    spec = WorkspaceSpec("S", "strokes+passive")
    step = 0.01
    grid = ReachabilityGrid.build(robot, spec, step)
    assert grid.error_bound_m == pytest.approx(math.sqrt(3) / 2 * step)
    # Points around the boundary: every disagreement with the exact answer lies within the
    # bound of the boundary (measured against the 8 mm method-2 mesh, whose vertices lie
    # within a fraction of its step of the true boundary).
    from scipy.spatial import cKDTree

    mesh = s_results[1].mesh
    rng = np.random.default_rng(6)
    pts = mesh.vertices[rng.integers(0, len(mesh.vertices), 20_000)]
    pts = pts + rng.normal(0.0, 0.01, pts.shape)
    exact = reachable(robot, pts, spec)
    fast = grid.contains(pts)
    wrong = fast != exact
    assert 0 < np.count_nonzero(wrong) < 0.2 * len(pts)
    # Each wrong point is within the bound of the true boundary: its nearest node is within
    # sqrt(3)/2 step, and that node's exact answer is the other one, so the segment between
    # them crosses the boundary; the crossing is found by bisection of the exact test to
    # 1e-7 m (the only margin).
    p = pts[wrong]
    node = grid.origin + grid.step * np.rint((p - grid.origin) / grid.step)
    assert np.all(np.linalg.norm(node - p, axis=1) <= grid.error_bound_m + 1e-12)
    side = exact[wrong]
    assert not np.any(reachable(robot, node, spec) == side)
    lo, hi = np.zeros(len(p)), np.ones(len(p))
    for _ in range(24):  # 2^-24 of at most 7 mm: < 1e-9 m
        mid = 0.5 * (lo + hi)
        same = reachable(robot, p + mid[:, None] * (node - p), spec) == side
        lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
    crossing = np.linalg.norm(hi[:, None] * (node - p), axis=1)
    assert crossing.max() <= grid.error_bound_m + 1e-7
    # Far from the boundary, no disagreement at all. Farther than the bound from the 8 mm
    # mesh's vertices plus half a step: the vertices lie within about half a step of the true
    # boundary (a filter: a larger margin only keeps fewer points).
    far_pts = pts[cKDTree(mesh.vertices).query(pts)[0] > grid.error_bound_m + 0.5 * RES]
    assert np.array_equal(grid.contains(far_pts), reachable(robot, far_pts, spec))
    # The robot's fast variant builds and keeps one such grid.
    got = robot.reachable(far_pts, point="S", fast=True, resolution=step)
    assert np.array_equal(got, reachable(robot, far_pts, spec))
    assert ReachabilityGrid.from_result(s_results[1]).contains(far_pts).shape == (len(far_pts),)
    with pytest.raises(ValueError, match="method-2"):
        ReachabilityGrid.from_result(s_results[0])


def test_constraint_margins_name_each_limit(robot):
    home = robot.frames(robot.home_joints, platform=robot.home_platform)
    S = home["wrist_center"][:3, 3]
    m = constraint_margins(robot, [S, S + [0.0, 0.0, 0.3]], WorkspaceSpec("S", "strokes+passive"))
    assert m["alpha"][0] == pytest.approx(math.pi / 2)
    assert m["leg_a stroke upper"][0] == pytest.approx(0.09 + 1e-12)
    assert m["leg_a stroke upper"][1] < 0.0  # 30 cm higher: legs too long
    assert min(v[0] for k, v in m.items() if k not in ("alpha", "beta", "h")) > 0.0


def test_bad_arguments(robot):
    with pytest.raises(ValueError, match="unknown point"):
        WorkspaceSpec("Q")
    with pytest.raises(ValueError, match="unknown constraint set"):
        WorkspaceSpec("S", "strokes+box")
    with pytest.raises(ValueError, match="not a rotation"):
        spec_for("tool0", tool_rotation=np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        robot.reachable(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="resolution"):
        sample_workspace(robot, WorkspaceSpec(), 0.0)
    with pytest.raises(EmptyWorkspaceError, match="tool_roll"):
        robot.reachable([0.0, 0.0, 0.5], point="tool0", tool_roll=4.0)


@pytest.mark.parametrize("point", ["S", "P"])
def test_box_bounds_are_applied_at_their_values(robot, point):
    # The box of Fig. 6b: alpha in [pi/3, 2 pi/3] = [1.0472, 2.0944] rad, beta in
    # [-pi/6, pi/6] = [-0.5236, 0.5236] rad, on the univocal (alpha, beta) of the
    # conventions (alpha about j_b, beta about i). Poses 1e-4 rad inside and outside each
    # bound (a margin of 3e-5 m at L = 0.3 m, far above the 1e-12 slack), at the h where the
    # strokes+passive margin is largest, mapped to the point and classified by the exact
    # membership test.
    assert BOX_ALPHA == pytest.approx((1.0472, 2.0944), abs=5e-5)
    assert BOX_BETA == pytest.approx((-0.5236, 0.5236), abs=5e-5)
    eps = 1e-4
    cases = []  # (alpha, beta, inside the box); alpha None: the best alpha for that beta
    for bound, inward in ((BOX_ALPHA[0], 1.0), (BOX_ALPHA[1], -1.0)):
        cases += [(bound + inward * eps, 0.0, True), (bound - inward * eps, 0.0, False)]
    for bound, inward in ((BOX_BETA[0], 1.0), (BOX_BETA[1], -1.0)):
        cases += [(None, bound + inward * eps, True), (None, bound - inward * eps, False)]
    wide = _PointModel(robot, WorkspaceSpec(point, "strokes+passive"))
    box_spec = WorkspaceSpec(point, "strokes+passive+box")
    hs = np.arange(0.15, 0.45, 0.0005)
    pts, expected, alphas = [], [], []
    for alpha, beta, in_box in cases:
        a_try = np.linspace(1.2, 1.9, 71) if alpha is None else np.array([alpha])
        A, H = np.meshgrid(a_try, hs, indexing="ij")
        m = wide.sample_margin(A.ravel(), np.full(A.size, beta), H.ravel())
        best = int(np.argmax(m))
        a, h = float(A.ravel()[best]), float(H.ravel()[best])
        if abs(a - BOX_ALPHA[0]) > 2 * eps:
            # Clearly inside the set without the box, so that only the box decides.
            assert m.max() > 1e-3, (a, beta)
        else:
            # pi/3 is also legs A and C's gamma_x = alpha - pi/2 >= -30 deg: that margin,
            # rho sin(gamma_x - lo) with rho the leg's length in its plane, is about
            # +-eps rho there, the others larger.
            assert 0.0 < (1.0 if in_box else -1.0) * m.max() < eps, (a, beta)
        X, _ = wide.points(np.array([a]), np.array([beta]), np.array([h]))
        pts.append(X[0])
        expected.append(in_box)
        alphas.append(a)
    pts = np.array(pts)
    assert np.array_equal(reachable(robot, pts, box_spec), expected)
    assert np.array_equal(
        robot.reachable(pts, point=point, constraints=box_spec.constraints), expected
    )
    # Without the box the poses past 2 pi/3 and past +-pi/6 are inside.
    without = reachable(robot, pts, WorkspaceSpec(point, "strokes+passive"))
    assert np.array_equal(without, [a > BOX_ALPHA[0] for a in alphas])


def test_methods_agree_at_the_default_2_mm(robot):
    # The stated tolerance at the default step (both methods: about 21 s on the 2-core
    # machine; measured -0.003 % and 1.7 mm, docs/workspace.md).
    spec = WorkspaceSpec("S", "strokes+passive")
    s, g = sample_workspace(robot, spec, 0.002), grid_workspace(robot, spec, 0.002)
    a = compare(s, g)
    assert abs(a.volume_difference_percent) < VOLUME_TOLERANCE_PERCENT
    assert a.distances.hausdorff < HAUSDORFF_STEPS * 0.002

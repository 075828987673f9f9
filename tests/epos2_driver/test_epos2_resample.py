"""Resampling onto PVT knots and joint_trajectory_controller semantics, without a bus.

The pure parts: the knot grid, the trajectory's curve, derived velocities, the exact
resampling error (checked against dense sampling of the drive's own cubic), the planning of
a message (start state, time offsets, points in the past, no velocities, a single goal), the
stop ramp of an empty trajectory, and the vectorised validation's speed.
"""

import time

import numpy as np
import pytest
from epos2_helpers import HOME, smooth_move

from epos2_driver.errors import TrajectoryRejected
from epos2_driver.protocol.hermite import (
    HermiteSegment,
    cubic_range,
    power_coefficients,
    sample_pvt,
)
from epos2_driver.protocol.pvt import PvtPoint, decode_pvt, encode_pvt
from epos2_driver.resample import (
    HermiteCurve,
    deviation,
    knot_grid,
    spline_velocities,
)
from epos2_driver.trajectory_check import (
    TrajectoryCheckOptions,
    encode_records,
    validate_trajectory,
)
from epos2_driver.trajectory_plan import (
    ResampleTolerance,
    StartState,
    plan_stop,
    plan_trajectory,
)

CHECK = TrajectoryCheckOptions(check_acceleration_limits=True)
AMP = np.array((0.01, -0.01, 0.008, 0.2, 0.2, -0.3, 0.3))


@pytest.fixture
def home_counts(axes):
    return [a.position_to_counts(q) for a, q in zip(axes, HOME)]


@pytest.fixture
def rest(home_counts):
    return StartState.at_rest(home_counts)


def exact_home(axes):
    """HOME rounded to whole counts: where simulated drives started at HOME report they are."""
    return np.array([a.counts_to_position(a.position_to_counts(q)) for a, q in zip(axes, HOME)])


def cosine(t, duration, home, amp=AMP):
    phase = np.pi * np.asarray(t) / duration
    pos = home + amp * (1 - np.cos(phase))[:, None] / 2
    vel = amp * (np.pi / (2 * duration)) * np.sin(phase)[:, None]
    return pos, vel


def plan(axes, joint_limits, names, t, pos, vel, start, **kw):
    kw.setdefault("check", CHECK)
    return plan_trajectory(names, t, pos, vel, axes, joint_limits, start=start, **kw)


# ------------------------------------------------------------------ knot grid
def test_knots_are_the_points_when_those_lie_on_whole_ms():
    knots, anchors = knot_grid([0.0, 10.0, 20.0, 275.0])
    assert knots.tolist() == [0, 10, 20, 275] and anchors.tolist() == [0, 1, 2, 3]


def test_knots_are_the_nearest_whole_ms_and_the_last_is_rounded_up():
    knots, anchors = knot_grid([0.0, 10.4, 20.6, 30.2])
    assert knots.tolist() == [0, 10, 21, 31] and anchors.tolist() == [0, 1, 2, 3]
    # within 1 us of a whole ms a point lies on it
    assert knot_grid([0.0, 200.0000004])[0].tolist() == [0, 200]


def test_points_closer_than_5_ms_share_a_knot():
    knots, anchors = knot_grid([0.0, 0.3, 0.9, 1.2, 5.0])
    assert knots.tolist() == [0, 5] and anchors.tolist() == [0, 0, 1, 1, 1]
    knots, anchors = knot_grid([0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 13.0])
    assert knots.tolist() == [0, 6, 13] and anchors.tolist() == [0, 1, 1, 1, 2, 2, 2]
    # the last point keeps its knot and replaces the one before it when they are too close
    assert knot_grid([0.0, 10.0, 12.0])[0].tolist() == [0, 12]
    # whole-ms steps of 1 ms: every 5th point is a knot
    assert np.diff(knot_grid(np.arange(0.0, 101.0))[0]).tolist() == [5] * 20


def test_gaps_over_255_ms_are_split_into_equal_steps_of_at_most_100_ms():
    knots, anchors = knot_grid([0.0, 255.0, 1255.0, 1300.0])
    steps = np.diff(knots)
    assert knots[anchors].tolist() == [0, 255, 1255, 1300]
    assert steps[0] == 255 and steps[-1] == 45
    assert steps[1:-1].tolist() == [100] * 10
    knots, _ = knot_grid([0.0, 1001.0])
    assert np.diff(knots).max() <= 100 and knots[-1] == 1001 and len(knots) == 12


# ------------------------------------------------------------------ the curve
def test_the_curve_is_exact_at_its_points_and_held_after_the_end():
    t = np.array([0.0, 0.013, 0.2])
    p = np.array([[0.0, 1.0], [0.5, 2.0], [1.0, 3.0]])
    v = np.array([[0.0, 1.0], [3.0, 0.5], [0.0, 0.0]])
    curve = HermiteCurve(t, p, v)
    pos, vel = curve.evaluate(np.array([0.0, 0.013, 0.2, 0.5]))
    assert np.array_equal(pos[:3], p) and np.array_equal(vel[:3], v)
    assert np.array_equal(pos[3], p[-1]) and np.array_equal(vel[3], v[-1])


def test_spline_velocities_are_those_of_the_clamped_cubic_spline():
    from scipy.interpolate import CubicSpline

    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0, 2, 40))
    t[0] = 0.0
    p = np.column_stack((np.sin(3 * t), t**2))
    m = spline_velocities(t, p, first=[0.5, -1.0], last=[0.0, 0.0])
    ref = CubicSpline(t, p, bc_type=((1, [0.5, -1.0]), (1, [0.0, 0.0])))
    assert np.allclose(m, ref(t, 1), atol=1e-9)
    # a cubic polynomial with its own end slopes is reproduced exactly
    cubic = 2 * t**3 - t**2 + 0.5 * t
    slope = 6 * t**2 - 2 * t + 0.5
    m = spline_velocities(t, cubic[:, None], first=[slope[0]], last=[slope[-1]])
    assert np.allclose(m[:, 0], slope, atol=1e-9)


def test_deviation_is_exact_and_zero_for_the_same_curve():
    t = np.array([0.0, 0.01, 0.025, 0.04])
    p = np.array([[0.0], [0.2], [0.1], [0.3]])
    v = np.array([[0.0], [5.0], [-2.0], [0.0]])
    curve = HermiteCurve(t, p, v)
    assert deviation(curve, curve)[0][0] == 0.0
    other = HermiteCurve(np.array([0.0, 0.04]), p[[0, -1]], v[[0, -1]])
    err, at = deviation(curve, other)
    fine = np.linspace(0, 0.04, 40001)
    dense = np.abs(curve.evaluate(fine)[0] - other.evaluate(fine)[0]).max()
    assert err[0] == pytest.approx(dense, rel=1e-6) and 0 <= at[0] <= 0.04


def test_cubic_range_matches_the_segment_range():
    for p0, v0, p1, v1, T in [(0, 0, 10, 0, 10), (-1000, -10, 2500, 35, 17), (5, 3, 5, -3, 4)]:
        seg = HermiteSegment(p0, v0, p1, v1, T)
        lo, hi = cubic_range(power_coefficients(p0, v0, p1, v1, T), T)
        assert (float(lo), float(hi)) == pytest.approx(seg.position_range(), abs=1e-9)


def test_records_encoded_at_once_match_encode_pvt():
    counts = np.array([[0, -208800], [150, 2**31 - 1], [-(2**31), 5]])
    rpm = np.array([[0, -3780], [900, 2**23 - 1], [-(2**23), 0]])
    cols = encode_records(counts, rpm, np.array([10, 255, 0]))
    for j in range(2):
        assert list(cols[j]) == [
            encode_pvt(int(c), int(r), t) for c, r, t in zip(counts[:, j], rpm[:, j], [10, 255, 0])
        ]
    assert cols[0][1:] == cols[0][1:3] and len(cols[0][::2]) == 2


# ------------------------------------------------------------------ resampling error
def test_whole_ms_points_give_the_old_records_exactly(axes, joint_limits, rest):
    names, t, pos, vel = smooth_move(1.0, 10)
    planned = plan(axes, joint_limits, names, t, pos, vel, rest)
    old = validate_trajectory(names, t, pos, vel, axes, joint_limits, options=CHECK)
    assert planned.encoded.records == old.records
    assert planned.points_at_start == 1 and planned.n_knots == len(t)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_resampling_error_of_arbitrary_times_is_bounded_and_exact(axes, joint_limits, rest, seed):
    """Irregular point times, not on whole ms: the drive's cubic through the rounded knots
    stays within 2 qc (position rounding 0.5 qc plus the rpm rounding between the knots) of the
    trajectory's curve; the reported error is what dense sampling of the drive's cubic finds."""
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(0.0, 2.0, 250))
    t[0], t[-1] = 0.0, 2.0
    home = exact_home(axes)
    pos, vel = cosine(t, 2.0, home)
    vel[-1] = 0.0
    planned = plan(axes, joint_limits, [a.name for a in axes], t, pos, vel, rest)
    enc = planned.encoded
    assert np.all(np.diff(enc.times_ms) >= 1)
    curve = HermiteCurve(
        np.concatenate(([0.0], t[1:])), np.vstack((home, pos[1:])), np.vstack((0 * home, vel[1:]))
    )
    fine_ms = np.arange(0.0, enc.duration_ms + 0.01, 0.05)
    for j, axis in enumerate(axes):
        points = [decode_pvt(r) for r in enc.records[j]]
        drive = sample_pvt(points, axis.counts_per_rev, fine_ms)
        truth = axis.counts_exact_array(curve.evaluate(fine_ms / 1000.0)[0][:, j])
        sampled = np.abs(drive - truth).max() / abs(axis.counts_per_unit)
        assert planned.resampling_error[j] == pytest.approx(sampled, rel=0.02, abs=1e-9)
        assert planned.resampling_error[j] * abs(axis.counts_per_unit) < 2.0  # qc


def test_points_less_than_a_ms_apart_that_do_not_fit_are_refused(axes, joint_limits, rest):
    names, t, pos, vel = smooth_move(1.0, 10, home=exact_home(axes))
    # a 0.3 ms wiggle of 0.5 mrad on wrist_1 between two knots: the drive cannot follow it
    t = np.insert(t, 51, t[50] + 0.0003)
    pos = np.insert(pos, 51, pos[50] + [0, 0, 0, 5e-4, 0, 0, 0], axis=0)
    vel = np.insert(vel, 51, vel[50], axis=0)
    with pytest.raises(TrajectoryRejected, match="wrist_1.*resampling tolerance 0.0001 rad"):
        plan(axes, joint_limits, names, t, pos, vel, rest)
    # with a looser tolerance the same trajectory is accepted, with its error reported
    loose = ResampleTolerance(prismatic=1e-3, revolute=1e-2)
    planned = plan(
        axes,
        joint_limits,
        names,
        t,
        pos,
        vel,
        rest,
        tolerance=loose,
        check=TrajectoryCheckOptions(),
    )
    assert 1e-4 < planned.resampling_error[3] < 1e-3


# ------------------------------------------------------------------ JTC semantics
def test_a_first_point_later_than_zero_starts_from_the_current_state(
    axes, joint_limits, rest, home_counts
):
    names, t, pos, vel = smooth_move(1.0, 10, home=exact_home(axes))
    planned = plan(axes, joint_limits, names, t + 0.2503, pos, vel, rest)
    enc = planned.encoded
    assert enc.counts[0].tolist() == home_counts and enc.rpm[0].tolist() == [0] * 7
    assert planned.points_at_start == 0 and planned.points_skipped == 0
    assert enc.duration_ms == 1251  # the last point at 1.2503 s, rounded up
    assert planned.knot_point[1] == 0  # the knot at 250 ms stands for point 0


def test_a_single_goal_point_is_reached_from_rest(axes, joint_limits, rest):
    goal = exact_home(axes) + [0.004, 0, 0, 0.1, 0, 0, -0.1]
    planned = plan(axes, joint_limits, [a.name for a in axes], [2.0], [goal], None, rest)
    enc = planned.encoded
    assert planned.velocities_derived and enc.duration_ms == 2000
    assert enc.counts[-1].tolist() == [a.position_to_counts(q) for a, q in zip(axes, goal)]
    assert enc.rpm[-1].tolist() == [0] * 7 and np.diff(enc.times_ms).max() <= 100


def test_a_trajectory_without_velocities_gets_those_of_the_cubic_spline(axes, joint_limits, rest):
    names, t, pos, vel = smooth_move(1.5, 10, home=exact_home(axes))
    derived = plan(axes, joint_limits, names, t + 0.0004, pos, None, rest)
    given = plan(axes, joint_limits, names, t + 0.0004, pos, vel, rest)
    assert derived.velocities_derived and not given.velocities_derived
    # the spline's velocities are those of the cosine within a couple of rpm
    assert np.abs(derived.encoded.rpm - given.encoded.rpm).max() <= 3


def test_a_start_in_the_future_holds_then_moves(axes, joint_limits, rest, home_counts):
    names, t, pos, vel = smooth_move(1.0, 10, home=exact_home(axes))
    planned = plan(axes, joint_limits, names, t, pos, vel, rest, offset_s=0.7)
    enc = planned.encoded
    held = enc.times_ms <= 700
    assert np.all(enc.counts[held] == home_counts) and np.all(enc.rpm[held] == 0)
    assert enc.duration_ms == 1700


def test_points_already_past_are_skipped(axes, joint_limits, rest):
    names, t, pos, vel = smooth_move(3.0, 10, scale=0.3, home=exact_home(axes))
    # a move whose first 20.3 ms are past: points 0 and 1 are skipped, point 2 (0.3 ms before
    # the start) stands for the start, and the drives move from where they are to point 3
    planned = plan(axes, joint_limits, names, t, pos, vel, rest, offset_s=-0.0203)
    assert planned.points_skipped == 2 and planned.points_at_start == 1
    assert planned.knot_point[0] == 2 and planned.knot_point[1] == 3


def test_a_trajectory_that_ends_in_the_past_is_rejected(axes, joint_limits, rest):
    names, t, pos, vel = smooth_move(1.0, 10, home=exact_home(axes))
    with pytest.raises(TrajectoryRejected, match="ends in the past"):
        plan(axes, joint_limits, names, t, pos, vel, rest, offset_s=-2.0)
    with pytest.raises(TrajectoryRejected, match="no point after its start"):
        plan(axes, joint_limits, names, [0.0], [exact_home(axes)], None, rest)


def test_a_point_at_the_start_must_be_where_the_drives_are(axes, joint_limits, rest):
    names, t, pos, vel = smooth_move(1.0, 10, home=exact_home(axes))
    far = pos + [0, 0, 0, 0, 0.01, 0, 0]
    with pytest.raises(TrajectoryRejected) as info:
        plan(axes, joint_limits, names, t, far, vel, rest)
    assert info.value.joint == "wrist_2" and info.value.index == 0
    assert "qc from the current position (tolerance 100 qc; the drives cannot jump)" in str(
        info.value
    )


def test_a_goal_beyond_a_position_limit_is_refused_for_its_position(axes, joint_limits, rest):
    """One point at leg_a = 0.5 m, 2 s ahead: the knots on the way exceed leg_a's velocity
    limit from 0.2 s on, but the reason is the goal's position and the bound it passes."""
    goal = exact_home(axes).copy()
    goal[0] = 0.5
    with pytest.raises(TrajectoryRejected) as info:
        plan(axes, joint_limits, [a.name for a in axes], [2.0], [goal], None, rest)
    err = info.value
    assert (err.joint, err.index, err.value) == ("leg_a", 0, 0.5)
    assert str(err) == (
        "joint 'leg_a' point 0: position 0.5 m above its upper limit 0.339222 m "
        "(drive counts: -350000 qc)"
    )


def test_rejections_name_the_message_point(axes, joint_limits, rest):
    names, t, pos, vel = smooth_move(1.0, 10, home=exact_home(axes))
    bad = pos.copy()
    bad[40, 0] = 0.5
    with pytest.raises(TrajectoryRejected) as info:
        plan(axes, joint_limits, names, t + 0.1, bad, vel, rest)
    assert info.value.index == 40 and "point 40" in str(info.value)


# ------------------------------------------------------------------ the stop ramp
def test_the_stop_ramp_decelerates_every_joint_together_within_its_limit(axes, joint_limits):
    counts = [a.position_to_counts(q) for a, q in zip(axes, HOME)]
    rpm = [a.velocity_to_rpm(v) for a, v in zip(axes, (0.02, 0, -0.01, 0.5, 0, 0.3, -0.8))]
    start = StartState(np.array(counts), np.array(rpm), "the splice")
    planned = plan_stop(axes, joint_limits, start=start, check=CHECK)
    enc = planned.encoded
    assert planned.kind == "stop ramp" and enc.rpm[-1].tolist() == [0] * 7
    T = enc.duration_ms / 1000.0
    for j, (a, lim) in enumerate(zip(axes, joint_limits)):
        v = a.rpm_to_velocity(rpm[j])
        assert abs(v) / T <= 0.9 * lim.acceleration * 1.01
        travelled = a.counts_to_position(enc.counts[-1, j]) - a.counts_to_position(counts[j])
        assert travelled == pytest.approx(v * T / 2, abs=2 / abs(a.counts_per_unit))
    # from rest it is a 1 ms no-move
    still = plan_stop(axes, joint_limits, start=StartState.at_rest(counts))
    assert still.encoded.duration_ms == 1 and np.all(still.encoded.counts == counts)


# ------------------------------------------------------------------ speed
def test_sixty_thousand_points_plan_well_within_a_second_or_two(axes, joint_limits):
    names, t, pos, vel = smooth_move(599.99, 10, amplitude=AMP)
    start = StartState.at_rest([a.position_to_counts(q) for a, q in zip(axes, pos[0])])
    t0 = time.perf_counter()
    planned = plan(axes, joint_limits, names, t, pos, vel, start)
    elapsed = time.perf_counter() - t0
    assert planned.n_knots == 60_000
    assert elapsed < 5.0, f"planning 60,000 points took {elapsed:.2f} s"


def test_the_first_record_of_a_plan_is_the_start_state(axes, joint_limits, rest, home_counts):
    names, t, pos, vel = smooth_move(1.0, 10, home=exact_home(axes))
    planned = plan(axes, joint_limits, names, t + 0.05, pos, vel, rest)
    first = [decode_pvt(col[0]) for col in planned.encoded.records]
    assert [p.position for p in first] == home_counts
    assert all(isinstance(p, PvtPoint) and p.velocity == 0 for p in first)

"""Whole-trajectory validation: every bad input is rejected with a precise reason."""

import numpy as np
import pytest

from epos2_driver.errors import TrajectoryRejected
from epos2_driver.protocol.hermite import sample_pvt
from epos2_driver.protocol.pvt import decode_pvt
from epos2_driver.trajectory_check import TrajectoryCheckOptions, validate_trajectory


def check(axes, limits, names, t, pos, vel, **kw):
    return validate_trajectory(names, t, pos, vel, axes, limits, **kw)


def test_valid_trajectory_is_encoded_per_axis(axes, joint_limits, move):
    names, t, pos, vel = move()
    enc = check(axes, joint_limits, names, t, pos, vel)
    assert enc.n_points == len(t) and enc.n_records == len(t) + 1
    assert enc.duration_ms == 1000
    for j, axis in enumerate(axes):
        recs = enc.records[j]
        assert len(recs) == len(t) + 1
        first, last, end = decode_pvt(recs[0]), decode_pvt(recs[-2]), decode_pvt(recs[-1])
        assert first.position == axis.position_to_counts(pos[0, j])
        assert last.position == axis.position_to_counts(pos[-1, j]) and last.velocity == 0
        assert end.is_end and end.position == last.position
        assert all(decode_pvt(r).time_ms == 10 for r in recs[:-1])
        k = 37
        p = decode_pvt(recs[k])
        assert (p.position, p.velocity) == (
            axis.position_to_counts(pos[k, j]),
            axis.velocity_to_rpm(vel[k, j]),
        )


def test_interpolated_motion_tracks_the_input(axes, joint_limits, move):
    names, t, pos, vel = move(step_ms=20)
    enc = check(axes, joint_limits, names, t, pos, vel)
    fine_t = np.arange(0, 1000, 5)
    for j, axis in enumerate(axes):
        points = [decode_pvt(r) for r in enc.records[j]]
        predicted = sample_pvt(points, axis.counts_per_rev, fine_t)
        phase = np.pi * fine_t / 1000.0
        truth = pos[0, j] + (pos[-1, j] - pos[0, j]) * (1 - np.cos(phase)) / 2
        truth_qc = np.array([axis.counts_exact(q) for q in truth])
        # within a small fraction of the motion
        assert np.max(np.abs(predicted - truth_qc)) < 0.005 * abs(truth_qc[-1] - truth_qc[0]) + 2


def test_joint_order_of_the_input_does_not_matter(axes, joint_limits, move):
    names, t, pos, vel = move()
    perm = [6, 2, 0, 5, 1, 4, 3]
    a = check(axes, joint_limits, names, t, pos, vel)
    b = check(axes, joint_limits, [names[i] for i in perm], t, pos[:, perm], vel[:, perm])
    assert a.records == b.records and a.joint_names == b.joint_names


def rejected(axes, limits, *args, **kw):
    with pytest.raises(TrajectoryRejected) as info:
        check(axes, limits, *args, **kw)
    return info.value


def test_unknown_joint(axes, joint_limits, move):
    names, t, pos, vel = move()
    names[3] = "elbow"
    err = rejected(axes, joint_limits, names, t, pos, vel)
    assert err.joint == "elbow" and "unknown joint 'elbow'" in err.reason


def test_missing_joint(axes, joint_limits, move):
    names, t, pos, vel = move()
    err = rejected(axes, joint_limits, names[:6], t, pos[:, :6], vel[:, :6])
    assert err.joint == "tool_roll" and "missing joint" in err.reason


def test_duplicate_joint(axes, joint_limits, move):
    names, t, pos, vel = move()
    names[6] = "leg_b"
    err = rejected(axes, joint_limits, names, t, pos, vel)
    assert err.joint == "leg_b" and "duplicate joint 'leg_b'" in err.reason


def test_times_must_increase(axes, joint_limits, move):
    names, t, pos, vel = move()
    t = t.copy()
    t[5] = t[4]
    err = rejected(axes, joint_limits, names, t, pos, vel)
    assert err.index == 5 and "strictly increasing" in err.reason


@pytest.mark.parametrize(
    "step_s, text",
    [
        (0.0104, "not a whole number of ms"),
        (0.256, "outside 1..255 ms"),
        (0.0005, "not a whole number"),
    ],
)
def test_step_times_must_be_whole_ms_in_range(axes, joint_limits, move, step_s, text):
    names, t, pos, vel = move()
    t = t.copy()
    t[8:] += step_s - 0.010
    err = rejected(axes, joint_limits, names, t, pos, vel)
    assert err.index == 8 and text in err.reason
    assert err.value == pytest.approx(step_s * 1000)


def test_step_times_within_tolerance_are_rounded(axes, joint_limits, move):
    names, t, pos, vel = move()
    enc = check(axes, joint_limits, names, t + np.linspace(0, 3e-7, len(t)), pos, vel)
    assert set(enc.segment_ms.tolist()) == {10}


def test_position_outside_joint_limits(axes, joint_limits, move):
    names, t, pos, vel = move()
    pos = pos.copy()
    pos[3, 4] = 0.05  # wrist_2: inside its 0.10 rad joint limit, past its drive's 2000 qc
    err = rejected(axes, joint_limits, names, t, pos, vel)
    assert (err.joint, err.index, err.value) == ("wrist_2", 3, 0.05)
    assert err.reason == (
        "joint 'wrist_2' point 3: position 0.05 rad above its upper limit 0.0076699 rad "
        "(drive counts: 2000 qc)"
    )
    pos[3, 4] = -1.25  # below its joint limit -1.0 rad (its drive would go to -1.457 rad)
    err = rejected(axes, joint_limits, names, t, pos, vel)
    assert err.reason.endswith("position -1.25 rad below its lower limit -1 rad (joint limit)")


def test_position_outside_count_limits(axes, description, joint_limits, move):
    # leg_a 0.35 m is inside the joint limits [0.24, 0.39] but -388800 qc < -350000: the
    # effective limits name the drive's count limit as the bound ...
    names, t, pos, vel = move(home=(0.35, 0.30, 0.30, 0.0, -0.5, 0.0, 0.0), scale=0.1)
    err = rejected(axes, joint_limits, names, t, pos, vel)
    assert err.joint == "leg_a" and err.index == 0
    assert "position 0.35 m above its upper limit 0.339222 m (drive counts: -350000 qc)" in (
        err.reason
    )
    # ... and with the joint limits alone the count check, the last protection, refuses it.
    err = rejected(axes, description.mechanism_limits, names, t, pos, vel)
    assert err.joint == "leg_a" and err.index == 0
    assert "-388800 qc" in err.reason and "count limits [-350000, 8000]" in err.reason


def test_positions_are_checked_before_velocities(axes, joint_limits, move):
    names, t, pos, vel = move()
    pos, vel = pos.copy(), vel.copy()
    vel[2, 0] = 0.05  # leg_a too fast at point 2 ...
    vel[2, 3] = 5.0  # ... and wrist_1
    pos[30, 5] = 2.5  # wrist_3 past its joint limit at point 30
    err = rejected(axes, joint_limits, names, t, pos, vel)
    assert (err.joint, err.index) == ("wrist_3", 30)
    assert err.reason.endswith("position 2.5 rad above its upper limit 2 rad (joint limit)")


def test_velocity_above_joint_limit(axes, joint_limits, move):
    names, t, pos, vel = move()
    vel = vel.copy()
    vel[10, 0] = 0.05
    err = rejected(axes, joint_limits, names, t, pos, vel)
    assert (err.joint, err.index, err.value) == ("leg_a", 10, 0.05)
    assert "velocity limit" in err.reason


def test_velocity_that_does_not_fit_int24(axes, joint_limits, move):
    names, t, pos, vel = move()
    vel = vel.copy()
    vel[10, 3] = 1e5  # rad/s -> ~9.5e7 rpm
    opts = TrajectoryCheckOptions(check_velocity_limits=False)
    err = rejected(axes, joint_limits, names, t, pos, vel, options=opts)
    assert err.joint == "wrist_1" and err.index == 10 and "int24" in err.reason


def test_non_finite_values(axes, joint_limits, move):
    names, t, pos, vel = move()
    pos = pos.copy()
    pos[2, 1] = np.nan
    err = rejected(axes, joint_limits, names, t, pos, vel)
    assert (err.joint, err.index) == ("leg_b", 2) and "not finite" in err.reason


def test_last_point_must_be_at_rest(axes, joint_limits, move):
    names, t, pos, vel = move()
    vel = vel.copy()
    vel[-1, 5] = 0.1
    err = rejected(axes, joint_limits, names, t, pos, vel)
    assert (err.joint, err.index) == ("wrist_3", len(t) - 1) and "end at rest" in err.reason


def test_first_point_must_match_the_current_position(axes, joint_limits, move):
    names, t, pos, vel = move()
    start = [a.position_to_counts(q) for a, q in zip(axes, pos[0])]
    check(axes, joint_limits, names, t, pos, vel, start_counts=start)
    start[4] += 500
    err = rejected(axes, joint_limits, names, t, pos, vel, start_counts=start)
    assert (
        err.joint == "wrist_2"
        and err.index == 0
        and "-500 qc from the current position" in err.reason
    )


def test_overshoot_between_points_is_caught(axes, joint_limits, move):
    # wrist_2 ends just below its count limit 2000 qc (0.0077 rad); a large
    # velocity at the second-to-last point makes the cubic overshoot it between
    # the last two points although both points are inside
    names, t, pos, vel = move(
        home=(0.30, 0.30, 0.30, 0.0, -0.2, 0.0, 0.0),
        amplitude=(0.0, 0.0, 0.0, 0.0, 0.2076, 0.0, 0.0),
    )
    check(axes, joint_limits, names, t, pos, vel)  # as planned: fine
    pos, vel = pos.copy(), vel.copy()
    vel[-2, 4] = 0.9
    err = rejected(axes, joint_limits, names, t, pos, vel)
    assert err.joint == "wrist_2" and err.index == len(t) - 1
    assert "interpolated motion" in err.reason


@pytest.mark.parametrize(
    "mutate, text",
    [
        (lambda n, t, p, v: (n, t[:1], p[:1], v[:1]), "at least 2 points"),
        (lambda n, t, p, v: (n, t, p[:, :5], v), "positions must have shape"),
        (lambda n, t, p, v: (n, t, p, v[:-1]), "velocities must have shape"),
        (lambda n, t, p, v: (n, t[:, None], p, v), "times must be 1-dimensional"),
    ],
)
def test_shape_errors(axes, joint_limits, move, mutate, text):
    names, t, pos, vel = mutate(*move())
    err = rejected(axes, joint_limits, names, t, pos, vel)
    assert text in err.reason


def test_acceleration_of_the_interpolating_cubic_is_checked_when_asked(axes, joint_limits):
    """A rest-to-rest cosine of 0.3 rad in 0.5 s peaks at 0.15 (pi/0.5)^2 = 5.9 rad/s^2 > 2."""
    from epos2_helpers import smooth_move

    from epos2_driver.trajectory_check import TrajectoryCheckOptions

    names, t, pos, vel = smooth_move(0.5, 10, amplitude=(0, 0, 0, 0, 0, 0.3, 0))
    validate_trajectory(names, t, pos, vel, axes, joint_limits)  # off by default: accepted
    with pytest.raises(TrajectoryRejected) as info:
        validate_trajectory(
            names,
            t,
            pos,
            vel,
            axes,
            joint_limits,
            options=TrajectoryCheckOptions(check_acceleration_limits=True),
        )
    assert info.value.joint == "wrist_3"
    assert "accelerates at" in str(info.value) and "acceleration limit 2" in str(info.value)
    assert 5.0 < info.value.value < 6.5
    # the same move over 1.5 s peaks at 0.66 rad/s^2: accepted
    names, t, pos, vel = smooth_move(1.5, 10, amplitude=(0, 0, 0, 0, 0, 0.3, 0))
    validate_trajectory(
        names,
        t,
        pos,
        vel,
        axes,
        joint_limits,
        options=TrajectoryCheckOptions(check_acceleration_limits=True),
    )

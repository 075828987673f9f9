"""The one vectorised cubic Hermite: it interpolates the knots, and it gives what the formulas
it replaced gave (the planner's Hermite-basis evaluation and end accelerations, the driver's
hand-expanded power form in the master)."""

import numpy as np
import pytest

from hybrid_description.hermite import (
    cubic_acceleration,
    cubic_position,
    cubic_velocity,
    end_accelerations,
    evaluate_knots,
    power_coefficients,
    segment_index,
)


@pytest.fixture
def knots():
    rng = np.random.default_rng(7)
    steps = rng.uniform(0.001, 0.255, 40)
    times = np.concatenate(([0.0], np.cumsum(steps)))
    positions = rng.uniform(-0.5, 0.5, (41, 7))
    velocities = rng.uniform(-2.0, 2.0, (41, 7))
    t = np.sort(rng.uniform(0.0, times[-1], 2000))
    return times, positions, velocities, t


def _basis_form(times, positions, velocities, t):
    """hybrid_trajectory.hermite.hermite_evaluate before the move: the Hermite basis in s/h."""
    k = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
    h = (times[k + 1] - times[k])[:, None]
    s = (t - times[k])[:, None] / h
    p0, p1 = positions[k], positions[k + 1]
    m0, m1 = velocities[k] * h, velocities[k + 1] * h
    s2, s3 = s * s, s * s * s
    q = (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * p1
    q += (s3 - s2) * m1
    dq = (6 * s2 - 6 * s) * p0 + (3 * s2 - 4 * s + 1) * m0 + (6 * s - 6 * s2) * p1
    dq = (dq + (3 * s2 - 2 * s) * m1) / h
    return q, dq


def test_the_cubics_pass_through_every_knot_with_its_velocity(knots):
    times, positions, velocities, _ = knots
    at = evaluate_knots(times, positions, velocities, times)
    np.testing.assert_allclose(at.position, positions, rtol=0, atol=1e-12)
    np.testing.assert_allclose(at.velocity, velocities, rtol=0, atol=1e-9)
    # and the segment ends from the left: the same values (continuity)
    h = np.diff(times)[:, None]
    c = power_coefficients(positions[:-1], velocities[:-1], positions[1:], velocities[1:], h)
    np.testing.assert_allclose(cubic_position(c, h), positions[1:], rtol=0, atol=1e-12)
    np.testing.assert_allclose(cubic_velocity(c, h), velocities[1:], rtol=0, atol=1e-9)


def test_positions_and_velocities_equal_the_planners_former_basis_form(knots):
    times, positions, velocities, t = knots
    q, dq = _basis_form(times, positions, velocities, t)
    at = evaluate_knots(times, positions, velocities, t)
    np.testing.assert_allclose(at.position, q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(at.velocity, dq, rtol=0, atol=1e-9)


def test_end_accelerations_equal_the_planners_former_formula_to_the_bit(knots):
    times, positions, velocities, _ = knots
    h = np.diff(times)[:, None]
    dp = positions[1:] - positions[:-1]
    v0, v1 = velocities[:-1], velocities[1:]
    start, end = end_accelerations(positions[:-1], v0, positions[1:], v1, h)
    np.testing.assert_array_equal(start, (6.0 * dp - h * (4.0 * v0 + 2.0 * v1)) / (h * h))
    np.testing.assert_array_equal(end, (-6.0 * dp + h * (2.0 * v0 + 4.0 * v1)) / (h * h))
    # they are the cubic's second derivative at both ends
    c = power_coefficients(positions[:-1], v0, positions[1:], v1, h)
    np.testing.assert_allclose(cubic_acceleration(c, 0.0), start, rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(cubic_acceleration(c, h), end, rtol=1e-9, atol=1e-6)


def test_the_masters_former_power_form_to_the_bit():
    """IpmStreamer's counts (qc) and qc/ms at ms times, expanded by hand before."""
    rng = np.random.default_rng(3)
    p0, p1 = rng.integers(-(10**6), 10**6, (2, 50, 7)).astype(float)
    v0, v1 = rng.uniform(-300.0, 300.0, (2, 50, 7))
    T = rng.integers(1, 256, (50, 1)).astype(float)
    s = rng.uniform(0.0, 1.0, (50, 1)) * T
    c = power_coefficients(p0, v0, p1, v1, T)
    c0, c1, c2, c3 = c
    np.testing.assert_array_equal(cubic_position(c, s), c0 + (c1 + (c2 + c3 * s) * s) * s)
    np.testing.assert_array_equal(cubic_velocity(c, s), c1 + (2.0 * c2 + 3.0 * c3 * s) * s)


def test_acceleration_is_the_derivative_of_velocity(knots):
    times, positions, velocities, t = knots
    t = t[(t > times[0] + 1e-3) & (t < times[-1] - 1e-3)]
    k = segment_index(times, t)
    inside = (t - 1e-7 > times[k]) & (t + 1e-7 < times[k + 1])  # same segment either side
    t = t[inside]
    at = evaluate_knots(times, positions, velocities, t)
    ahead = evaluate_knots(times, positions, velocities, t + 1e-7).velocity
    behind = evaluate_knots(times, positions, velocities, t - 1e-7).velocity
    np.testing.assert_allclose(at.acceleration, (ahead - behind) / 2e-7, rtol=1e-5, atol=1e-3)


def test_segment_index_clips_to_the_first_and_last_segment():
    times = np.array([0.0, 1.0, 3.0, 4.0])
    t = np.array([-1.0, 0.0, 0.5, 1.0, 2.9, 3.0, 4.0, 9.0])
    np.testing.assert_array_equal(segment_index(times, t), [0, 0, 0, 1, 1, 2, 2, 2])

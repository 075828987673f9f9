"""The cubic Hermite between PVT knots, vectorised: the one formula every package evaluates.

Between two knots ``(p0, v0)`` at the segment start and ``(p1, v1)`` at its end, ``T`` later,
an EPOS2 in Interpolated Position Mode follows the unique cubic through both positions and
velocities (docs/driver.md). Written about the segment start, ``s`` the time since then::

    P(s) = c0 + c1 s + c2 s^2 + c3 s^3
    c0 = p0,  c1 = v0
    c2 = (3 (p1 - p0) - T (2 v0 + v1)) / T^2
    c3 = (T (v0 + v1) - 2 (p1 - p0)) / T^3

The planner (hybrid_trajectory) evaluates it to see how far the drives depart from a path, the
driver (epos2_driver) to check a trajectory against the drives' limits and to know where the
drives are; both import it from here (no ROS, numpy only), since neither imports the other.

* :func:`power_coefficients`: ``(c0, c1, c2, c3)`` of many segments at once;
* :func:`cubic_position`, :func:`cubic_velocity`, :func:`cubic_acceleration`: those cubics
  and their derivatives at the times ``s`` (Horner form);
* :func:`segment_index`: the segment of a knot sequence each time falls in;
* :func:`evaluate_knots`: position, velocity and acceleration of a whole knot sequence at
  arrays of times;
* :func:`end_accelerations`: each segment's acceleration at both ends (the cubic's
  acceleration is linear in time: its extremes on the segment).

Any consistent units: positions in m and times in s, or counts and ms.
"""

from __future__ import annotations

from typing import NamedTuple, Sequence, Tuple, Union

import numpy as np

__all__ = [
    "Coefficients",
    "KnotSamples",
    "power_coefficients",
    "cubic_position",
    "cubic_velocity",
    "cubic_acceleration",
    "segment_index",
    "evaluate_knots",
    "end_accelerations",
]

ArrayLike = Union[float, np.ndarray, Sequence[float]]
#: ``(c0, c1, c2, c3)`` of ``c0 + c1 s + c2 s^2 + c3 s^3``, arrays of one shape.
Coefficients = Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def power_coefficients(
    p0: ArrayLike, v0: ArrayLike, p1: ArrayLike, v1: ArrayLike, duration: ArrayLike
) -> Coefficients:
    """``(c0, c1, c2, c3)`` of ``P(s) = c0 + c1 s + c2 s^2 + c3 s^3`` for many segments.

    ``s`` is the time since the segment start; ``P(0) = p0``, ``P'(0) = v0``, ``P(T) = p1``,
    ``P'(T) = v1`` (the formulas in the module's docstring).

    Args:
        p0: start positions.
        v0: start velocities (position units per time unit).
        p1: end positions.
        v1: end velocities.
        duration: segment times ``T`` (> 0).

    Returns:
        Four arrays of the broadcast shape of the arguments.
    """
    T = np.asarray(duration, dtype=float)
    a0, a1 = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    b0, b1 = np.asarray(v0, dtype=float), np.asarray(v1, dtype=float)
    dp = a1 - a0
    c2 = (3.0 * dp - T * (2.0 * b0 + b1)) / T**2
    c3 = (T * (b0 + b1) - 2.0 * dp) / T**3
    c0, c1 = np.broadcast_arrays(a0, b0)
    return np.array(c0, dtype=float), np.array(c1, dtype=float), c2, c3


def cubic_position(coefficients: Coefficients, s: ArrayLike) -> np.ndarray:
    """``c0 + c1 s + c2 s^2 + c3 s^3``, broadcast (Horner form)."""
    c0, c1, c2, c3 = coefficients
    t = np.asarray(s, dtype=float)
    return ((c3 * t + c2) * t + c1) * t + c0


def cubic_velocity(coefficients: Coefficients, s: ArrayLike) -> np.ndarray:
    """``c1 + 2 c2 s + 3 c3 s^2``, broadcast."""
    _, c1, c2, c3 = coefficients
    t = np.asarray(s, dtype=float)
    return (3.0 * c3 * t + 2.0 * c2) * t + c1


def cubic_acceleration(coefficients: Coefficients, s: ArrayLike) -> np.ndarray:
    """``2 c2 + 6 c3 s``, broadcast."""
    _, _, c2, c3 = coefficients
    return 6.0 * c3 * np.asarray(s, dtype=float) + 2.0 * c2


def segment_index(times: np.ndarray, t: ArrayLike) -> np.ndarray:
    """Index ``k`` of the segment ``times[k] <= t < times[k + 1]`` of each time.

    Times before the first knot fall in the first segment, times from the last knot on in
    the last one (the cubics extrapolate there).

    Args:
        times: (N,) increasing knot times, N >= 2.
        t: times, any shape.

    Returns:
        Integer indices in ``0 .. N - 2``, of the shape of ``t``.
    """
    return np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)


class KnotSamples(NamedTuple):
    """A knot sequence's cubics at some times: (M, D) positions, velocities, accelerations."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


def evaluate_knots(
    times: np.ndarray, positions: np.ndarray, velocities: np.ndarray, t: np.ndarray
) -> KnotSamples:
    """The cubic Hermite through the knots, and its derivatives, at the times ``t``.

    Args:
        times: (N,) increasing knot times, N >= 2.
        positions: (N, D) knot positions.
        velocities: (N, D) knot velocities (position units per time unit).
        t: (M,) times, normally inside [times[0], times[-1]].

    Returns:
        (M, D) positions, velocities and accelerations.
    """
    k = segment_index(times, t)
    h = (times[k + 1] - times[k])[:, None]
    c = power_coefficients(positions[k], velocities[k], positions[k + 1], velocities[k + 1], h)
    s = (t - times[k])[:, None]
    return KnotSamples(cubic_position(c, s), cubic_velocity(c, s), cubic_acceleration(c, s))


def end_accelerations(
    p0: ArrayLike, v0: ArrayLike, p1: ArrayLike, v1: ArrayLike, duration: ArrayLike
) -> Tuple[np.ndarray, np.ndarray]:
    """Acceleration at the start and at the end of many segments at once.

    Element-wise::

        P''(0) = (6 (p1 - p0) - 2 T (2 v0 + v1)) / T^2
        P''(T) = (2 T (v0 + 2 v1) - 6 (p1 - p0)) / T^2

    The acceleration of the cubic is linear in time, so its largest magnitude over a segment
    is the larger of the two.

    Args:
        p0: start positions.
        v0: start velocities (position units per time unit).
        p1: end positions.
        v1: end velocities.
        duration: segment times ``T`` (> 0).

    Returns:
        ``(start, end)`` accelerations, arrays of the broadcast shape of the arguments.
    """
    T = np.asarray(duration, dtype=float)
    dp = np.asarray(p1, dtype=float) - np.asarray(p0, dtype=float)
    a0, a1 = np.asarray(v0, dtype=float), np.asarray(v1, dtype=float)
    start = (6.0 * dp - 2.0 * T * (2.0 * a0 + a1)) / T**2
    end = (-6.0 * dp + 2.0 * T * (a0 + 2.0 * a1)) / T**2
    return start, end

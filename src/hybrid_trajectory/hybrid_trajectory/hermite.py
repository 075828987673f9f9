"""The drives' interpolation between PVT knots: a cubic Hermite through position and velocity.

An EPOS2 in Interpolated Position Mode moves between two PVT records with the cubic that
matches both records' positions and velocities (application note "Interpolated Position Mode",
see docs/driver.md). The planner evaluates that same curve, vectorised over many times, to
measure how far the drives' motion departs from the planned path. The cubic is
:mod:`hybrid_description.hermite`'s (the one the driver checks trajectories with); these are
its knot-sequence forms in the planner's terms.
"""

from __future__ import annotations

from typing import Tuple

import numpy as np

from hybrid_description.hermite import end_accelerations, evaluate_knots

__all__ = ["hermite_evaluate", "hermite_end_accelerations"]


def hermite_evaluate(
    times: np.ndarray, positions: np.ndarray, velocities: np.ndarray, t: np.ndarray
) -> Tuple[np.ndarray, np.ndarray]:
    """Positions and velocities of the cubic Hermite through the knots at times ``t``.

    Args:
        times: (N,) increasing knot times (s).
        positions: (N, D) knot positions.
        velocities: (N, D) knot velocities (per second).
        t: (M,) times inside [times[0], times[-1]].

    Returns:
        (M, D) positions and (M, D) velocities.
    """
    samples = evaluate_knots(times, positions, velocities, t)
    return samples.position, samples.velocity


def hermite_end_accelerations(
    times: np.ndarray, positions: np.ndarray, velocities: np.ndarray
) -> Tuple[np.ndarray, np.ndarray]:
    """Accelerations of each segment's cubic at its start and at its end.

    The cubic's acceleration is linear in time, so these are its extremes on the segment.

    Args:
        times: (N,) knot times (s).
        positions: (N, D) knot positions.
        velocities: (N, D) knot velocities.

    Returns:
        (N - 1, D) accelerations at the segments' starts and (N - 1, D) at their ends.
    """
    return end_accelerations(
        positions[:-1], velocities[:-1], positions[1:], velocities[1:], np.diff(times)[:, None]
    )

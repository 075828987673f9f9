"""The driver topic's message checks, in plain Python (no rclpy).

The node hands the fields of a ``trajectory_msgs/JointTrajectory`` (its ``joint_names`` and
``points``) to :func:`trajectory_arrays`, which checks the message's shape and returns the
plain arrays :meth:`~.driver.Epos2Driver.submit` takes; everything about the values (names,
times, limits) is :mod:`.trajectory_plan`'s and :func:`~.trajectory_check.validate_trajectory`'s.
Keeping the checks here makes them unit-testable without ROS (as
``hybrid_kinematics.request_checks`` does for IK).

What a message may hold, as joint_trajectory_controller takes it:

* any number of points from 0 (an empty trajectory stops the motion) to
  :data:`MAX_TRAJECTORY_POINTS`;
* one position per joint at every point;
* one velocity per joint at every point, or no velocity at any point (the driver then derives
  them, :func:`~.resample.spline_velocities`); accelerations and efforts are not used.
"""

from __future__ import annotations

from typing import NamedTuple, Optional, Protocol, Sequence

import numpy as np

from .errors import TrajectoryRejected

__all__ = [
    "MAX_TRAJECTORY_POINTS",
    "TrajectoryArrays",
    "check_point",
    "check_point_count",
    "checked_arrays",
    "trajectory_arrays",
]

#: Most points a trajectory may have (10 minutes of motion at 10 ms per point). A larger one
#: is rejected before anything else is checked.
MAX_TRAJECTORY_POINTS = 60_000


class _Duration(Protocol):
    @property
    def sec(self) -> int: ...

    @property
    def nanosec(self) -> int: ...


class _Point(Protocol):
    @property
    def positions(self) -> Sequence[float]: ...

    @property
    def velocities(self) -> Sequence[float]: ...

    @property
    def time_from_start(self) -> _Duration: ...


class TrajectoryArrays(NamedTuple):
    """A joint trajectory as plain arrays, in the message's joint order.

    Attributes:
        names: joint name of each column.
        times: (N,) ``time_from_start`` of each point, s.
        positions: (N, J) joint positions (m, rad).
        velocities: (N, J) joint velocities (m/s, rad/s), or ``None`` when the message gives
            none (they are derived).
    """

    names: list
    times: np.ndarray
    positions: np.ndarray
    velocities: Optional[np.ndarray]

    @property
    def empty(self) -> bool:
        """True for a trajectory without points (it stops the motion)."""
        return self.times.shape[0] == 0


def check_point_count(count: int, max_points: int = MAX_TRAJECTORY_POINTS) -> None:
    """Refuse a trajectory of more than ``max_points`` points (before anything else is read).

    Raises:
        TrajectoryRejected: ``count > max_points``.
    """
    if count > max_points:
        raise TrajectoryRejected(
            f"trajectory has {count} points, more than the {max_points} the driver accepts; "
            "split it",
            value=count,
        )


def check_point(k: int, n_positions: int, n_velocities: int, n_joints: int, given: bool) -> None:
    """Refuse point ``k`` unless it has a position per joint and velocities as the others.

    Args:
        k: the point's index.
        n_positions: its positions.
        n_velocities: its velocities.
        n_joints: the message's joints.
        given: whether the trajectory gives velocities (those of its first point).

    Raises:
        TrajectoryRejected: not one position per joint, or not one velocity per joint when
            ``given``, or velocities when not ``given``.
    """
    if n_positions != n_joints:
        raise TrajectoryRejected(
            f"point {k} has {n_positions} positions for {n_joints} joints", index=k
        )
    if n_velocities != (n_joints if given else 0):
        raise TrajectoryRejected(
            f"point {k} has {n_velocities} velocities for {n_joints} joints (give a velocity "
            "per joint at every point, or none at all: they are then derived)",
            index=k,
        )


def checked_arrays(
    names: Sequence[str],
    times: np.ndarray,
    positions: np.ndarray,
    velocities: Optional[np.ndarray],
    max_points: int = MAX_TRAJECTORY_POINTS,
) -> TrajectoryArrays:
    """:class:`TrajectoryArrays` from columns, with the checks of :func:`trajectory_arrays`.

    For readers that decode every point at once (:mod:`.trajectory_cdr`): the point count, then
    the shape of the columns, refused with the same reasons as point by point.

    Args:
        names: the joint names.
        times: (N,) ``time_from_start`` of each point, s.
        positions: (N, J) positions.
        velocities: (N, J) velocities, or ``None`` when the message gives none.
        max_points: the most points accepted.

    Raises:
        TrajectoryRejected: as :func:`trajectory_arrays`.
    """
    names = list(names)
    count = times.shape[0]
    check_point_count(count, max_points)
    if count and (positions.ndim != 2 or positions.shape[0] != count):
        raise TrajectoryRejected(f"positions of shape {positions.shape} for {count} points")
    if count:
        n_velocities = 0 if velocities is None else velocities.shape[-1]
        check_point(0, positions.shape[1], n_velocities, len(names), velocities is not None)
        if velocities is not None and velocities.shape[0] != count:
            raise TrajectoryRejected(f"velocities of shape {velocities.shape} for {count} points")
    return TrajectoryArrays(names, times, positions, velocities)


def trajectory_arrays(
    joint_names: Sequence[str],
    points: Sequence[_Point],
    max_points: int = MAX_TRAJECTORY_POINTS,
) -> TrajectoryArrays:
    """The arrays of a JointTrajectory: a position per joint and point, velocities at all or none.

    Args:
        joint_names: the message's ``joint_names``.
        points: the message's ``points`` (``JointTrajectoryPoint`` or anything with
            ``positions``, ``velocities`` and ``time_from_start.sec`` / ``.nanosec``).
        max_points: the most points accepted.

    Returns:
        The :class:`TrajectoryArrays` (no points: empty arrays, a stop).

    Raises:
        TrajectoryRejected: more than ``max_points`` points, a point without one position per
            joint, or velocities at some points but not at others (or not one per joint).
    """
    names = list(joint_names)
    n = len(names)
    count = len(points)
    check_point_count(count, max_points)
    times = np.empty(count)
    positions = np.empty((count, n))
    with_velocities = count > 0 and len(points[0].velocities) > 0
    velocities = np.empty((count, n)) if with_velocities else None
    for k, point in enumerate(points):
        check_point(k, len(point.positions), len(point.velocities), n, with_velocities)
        times[k] = point.time_from_start.sec + point.time_from_start.nanosec * 1e-9
        positions[k] = point.positions
        if velocities is not None:
            velocities[k] = point.velocities
    return checked_arrays(names, times, positions, velocities, max_points)

"""The JointTrajectory message's shape checks, without ROS (duck-typed points)."""

from types import SimpleNamespace

import numpy as np
import pytest

from epos2_driver.errors import TrajectoryRejected
from epos2_driver.trajectory_message import (
    MAX_TRAJECTORY_POINTS,
    checked_arrays,
    trajectory_arrays,
)

NAMES = ["a", "b"]


def point(positions, velocities, sec=0, nanosec=0):
    return SimpleNamespace(
        positions=positions,
        velocities=velocities,
        time_from_start=SimpleNamespace(sec=sec, nanosec=nanosec),
    )


def test_fields_become_plain_arrays_in_message_order():
    arrays = trajectory_arrays(
        NAMES, [point([0.1, 0.2], [0.0, 0.0]), point([0.3, 0.4], [1.0, -1.0], 1, 500_000_000)]
    )
    assert arrays.names == NAMES
    assert arrays.times.tolist() == [0.0, 1.5]
    assert arrays.positions.tolist() == [[0.1, 0.2], [0.3, 0.4]]
    assert arrays.velocities is not None
    assert arrays.velocities.tolist() == [[0.0, 0.0], [1.0, -1.0]]
    names, times, positions, velocities = arrays  # unpacks for Epos2Driver.submit
    assert names is arrays.names and not arrays.empty


def test_a_message_without_velocities_leaves_them_to_be_derived():
    arrays = trajectory_arrays(NAMES, [point([0.1, 0.2], []), point([0.3, 0.4], [], 0, 250)])
    assert arrays.velocities is None
    assert arrays.times[1] == pytest.approx(250e-9)


def test_an_empty_message_is_a_stop_not_an_error():
    arrays = trajectory_arrays(NAMES, [])
    assert arrays.empty and arrays.times.shape == (0,) and arrays.positions.shape == (0, 2)


@pytest.mark.parametrize(
    "points, reason, index",
    [
        ([point([0.1], [0.0, 0.0])], "point 0 has 1 positions for 2 joints", 0),
        (
            [point([0.1, 0.2], [0.0, 0.0]), point([0.1, 0.2], [])],
            "point 1 has 0 velocities for 2 joints (give a velocity per joint at every point, "
            "or none at all: they are then derived)",
            1,
        ),
        (
            [point([0.1, 0.2], []), point([0.1, 0.2], [0.0, 0.0])],
            "point 1 has 2 velocities for 2 joints (give a velocity per joint at every point, "
            "or none at all: they are then derived)",
            1,
        ),
    ],
    ids=["positions", "velocities_missing", "velocities_partial"],
)
def test_a_malformed_message_is_rejected_with_the_reason(points, reason, index):
    with pytest.raises(TrajectoryRejected) as info:
        trajectory_arrays(NAMES, points)
    assert info.value.reason == reason and info.value.index == index


def test_the_maximum_size_is_enforced_before_anything_else():
    many = [point([0.0, 0.0], [0.0, 0.0])] * 11
    assert len(trajectory_arrays(NAMES, many, max_points=11).times) == 11
    with pytest.raises(TrajectoryRejected, match="12 points, more than the 11"):
        trajectory_arrays(NAMES, many + many[:1], max_points=11)
    assert MAX_TRAJECTORY_POINTS == 60_000
    big = np.zeros(MAX_TRAJECTORY_POINTS + 1)
    with pytest.raises(TrajectoryRejected, match="60001 points, more than the 60000"):
        trajectory_arrays(NAMES, big)  # rejected on its length alone


@pytest.mark.parametrize(
    "positions, velocities, reason",
    [
        (np.zeros((3, 1)), None, "point 0 has 1 positions for 2 joints"),
        (
            np.zeros((3, 2)),
            np.zeros((3, 1)),
            "point 0 has 1 velocities for 2 joints (give a velocity per joint at every point, "
            "or none at all: they are then derived)",
        ),
    ],
    ids=["positions", "velocities"],
)
def test_columns_read_at_once_get_the_point_checks_reasons(positions, velocities, reason):
    # the serialized reader's fast path builds its arrays through checked_arrays
    with pytest.raises(TrajectoryRejected) as info:
        checked_arrays(NAMES, np.zeros(3), positions, velocities)
    assert info.value.reason == reason


def test_columns_read_at_once_obey_the_maximum_size():
    ok = checked_arrays(NAMES, np.zeros(11), np.zeros((11, 2)), None, max_points=11)
    assert ok.velocities is None and ok.positions.shape == (11, 2)
    with pytest.raises(TrajectoryRejected, match="12 points, more than the 11"):
        checked_arrays(NAMES, np.zeros(12), np.zeros((12, 2)), None, max_points=11)

"""SI <-> device units per axis, built from the robot description."""

import math

import numpy as np
import pytest

from epos2_driver.errors import UnitRangeError
from epos2_driver.units import AxisScaling, axis_scalings
from hybrid_description import (
    JOINT_NAMES,
    DescriptionError,
    description_from_parameters,
    load_description,
    read_parameters,
)


def test_yaml_gives_one_axis_per_joint_in_joint_order(axes):
    assert tuple(a.name for a in axes) == JOINT_NAMES
    assert [a.actuator.is_prismatic for a in axes] == [True] * 3 + [False] * 4
    assert [a.joint_unit for a in axes] == ["m"] * 3 + ["rad"] * 4


@pytest.mark.parametrize("joint, q_sync", [(0, 0.242), (1, 0.2435), (2, 0.242)])
def test_leg_counts_follow_conventions_section_8(axes, joint, q_sync):
    leg = axes[joint]
    q = 0.30
    expected = (q_sync - q) / (0.005 / (2000 * 9))
    assert leg.position_to_counts(q) == round(expected)
    assert leg.counts_exact(q) == pytest.approx(expected, abs=1e-6)


def test_leg_a_at_home_is_minus_208800_counts(axes):
    assert axes[0].position_to_counts(0.30) == -208800


def test_leg_speed_limit_is_about_3800_motor_rpm(axes):
    # conventions §8: 0.035 m/s ~ 3800 motor rpm; counts run opposite to the leg
    assert axes[0].velocity_to_rpm(0.035) == -3780


def test_revolute_axis_scaling(axes):
    wrist_1, wrist_2 = axes[3], axes[4]
    assert wrist_1.velocity_to_rpm(1.0) == round(100 * 60 / (2 * math.pi))  # 955
    assert wrist_2.position_to_counts(0.1) == round(0.1 * 100 * 16384 / (2 * math.pi))


@pytest.mark.parametrize("q", [0.2401, 0.3, 0.3391, 0.24])
def test_position_round_trip_within_one_count(axes, q):
    leg = axes[0]
    back = leg.counts_to_position(leg.position_to_counts(q))
    assert abs(back - q) <= 0.5 / abs(leg.counts_per_unit) + 1e-15


def test_velocity_round_trip(axes):
    w = axes[5]
    assert w.rpm_to_velocity(w.velocity_to_rpm(0.5)) == pytest.approx(
        0.5, abs=1 / abs(w.rpm_exact(1.0))
    )


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_values_are_refused_naming_the_axis(axes, value):
    with pytest.raises(UnitRangeError, match="leg_b"):
        axes[1].position_to_counts(value)
    with pytest.raises(UnitRangeError, match="velocity"):
        axes[1].velocity_to_rpm(value)


def test_results_outside_device_types_are_refused(axes):
    with pytest.raises(UnitRangeError, match="int32"):
        axes[3].position_to_counts(20000.0)  # rad: 127324 qc/rad * 2e4 > 2**31
    with pytest.raises(UnitRangeError, match="int24"):
        axes[0].velocity_to_rpm(100.0)  # m/s: 10.8e6 rpm


def test_scalings_use_the_description_actuators(description, axes):
    assert axes == tuple(AxisScaling(a) for a in description.actuators)
    for axis, actuator in zip(axes, description.actuators):
        # the description owns the formula; the scaling only rounds and range-checks it
        assert axis.counts_exact(0.3) == actuator.to_counts(0.3)
        assert axis.rpm_exact(0.02) == pytest.approx(actuator.to_rpm(0.02))
        assert axis.counts_to_position(actuator.to_counts(0.25)) == pytest.approx(0.25)


@pytest.mark.parametrize(
    "key, value, message",
    [
        ("actuators.gear_ratio", None, "missing key 'actuators.gear_ratio'"),
        (
            "actuators.direction",
            [1, 1, 1, 0, 1, 1, 1],
            "actuators.direction[3] = 0: must be +1 or -1 (wrist_1)",
        ),
        (
            "actuators.counts_per_rev",
            [2000, -1, 2000, 8000, 16384, 8000, 8000],
            "actuators.counts_per_rev[1] = -1",
        ),
        ("actuators.screw_lead", [0.005] * 6, "actuators.screw_lead has 6 values, expected 7"),
        (
            "actuators.count_lower",
            [9000, -350000, -350000, -352000, -380000, -270000, 0],
            "count_lower[0]",
        ),
    ],
)
def test_bad_actuator_config_is_a_description_error_naming_the_key(
    robot_yaml, key, value, message
):
    params = read_parameters(robot_yaml)
    if value is None:
        del params[key]
    else:
        params[key] = value
    with pytest.raises(DescriptionError) as info:
        axis_scalings(description_from_parameters(params))
    assert message in str(info.value)


def test_joint_limits_from_the_description(joint_limits):
    assert [lim.name for lim in joint_limits] == list(JOINT_NAMES)
    # wrist_2's upper bound is its drive's 2000 qc (2000 * 2 pi / (16384 * 100) rad), below
    # the 0.10 rad joint limit; its lower bound the -1.0 rad joint limit (the drive: -1.457).
    assert joint_limits[4].lower == -1.0 and joint_limits[4].lower_source == "joint limit"
    assert joint_limits[4].upper == pytest.approx(2000 * 2 * math.pi / (16384 * 100), rel=1e-15)
    assert joint_limits[4].upper_source == "drive counts: 2000 qc"
    assert joint_limits[0].velocity == 0.035
    assert joint_limits[6].upper == pytest.approx(math.pi)
    assert joint_limits[0].contains(0.30) and not joint_limits[0].contains(0.20)


def test_a_description_file_is_loaded_once_for_scalings_and_limits(robot_yaml):
    d = load_description(robot_yaml)
    assert (
        [a.name for a in axis_scalings(d)]
        == [lim.name for lim in d.joint_limits]
        == list(d.joint_names)
    )


def test_array_conversions_are_bit_identical_to_the_scalar_ones(axes):
    # the planner converts whole trajectories with the *_array methods and the checks read single
    # values with the scalar ones: both must give the same float, to the last bit
    rng = np.random.default_rng(7)
    for axis in axes:
        lo, hi = (0.2, 0.4) if axis.actuator.is_prismatic else (-3.0, 3.0)
        q = rng.uniform(lo, hi, 200)
        v = rng.uniform(-1.0, 1.0, 200)
        qc = rng.integers(-(2**31), 2**31 - 1, 200).astype(float)
        rpm = rng.integers(-(2**23), 2**23 - 1, 200).astype(float)
        pairs = [
            (axis.counts_exact_array(q), [axis.counts_exact(x) for x in q]),
            (axis.counts_to_position_array(qc), [axis.counts_to_position(x) for x in qc]),
            (axis.rpm_exact_array(v), [axis.rpm_exact(x) for x in v]),
            (axis.rpm_to_velocity_array(rpm), [axis.rpm_to_velocity(x) for x in rpm]),
        ]
        for got, want in pairs:
            assert got.dtype == np.float64
            assert got.tobytes() == np.array(want, dtype=np.float64).tobytes()


def test_array_conversions_take_lists_and_keep_the_shape(axes):
    leg = axes[0]
    assert leg.counts_exact_array([0.30]).tolist() == [leg.counts_exact(0.30)]
    grid = leg.counts_exact_array(np.full((2, 3), 0.30))
    assert grid.shape == (2, 3)
    assert (grid == leg.counts_exact(0.30)).all()

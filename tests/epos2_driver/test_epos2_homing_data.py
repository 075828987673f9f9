"""Homing as data (protocol/homing.py) and referencing in SI (referencing.py), no bus."""

import math

import numpy as np
import pytest
from canopen import objectdictionary as cod

from epos2_driver.errors import ConfigError
from epos2_driver.protocol.epos2_facts import check_write, find_entry, power_on_value
from epos2_driver.protocol.homing import (
    EPOS2_HOMING_METHODS,
    HOMING_ATTAINED,
    HOMING_ERROR,
    HOMING_START,
    HOMING_STOP,
    MODE_HOMING,
    HomingMethod,
    HomingSetup,
    HomingStatus,
    controlword_writes,
    decode_homing_status,
    homing_method,
    homing_mode_writes,
    homing_writes,
    is_referenced,
)
from epos2_driver.referencing import (
    MOVE_TOLERANCE_COUNTS,
    ZERO_SPEED_RATIO,
    HomingOutcome,
    HomingReport,
    JointHoming,
    joint_homings,
    parse_referenced_externally,
    unreferenced_moves,
)

NAMES = ["leg_a", "leg_b", "leg_c", "wrist_1", "wrist_2", "wrist_3", "tool_roll"]
HOME = (0.30, 0.31438193332314757, 0.30, 0.0, -0.5, 0.0, 0.0)


def test_the_epos2_has_exactly_maxons_fifteen_methods():
    assert sorted(EPOS2_HOMING_METHODS) == [
        -4,
        -3,
        -2,
        -1,
        1,
        2,
        7,
        11,
        17,
        18,
        23,
        27,
        33,
        34,
        35,
    ]
    assert {m.value for m in HomingMethod} == set(EPOS2_HOMING_METHODS)
    actual = EPOS2_HOMING_METHODS[35]
    assert not actual.moves and "no motion" in str(actual)
    hard = EPOS2_HOMING_METHODS[-4]
    assert hard.reference == "hard stop" and hard.direction == -1 and not hard.index
    assert EPOS2_HOMING_METHODS[-1].index and EPOS2_HOMING_METHODS[-1].direction == +1
    assert EPOS2_HOMING_METHODS[23].reference == "home switch"
    assert EPOS2_HOMING_METHODS[23].direction == +1 and EPOS2_HOMING_METHODS[27].direction == -1
    assert EPOS2_HOMING_METHODS[1].reference == "limit switch" and EPOS2_HOMING_METHODS[1].index
    assert (
        EPOS2_HOMING_METHODS[33].reference == "index" and EPOS2_HOMING_METHODS[34].direction == 1
    )


@pytest.mark.parametrize("code", [0, 3, 4, 5, 6, 8, 19, 36, 37, -5])
def test_a_method_the_epos2_does_not_have_is_a_config_error_naming_it(code):
    with pytest.raises(ConfigError, match=rf"homing_method for leg_b is {code}, which") as info:
        homing_method(code, "leg_b")
    assert info.value.key == "homing_method" and isinstance(info.value, ValueError)
    assert "-4, -3, -2, -1, 1, 2, 7, 11, 17, 18, 23, 27, 33, 34, 35" in str(info.value)


def test_a_method_must_be_an_integer():
    for bad in (True, 35.0, "35"):
        with pytest.raises(ConfigError, match="must be an integer"):
            homing_method(bad)


def test_the_set_up_writes_are_the_objects_of_the_facts_table_with_their_types():
    setup = HomingSetup(HomingMethod.CURRENT_THRESHOLD_NEGATIVE_SPEED, -1234, 500, 300, 30, 2000)
    writes = homing_writes(setup)
    assert [(w.index, w.subindex, w.value) for w in writes] == [
        (0x6098, 0, -4),
        (0x6099, 1, 300),
        (0x6099, 2, 30),
        (0x609A, 0, 2000),
        (0x607C, 0, 500),
        (0x2081, 0, -1234),
    ]
    for w in writes + homing_mode_writes() + controlword_writes(HOMING_STOP, HOMING_START):
        assert check_write(w.index, w.subindex, w.data_type) is None, w  # the drive has it
    (mode,) = homing_mode_writes()
    assert (mode.index, mode.value, mode.data_type) == (0x6060, MODE_HOMING, cod.INTEGER8)
    assert writes[0].expedited_request().hex(" ") == "2f 98 60 00 fc 00 00 00"
    assert [w.value for w in controlword_writes(HOMING_STOP, HOMING_START)] == [0x000F, 0x001F]
    # the factory power-on value of 0x6098 is one of the drive's methods
    assert power_on_value(find_entry(0x6098), 1) in EPOS2_HOMING_METHODS


def test_a_set_up_that_does_not_fit_the_objects_is_refused():
    with pytest.raises(ConfigError, match="home_position"):
        HomingSetup(HomingMethod.ACTUAL_POSITION, 1 << 31)
    with pytest.raises(ConfigError, match="switch_speed"):
        HomingSetup(HomingMethod.ACTUAL_POSITION, 0, switch_speed=0)
    with pytest.raises(ConfigError, match="homing_method"):
        HomingSetup(37, 0)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "bits, status",
    [
        (0x0000, HomingStatus.IN_PROGRESS),
        (0x0400, HomingStatus.INTERRUPTED),
        (0x1000, HomingStatus.ATTAINED),
        (0x1400, HomingStatus.COMPLETED),
        (0x2000, HomingStatus.ERROR_MOVING),
        (0x2400, HomingStatus.ERROR),
    ],
)
def test_the_homing_state_is_bits_13_12_10_of_cia_402(bits, status):
    assert decode_homing_status(0x0037 | bits) is status
    assert decode_homing_status(0x8037 | bits) is status  # bit 15 is separate
    assert HOMING_ATTAINED == 1 << 12 and HOMING_ERROR == 1 << 13


def test_bit_15_is_the_reference_in_every_mode():
    assert is_referenced(0x8037) and not is_referenced(0x7FFF)
    with pytest.raises(ValueError):
        decode_homing_status(0x10000)


# ---------------------------------------------------------------- SI set-up (referencing.py)
def test_a_joint_homing_becomes_the_drives_units(axes, joint_limits):
    leg, leg_limits = axes[0], joint_limits[0]
    homing = JointHoming(-4, 0.30, home_offset=0.01, speed_scaling=0.1, acceleration_scaling=0.5)
    setup = homing.setup(leg, leg_limits)
    assert setup.method is HomingMethod.CURRENT_THRESHOLD_NEGATIVE_SPEED
    assert setup.home_position == leg.position_to_counts(0.30)
    # the offset is a distance in the joint's direction: a leg's counts run the other way
    assert setup.home_offset == round(0.01 * leg.counts_per_unit) and setup.home_offset < 0
    speed = abs(leg.rpm_exact(0.1 * leg_limits.velocity))
    assert setup.switch_speed == round(speed)
    assert setup.zero_speed == round(speed * ZERO_SPEED_RATIO)
    assert setup.acceleration == round(abs(leg.rpm_exact(0.5 * leg_limits.acceleration)))
    assert "hard stop, negative direction" in homing.describe(leg)


def test_a_home_position_outside_the_joint_limits_is_refused(axes, joint_limits):
    with pytest.raises(ConfigError, match=r"home_position of leg_a is 0.5 m, outside its limits"):
        JointHoming(35, 0.5).setup(axes[0], joint_limits[0])
    with pytest.raises(ConfigError, match="homing_speed_scaling"):
        JointHoming(35, 0.3, speed_scaling=0.0)
    with pytest.raises(ConfigError, match="home_offset"):
        JointHoming(35, 0.3, home_offset=math.nan)


def test_parameters_take_one_value_for_all_joints_or_one_per_joint():
    homings = joint_homings(NAMES, [35], list(HOME), [0.0], 0.05, 0.1)
    assert [h.method for h in homings] == [35] * 7
    assert [h.home_position for h in homings] == list(HOME)
    mixed = joint_homings(NAMES, [-4, -4, -4, 23, 23, 23, 35], [0.3], [0.0] * 7, 0.05, 0.1)
    assert [h.method for h in mixed][3] == 23 and mixed[6].home_position == 0.3
    with pytest.raises(ConfigError, match=r"home_offset has 2 values; give one for every joint"):
        joint_homings(NAMES, [35], list(HOME), [0.0, 0.1], 0.05, 0.1)
    with pytest.raises(ConfigError, match="homing_method for wrist_2 is 37") as info:
        joint_homings(NAMES, [35, 35, 35, 35, 37, 35, 35], list(HOME), [0.0], 0.05, 0.1)
    assert info.value.key == "homing_method"


def test_referenced_externally_is_none_all_or_joint_names():
    assert parse_referenced_externally("", NAMES) == ()
    assert parse_referenced_externally("all", NAMES) == tuple(NAMES)
    assert parse_referenced_externally(" tool_roll, leg_a ", NAMES) == ("leg_a", "tool_roll")
    with pytest.raises(ConfigError, match=r"names 'elbow', not a joint") as info:
        parse_referenced_externally("leg_a, elbow", NAMES)
    assert info.value.key == "referenced_externally"


def test_a_trajectory_moves_an_unreferenced_joint_unless_it_holds_it(axes):
    t = np.linspace(0.0, 1.0, 11)
    pos = np.tile(np.array(HOME), (len(t), 1))
    pos[:, 3] += 0.1 * t  # wrist_1 moves
    wrist_1, leg_a = axes[3], axes[0]
    assert unreferenced_moves(NAMES, pos, [("wrist_1", wrist_1, 0.0)]) == ["wrist_1"]
    assert unreferenced_moves(NAMES, pos, [("leg_a", leg_a, 0.30)]) == []  # held
    one_count = (MOVE_TOLERANCE_COUNTS + 1) / abs(leg_a.counts_per_unit)
    assert unreferenced_moves(NAMES, pos, [("leg_a", leg_a, 0.30 + one_count)]) == ["leg_a"]
    assert unreferenced_moves(NAMES, pos, [("leg_a", leg_a, None)]) == ["leg_a"]  # unknown
    assert unreferenced_moves(NAMES, pos[:, :6], [("leg_a", leg_a, 0.3)]) == []  # bad shape


def test_a_homing_report_says_what_homed_what_failed_and_why():
    report = HomingReport(
        (
            HomingOutcome("leg_a", 1, True, "homed", 0.1, 0.3),
            HomingOutcome("leg_b", 2, False, "homing error (bit 13)"),
        ),
        (("tool_roll", "referenced externally"),),
        0.5,
    )
    assert not report.ok and [o.joint for o in report.failures] == ["leg_b"]
    assert report.summary() == (
        "homed leg_a in 0.50 s; leg_b not homed: homing error (bit 13); "
        "tool_roll referenced externally"
    )
    assert HomingReport(()).summary() == "nothing to home" and HomingReport(()).ok
    # ~/init on referenced axes: one short line, not each axis' homing story
    left = HomingReport((), (("leg_a", "already referenced"), ("leg_b", "already referenced")))
    assert left.summary() == "nothing to home: leg_a, leg_b already referenced" and left.ok

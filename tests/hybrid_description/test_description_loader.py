"""The robot description file and its loader."""

import math
from pathlib import Path

import pytest
import yaml

from hybrid_description import (
    JOINT_NAMES,
    PARAMETER_SPECS,
    DescriptionError,
    default_description_path,
    load_description,
)


@pytest.fixture()
def raw():
    return yaml.safe_load(default_description_path().read_text())


def write(tmp_path, data):
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_shipped_description_has_the_conventions_values():
    d = load_description()
    g = d.geometry
    assert (g.d_a, g.d_b, g.d_c, g.p_a, g.p_b, g.p_c) == (-0.05, 0.18, 0.05, -0.05, 0.086, 0.05)
    assert (g.h_x, g.h_z, g.e_x_s, g.e_z_s, g.e_z_d) == (0.0, 0.09, 0.3253, -0.2645, -0.1173)
    assert g.theta_tool == pytest.approx(math.radians(-45))
    assert d.joint_names == JOINT_NAMES
    assert d.limits.lower[:6] == (0.240, 0.240, 0.240, -2.40, -1.00, -2.0)
    assert d.limits.upper[:6] == (0.390, 0.390, 0.390, 2.90, 0.10, 2.0)
    assert d.working_mode == (1, 1)
    assert d.home.platform == (math.pi / 2, 0.0, 0.30) and d.home.wrist == (0.0, -0.5, 0.0)
    pl = d.passive_limits
    assert pl.leg_ac_gamma_x == pytest.approx((math.radians(-30), math.radians(40)))
    assert pl.leg_b_gamma_y == pytest.approx((math.radians(-50), math.radians(50)))


def test_actuator_scaling_of_section8():
    d = load_description()
    leg_a, leg_b = d.actuators[0], d.actuators[1]
    # qc = (q_sync - q) / (0.005 / (2000 * 9))
    assert leg_a.to_counts(0.30) == pytest.approx((0.242 - 0.30) / (0.005 / 18000))
    assert leg_b.to_counts(0.2435) == pytest.approx(0.0)
    assert leg_a.from_counts(leg_a.to_counts(0.3123)) == pytest.approx(0.3123)
    wrist_2 = d.actuators[4]
    assert wrist_2.counts_per_unit == pytest.approx(16384 * 100 / (2 * math.pi))
    assert (wrist_2.count_lower, wrist_2.count_upper) == (-380000, 2000)


def test_effective_limits_are_the_joint_limits_cut_to_the_drive_counts():
    """Hand-computed from robot.yaml: q = zero_position + qc / (direction * counts per unit).

    Legs: 2000 qc/rev * 9 / 0.005 m = 3.6e6 qc/m, direction -1, so count_lower -350000 sets
    the upper end (zero + 350000 / 3.6e6 = zero + 0.0972222 m) and count_upper 8000 the lower
    end (zero - 8000 / 3.6e6 = zero - 0.0022222 m). Revolute: counts per rev * 100 / (2 pi).
    """
    d = load_description()
    legs = 2000 * 9 / 0.005
    rev = {3: 8000 * 100 / (2 * math.pi), 4: 16384 * 100 / (2 * math.pi)}
    rev[5] = rev[6] = rev[3]
    expected = [
        # (lower, lower source, upper, upper source)
        (0.240, "joint limit", 0.242 + 350000 / legs, "drive counts: -350000 qc"),
        (
            0.2435 - 8000 / legs,
            "drive counts: 8000 qc",
            0.2435 + 350000 / legs,
            "drive counts: -350000 qc",
        ),
        (0.240, "joint limit", 0.242 + 350000 / legs, "drive counts: -350000 qc"),
        (-2.40, "joint limit", 2.90, "joint limit"),  # the drive: -2.7646 .. 3.0081 rad
        (-1.00, "joint limit", 2000 / rev[4], "drive counts: 2000 qc"),  # drive: -1.4573 rad
        (-2.0, "joint limit", 2.0, "joint limit"),  # the drive: -2.1206 .. 2.0420 rad
        (-math.pi, "joint limit", math.pi, "joint limit"),  # the drive: the int32 range
    ]
    assert [lim.name for lim in d.joint_limits] == list(JOINT_NAMES)
    for lim, (lo, lo_src, hi, hi_src) in zip(d.joint_limits, expected):
        assert (lim.lower_source, lim.upper_source) == (lo_src, hi_src), lim.name
        assert lim.lower == pytest.approx(lo, abs=1e-15) and lim.upper == pytest.approx(
            hi, abs=1e-15
        )
        assert lim.unit == ("m" if lim.name.startswith("leg") else "rad")
    assert d.joint_limits[0].upper == pytest.approx(0.339222, abs=5e-7)
    assert d.joint_limits[1].upper == pytest.approx(0.340722, abs=5e-7)
    assert d.joint_limits[4].upper == pytest.approx(0.0076699, abs=5e-8)
    # Velocity and acceleration are the joint limits'; the mechanism's limits are robot.yaml's.
    assert [lim.velocity for lim in d.joint_limits] == list(d.limits.velocity)
    assert [lim.upper for lim in d.mechanism_limits] == list(d.limits.upper)
    assert {lim.upper_source for lim in d.mechanism_limits} == {"joint limit"}
    # Each effective bound is where its drive's count limit is, to the count.
    for lim, a in zip(d.joint_limits[:3], d.actuators[:3]):
        assert round(a.to_counts(lim.upper)) == a.count_lower


def test_a_violation_names_the_joint_value_bound_and_source():
    leg_a, wrist_2 = load_description().joint_limits[0], load_description().joint_limits[4]
    assert leg_a.violation(0.30) is None and leg_a.violation(0.3392222) is None
    assert leg_a.violation(0.343) == (
        "leg_a = 0.343 m above its upper limit 0.339222 m (drive counts: -350000 qc)"
    )
    assert leg_a.violation(0.2) == "leg_a = 0.2 m below its lower limit 0.24 m (joint limit)"
    assert wrist_2.violation(0.038, label="position") == (
        "position 0.038 rad above its upper limit 0.0076699 rad (drive counts: 2000 qc)"
    )
    assert wrist_2.violation(float("nan")) is not None


def test_count_limits_that_leave_no_joint_range_are_refused(tmp_path, raw):
    # leg_a's drive allowed only [0.242 - 30000 / 3.6e6, 0.242 - 20000 / 3.6e6] m =
    # [0.23367, 0.23644] m, below its 0.240 m joint limit: no joint range is left.
    acts = raw["/**"]["ros__parameters"]["actuators"]
    acts["count_lower"][0] = 20000  # leg_a's upper end: 0.242 - 20000 / 3.6e6 = 0.23644 m
    acts["count_upper"][0] = 30000
    with pytest.raises(DescriptionError) as info:
        load_description(write(tmp_path, raw))
    (problem,) = info.value.problems
    assert problem.startswith("actuators.count_lower[0] = 20000 and actuators.count_upper[0] = ")
    assert "allow leg_a only outside its joint limits [0.24, 0.39] m" in problem


def test_every_spec_key_is_in_the_shipped_file_with_a_description(raw):
    from hybrid_description import flatten_parameters

    flat = flatten_parameters(raw["/**"]["ros__parameters"])
    assert set(flat) == {s.name for s in PARAMETER_SPECS}
    assert all(s.description for s in PARAMETER_SPECS)


def test_missing_key_is_named(tmp_path, raw):
    del raw["/**"]["ros__parameters"]["geometry"]["d_b"]
    with pytest.raises(DescriptionError, match=r"missing key 'geometry\.d_b'"):
        load_description(write(tmp_path, raw))


def test_out_of_range_value_is_named_with_value(tmp_path, raw):
    raw["/**"]["ros__parameters"]["characteristic_length"] = -1.0
    raw["/**"]["ros__parameters"]["limits"]["velocity"][2] = 0.0
    with pytest.raises(DescriptionError) as info:
        load_description(write(tmp_path, raw))
    text = str(info.value)
    assert "characteristic_length = -1.0 is below its minimum" in text
    assert "limits.velocity[2] = 0.0 is below its minimum" in text
    assert len(info.value.problems) == 2, "every problem is reported at once"


def test_wrong_array_length_named(tmp_path, raw):
    p = raw["/**"]["ros__parameters"]
    p["actuators"]["gear_ratio"] = [9.0, 9.0]
    with pytest.raises(DescriptionError) as info:
        load_description(write(tmp_path, raw))
    text = str(info.value)
    assert "actuators.gear_ratio has 2 values, expected 7" in text


def test_lower_above_upper_named(tmp_path, raw):
    raw["/**"]["ros__parameters"]["limits"]["position_lower"][4] = 0.5
    with pytest.raises(
        DescriptionError, match=r"limits\.position_lower\[4\] = 0\.5 is not below .* \(wrist_2\)"
    ):
        load_description(write(tmp_path, raw))


def test_wrong_joint_names_and_mode(tmp_path, raw):
    p = raw["/**"]["ros__parameters"]
    p["joint_names"] = ["a", "b", "c", "d", "e", "f", "g"]
    p["working_mode"]["delta_1"] = 0
    with pytest.raises(DescriptionError) as info:
        load_description(write(tmp_path, raw))
    assert "joint_names" in str(info.value) and "working_mode.delta_1 = 0" in str(info.value)


def test_unknown_key_and_wrong_type(tmp_path, raw):
    p = raw["/**"]["ros__parameters"]
    p["geometry"]["d_x"] = 1.0
    p["geometry"]["h_z"] = "high"
    with pytest.raises(DescriptionError) as info:
        load_description(write(tmp_path, raw))
    assert "unknown key 'geometry.d_x'" in str(info.value)
    assert "geometry.h_z = 'high': expected a number" in str(info.value)


def test_not_a_parameter_file(tmp_path):
    path = tmp_path / "x.yaml"
    path.write_text("just: text\n")
    with pytest.raises(DescriptionError, match="ros__parameters"):
        load_description(path)


def test_node_named_parameter_file_is_accepted(tmp_path, raw):
    data = {"ik_server": raw["/**"]}
    assert load_description(write(tmp_path, data)).geometry.d_b == 0.18


def test_shipped_file_is_installed_next_to_urdf():
    path = default_description_path()
    assert path.name == "robot.yaml"
    assert (Path(path).parent.parent / "urdf" / "hybrid_robot.urdf").is_file()

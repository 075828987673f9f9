"""The drives' commissioning as data: what is read, what refuses activation, the limit checks."""

from dataclasses import replace

import numpy as np
import pytest

from epos2_driver.drive_limits import DriveLimits, check_drive_limits
from epos2_driver.errors import ConfigError, TrajectoryRejected
from epos2_driver.protocol.commissioning import (
    COMMISSIONING_OBJECTS,
    OVERRIDABLE,
    DriveCommissioning,
    commissioning_problems,
    parse_accepted_factory_values,
    parse_overrides,
    safety_problems,
)
from epos2_driver.protocol.epos2_facts import find_entry, power_on_value
from epos2_driver.protocol.hermite import speed_peaks
from epos2_driver.protocol.ipm import IPM_MIN_FIRMWARE
from epos2_driver.trajectory_check import validate_trajectory


def factory_drive(**changes):
    """A drive as it comes from the factory (the DCF's values), with ``changes``."""

    def read(address):
        entry = find_entry(address.index, address.subindex)
        return power_on_value(entry, 1)

    return replace(DriveCommissioning.read(read), **changes)


def test_every_commissioning_object_exists_on_the_drive_and_is_readable():
    for obj in COMMISSIONING_OBJECTS:
        entry = find_entry(obj.address.index, obj.address.subindex)
        assert entry is not None and entry.readable, obj
    for address in OVERRIDABLE:
        assert find_entry(address.index, address.subindex).writable, address


def test_a_factory_drive_fits_a_500_line_encoder_only():
    c = factory_drive()
    assert c.firmware_version == 0x2126 >= IPM_MIN_FIRMWARE
    assert c.encoder_pulses == 500 and c.counts_per_rev == 2000
    assert commissioning_problems(c, 2000) == []
    (problem,) = commissioning_problems(c, 8000)
    assert "4 x 500 = 2000 qc" in problem and "says 8000" in problem


@pytest.mark.parametrize(
    "changes, text",
    [
        (dict(firmware_version=0x2100), "0x2100 is below 0x2101"),
        (dict(vendor_id=0x1234), "not maxon's"),
        (dict(position_sensor_type=4), "not an incremental encoder"),
        (dict(velocity_notation=-1), "velocity notation index 0x608B:00 = -1"),
        (dict(position_dimension=0xB5), "position dimension index"),
        (dict(acceleration_notation=-3), "acceleration notation index"),
    ],
)
def test_what_refuses_activation(changes, text):
    problems = commissioning_problems(factory_drive(**changes), 2000)
    assert len(problems) == 1 and text in problems[0], problems


def test_the_speed_limit_is_the_lower_of_0x607f_and_the_motor_speed():
    c = factory_drive(max_profile_velocity=3000, motor_max_speed=2500)
    assert c.max_velocity == 2500
    lim = DriveLimits.of("leg_a", 1, c)
    assert lim.max_speed == 2500 and "0x6410:04 = 2500" in lim.speed_source


def test_speed_peaks_match_dense_sampling():
    rng = np.random.default_rng(3)
    for _ in range(50):
        p0, p1 = rng.uniform(-500, 500, 2)
        v0, v1 = rng.uniform(-40, 40, 2)
        T = float(rng.integers(1, 100))
        peak = float(speed_peaks(p0, v0, p1, v1, T))
        t = np.linspace(0, T, 4001)
        c2 = (3 * (p1 - p0) - T * (2 * v0 + v1)) / T**2
        c3 = (T * (v0 + v1) - 2 * (p1 - p0)) / T**3
        dense = np.max(np.abs(v0 + 2 * c2 * t + 3 * c3 * t * t))
        assert peak == pytest.approx(dense, rel=1e-6, abs=1e-9)


def _single_axis(axes, joint_limits, j, counts, rpm, step_ms=10):
    """An encoded one-axis trajectory through the given knots (the others at rest)."""
    n = len(counts)
    names = [a.name for a in axes]
    t = np.arange(n) * step_ms / 1000.0
    pos = np.zeros((n, len(axes)))
    vel = np.zeros((n, len(axes)))
    for k, a in enumerate(axes):
        pos[:, k] = a.counts_to_position(0)
    a = axes[j]
    pos[:, j] = [a.counts_to_position(c) for c in counts]
    vel[:, j] = [a.rpm_to_velocity(r) for r in rpm]
    return validate_trajectory(names, t, pos, vel, axes, joint_limits, start_counts=None)


def test_the_check_uses_the_cubic_between_the_knots(axes, joint_limits):
    """Knot speeds of 0 but a fast segment: the peak between them counts."""
    j = 3  # wrist_1, 8000 qc/rev x 100
    enc = _single_axis(axes, joint_limits, j, [0, 400, 800], [0, 0, 0])
    wrist = axes[j]
    # 400 qc in 10 ms, rest to rest: peak 1.5 x 40 qc/ms = 60 qc/ms = 450 rpm at 8000 qc/rev
    c = factory_drive(max_profile_velocity=449)
    limits = [DriveLimits.of(a.name, i + 1, factory_drive()) for i, a in enumerate(axes)]
    limits[j] = DriveLimits.of(wrist.name, 4, c)
    with pytest.raises(TrajectoryRejected, match=r"450 rpm, above the max profile velocity"):
        check_drive_limits(enc, axes, limits)
    limits[j] = DriveLimits.of(wrist.name, 4, factory_drive(max_profile_velocity=451))
    check_drive_limits(enc, axes, limits)


def test_software_position_limits_of_the_drive(axes, joint_limits):
    j = 3
    enc = _single_axis(axes, joint_limits, j, [0, 1000, 2000], [0, 300, 0])
    limits = [DriveLimits.of(a.name, i + 1, factory_drive()) for i, a in enumerate(axes)]
    limits[j] = DriveLimits.of(axes[j].name, 4, factory_drive(max_position_limit=1999))
    with pytest.raises(TrajectoryRejected, match=r"software position limits 0x607D"):
        check_drive_limits(enc, axes, limits)


def test_overrides_parse():
    (a, b, c) = parse_overrides("0x6065=5000; 2:0x607D:01=-300000 0x605E=0x1")
    assert (a.address.index, a.value, a.node_id) == (0x6065, 5000, None)
    assert (b.address.index, b.address.subindex, b.value, b.node_id) == (0x607D, 1, -300000, 2)
    assert (c.value, c.applies_to(5), b.applies_to(5)) == (1, True, False)
    assert parse_overrides("") == () and parse_overrides("  ") == ()


def test_factory_limits_and_no_reaction_to_a_lost_heartbeat_refuse_activation():
    factory = factory_drive(abort_connection_option=0)
    problems = safety_problems(factory)
    assert len(problems) == 5, problems
    assert problems[0].startswith("0x6007:00 abort connection option is 0 (no action)")
    text = " ".join(problems)
    for address in ("0x607D:01", "0x607D:02", "0x607F:00", "0x60C5:00"):
        assert f"{address} = " in text and f"accept_factory_values {address}" in text
    # accepted per object by the parameter; 0x6007 = 0 never is
    accepted = parse_accepted_factory_values("0x607D, 0x60C5:00")
    left = safety_problems(factory, accepted)
    assert [p.split()[0] for p in left] == ["0x6007:00", "max"], left
    assert "0x607F:00" in left[1]
    # the drive as the simulator commissions it (and the DCF's 0x6007 = 3): nothing to say
    commissioned = factory_drive(
        min_position_limit=-350000,
        max_position_limit=8000,
        max_profile_velocity=4000,
        max_acceleration=12000,
    )
    assert factory.abort_connection_option == 0 and commissioned.abort_connection_option == 3
    assert safety_problems(commissioned) == []


@pytest.mark.parametrize("text", ["0x6065", "0x607D:03", "607F", "0x60C5=1"])
def test_only_the_safety_objects_can_be_accepted_at_factory_values(text):
    with pytest.raises(ConfigError, match="accept_factory_values"):
        parse_accepted_factory_values(text)

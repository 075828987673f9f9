"""Referencing of the axes: homing set-ups in SI, which axes are referenced, what may move.

After power-up the count of an incremental encoder is arbitrary: the joint limits and the
kinematics mean nothing until the axis is referenced. An axis counts as referenced when

* the driver homed it (:meth:`~.driver.Epos2Driver.home`, the node's ``~/home``),
* its drive reports statusword bit 15 "position referenced to home" at configure or
  recover (it was homed earlier and has not been reset since), or
* the parameter ``referenced_externally`` names it (an absolute encoder, or homed by
  another tool such as EPOS Studio): the driver then takes its count as it is.

A drive whose status TPDO shows bit 15 clear again (a reset, a power loss) is no longer
referenced (except the external ones, whose drives may never set the bit).

This module is the pure part (no bus): :class:`JointHoming` (one joint's homing in SI, turned
into the drive's :class:`~.protocol.homing.HomingSetup`), :func:`joint_homings` (the node's
parameters, one value for all joints or one per joint), :func:`parse_referenced_externally`,
:class:`AxisReference` (what the driver knows of an axis) and :func:`unreferenced_moves`
(which joints a trajectory would move although they are not referenced).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike

from hybrid_description import JointLimit

from .errors import ConfigError, Epos2Error
from .protocol.homing import HomingMethod, HomingSetup, MethodInfo, homing_method
from .units import AxisScaling

__all__ = [
    "ZERO_SPEED_RATIO",
    "MOVE_TOLERANCE_COUNTS",
    "JointHoming",
    "joint_homings",
    "parse_referenced_externally",
    "AxisReference",
    "HomingOutcome",
    "HomingReport",
    "unreferenced_moves",
]

#: The index (zero) search runs at this fraction of the switch search speed.
ZERO_SPEED_RATIO = 0.1
#: A trajectory that keeps an unreferenced axis within this many counts of where it stands
#: does not move it.
MOVE_TOLERANCE_COUNTS = 2


@dataclass(frozen=True)
class JointHoming:
    """How one joint is homed, in SI units (the parameters ``homing_method`` etc.).

    Attributes:
        method: EPOS2 homing method (0x6098).
        home_position: the joint position (m or rad) the axis takes once homed (0x2081).
        home_offset: how far (m or rad, signed, in the joint's direction) the axis moves from
            the reference it found before it takes ``home_position`` (0x607C); ignored by
            method 35.
        speed_scaling: the switch / hard stop search speed as a fraction of the joint's
            velocity limit (0x6099:01); the index search runs at :data:`ZERO_SPEED_RATIO`
            of it (0x6099:02); the home offset is moved at the switch search speed.
        acceleration_scaling: the homing acceleration as a fraction of the joint's
            acceleration limit (0x609A).

    Raises:
        ConfigError: a method the EPOS2 does not have, a non-finite position or offset, a
            scaling outside (0, 1].
    """

    method: int
    home_position: float
    home_offset: float = 0.0
    speed_scaling: float = 0.1
    acceleration_scaling: float = 0.1

    def __post_init__(self) -> None:
        homing_method(self.method)
        for key, value in (
            ("home_position", self.home_position),
            ("home_offset", self.home_offset),
        ):
            if not math.isfinite(value):
                raise ConfigError(key, f"{key} must be finite, got {value!r}")
        for key, value in (
            ("homing_speed_scaling", self.speed_scaling),
            ("homing_acceleration_scaling", self.acceleration_scaling),
        ):
            if not 0.0 < value <= 1.0:
                raise ConfigError(key, f"{key} must be in (0, 1], got {value!r}")

    @property
    def info(self) -> MethodInfo:
        """What the method looks for."""
        return homing_method(self.method)

    def setup(self, scaling: AxisScaling, limits: JointLimit) -> HomingSetup:
        """The drive's set-up for this joint (qc, rpm, rpm/s).

        Args:
            scaling: the joint's scaling.
            limits: the joint's limits (the home position must lie within them; the speeds
                and the acceleration are fractions of them).

        Raises:
            ConfigError: the home position outside the joint's limits, or a value that does
                not fit the drive's objects.
        """
        unit = scaling.joint_unit
        if not limits.contains(self.home_position):
            raise ConfigError(
                "home_position",
                f"home_position of {scaling.name} is {self.home_position:g} {unit}, outside its "
                f"limits [{limits.lower:g}, {limits.upper:g}] {unit}",
            )
        speed = abs(scaling.rpm_exact(self.speed_scaling * limits.velocity))
        acceleration = abs(scaling.rpm_exact(self.acceleration_scaling * limits.acceleration))
        return HomingSetup(
            method=HomingMethod(self.method),
            home_position=scaling.position_to_counts(self.home_position),
            home_offset=int(round(self.home_offset * scaling.counts_per_unit)),
            switch_speed=max(1, int(round(speed))),
            zero_speed=max(1, int(round(speed * ZERO_SPEED_RATIO))),
            acceleration=max(1, int(round(acceleration))),
        )

    def describe(self, scaling: AxisScaling) -> str:
        """One line for logs: the method, the home position, the offset."""
        unit = scaling.joint_unit
        text = f"{self.info}, home position {self.home_position:g} {unit}"
        if self.info.moves and self.home_offset:
            text += f", home offset {self.home_offset:g} {unit}"
        return text


def _per_joint(key: str, values: Sequence, names: Sequence[str]) -> List:
    """``values`` for every joint: one value for all, or one per joint."""
    values = list(values)
    if len(values) == 1:
        return values * len(names)
    if len(values) != len(names):
        raise ConfigError(
            key,
            f"{key} has {len(values)} values; give one for every joint or one per joint "
            f"({len(names)}: {', '.join(names)})",
        )
    return values


#: ``homing_method`` value of a joint with no homing configured (the default: nothing declares
#: on its own that wherever an axis stands is home).
NOT_CONFIGURED = 0


def joint_homings(
    names: Sequence[str],
    methods: Sequence[int],
    home_positions: Sequence[float],
    home_offsets: Sequence[float],
    speed_scaling: float,
    acceleration_scaling: float,
) -> Tuple[Optional[JointHoming], ...]:
    """Every joint's :class:`JointHoming` from the node's parameters (``None``: not configured).

    Args:
        names: the joints, in order.
        methods: ``homing_method``: one for all joints or one per joint; 0 for a joint that
            has none (``~/home`` refuses it, naming the joint).
        home_positions: ``home_position`` (m, rad): one for all or one per joint.
        home_offsets: ``home_offset`` (m, rad): one for all or one per joint.
        speed_scaling: ``homing_speed_scaling``.
        acceleration_scaling: ``homing_acceleration_scaling``.

    Raises:
        ConfigError: naming the key: a wrong number of values, a method the EPOS2 does not
            have (naming the joint), a bad scaling.
    """
    m = _per_joint("homing_method", methods, names)
    p = _per_joint("home_position", home_positions, names)
    o = _per_joint("home_offset", home_offsets, names)
    out: List[Optional[JointHoming]] = []
    for name, method, position, offset in zip(names, m, p, o):
        if int(method) == NOT_CONFIGURED:
            out.append(None)
            continue
        homing_method(method, name)
        out.append(
            JointHoming(
                int(method), float(position), float(offset), speed_scaling, acceleration_scaling
            )
        )
    return tuple(out)


def parse_referenced_externally(text: str, names: Sequence[str]) -> Tuple[str, ...]:
    """The joints of the parameter ``referenced_externally``.

    Args:
        text: ``""`` (none), ``"all"``, or joint names separated by commas (spaces allowed).
        names: the configured joints.

    Returns:
        The joints named, in configured order.

    Raises:
        ConfigError: a name that is not a configured joint (the valid names are listed).
    """
    words = [w.strip() for w in text.split(",") if w.strip()]
    if words == ["all"]:
        return tuple(names)
    unknown = [w for w in words if w not in names]
    if unknown:
        raise ConfigError(
            "referenced_externally",
            f"referenced_externally names {', '.join(repr(w) for w in unknown)}, not a joint; "
            f"use 'all' or joint names of {', '.join(names)} separated by commas",
        )
    return tuple(n for n in names if n in words)


@dataclass(frozen=True)
class AxisReference:
    """What the driver knows of one axis' reference.

    Attributes:
        referenced: its counts mean joint positions.
        how: how it was referenced, or why it is not (one line, for diagnostics and errors).
        external: referenced by the parameter ``referenced_externally`` (bit 15 not watched).
        since: when this became known (``time.monotonic()``).
    """

    referenced: bool
    how: str
    external: bool = False
    since: float = 0.0


@dataclass(frozen=True)
class HomingOutcome:
    """How the homing of one axis ended.

    Attributes:
        joint: the joint.
        node_id: its drive.
        ok: referenced.
        text: what happened (the method and the position taken, or the reason it failed).
        duration: from the start to the end of its homing, s.
        position: its joint position after the homing (m, rad), ``None`` when unknown.
        error: the exception when it failed.
    """

    joint: str
    node_id: int
    ok: bool
    text: str
    duration: float = 0.0
    position: Optional[float] = None
    error: Optional[Epos2Error] = None


@dataclass(frozen=True)
class HomingReport:
    """The outcome of one homing run (:meth:`~.driver.Epos2Driver.home`).

    Attributes:
        outcomes: one per axis homed, in joint order.
        skipped: ``(joint, why)`` of the axes left alone: ``referenced externally``, or
            ``already referenced`` when only the unreferenced ones were asked for.
        duration: the whole run, s.
    """

    outcomes: Tuple[HomingOutcome, ...]
    skipped: Tuple[Tuple[str, str], ...] = field(default=())
    duration: float = 0.0

    @property
    def ok(self) -> bool:
        """True when every axis homed."""
        return all(o.ok for o in self.outcomes)

    @property
    def failures(self) -> Tuple[HomingOutcome, ...]:
        """The axes that did not home."""
        return tuple(o for o in self.outcomes if not o.ok)

    def summary(self) -> str:
        """One line: what was homed, what failed and why, what was skipped."""
        done = [o.joint for o in self.outcomes if o.ok]
        parts = []
        if done:
            parts.append(f"homed {', '.join(done)} in {self.duration:.2f} s")
        for o in self.failures:
            parts.append(f"{o.joint} not homed: {o.text}")
        left: Dict[str, List[str]] = {}
        for joint, why in self.skipped:
            left.setdefault(why, []).append(joint)
        skipped = [f"{', '.join(joints)} {why}" for why, joints in left.items()]
        if not self.outcomes:
            return "nothing to home" + (": " + "; ".join(skipped) if skipped else "")
        return "; ".join(parts + skipped)


def unreferenced_moves(
    names: Sequence[str],
    positions: ArrayLike,
    unreferenced: Sequence[Tuple[str, AxisScaling, Optional[float]]],
) -> List[str]:
    """The unreferenced joints a trajectory would move.

    A joint moves when one of its points lies more than :data:`MOVE_TOLERANCE_COUNTS` from
    where it stands (or where it stands is not known). A trajectory whose shape is wrong is
    left to the planner's checks (it is refused there, before any motion).

    Args:
        names: the trajectory's joint names (one per column).
        positions: (N, J) its positions (m, rad).
        unreferenced: ``(joint, scaling, current position or None)`` of every unreferenced
            axis.
    """
    pos = np.asarray(positions, dtype=float)
    if pos.ndim != 2 or pos.shape[1] != len(names) or pos.shape[0] == 0:
        return []
    moving = []
    for joint, scaling, current in unreferenced:
        if joint not in names:
            continue
        column = pos[:, list(names).index(joint)]
        tolerance = MOVE_TOLERANCE_COUNTS / abs(scaling.counts_per_unit)
        if current is None or not np.all(np.abs(column - current) <= tolerance):
            moving.append(joint)
    return moving

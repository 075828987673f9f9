"""The robot description: geometry, joints, limits, actuators and home pose as typed data.

:func:`load_description` reads ``config/robot.yaml`` (a ROS 2 parameter file), validates every
key against :data:`hybrid_description.parameters.PARAMETER_SPECS` and returns a frozen
:class:`RobotDescription`. Every problem found is reported at once in one
:class:`~hybrid_description.errors.DescriptionError` naming the key and the offending value.

Vocabulary (Sagar, Ramadoss, Zoppi, IDETC 2023; Zoppi et al., DETC2010-28668):

* legs A and C are UPR legs whose first joints share the axis j_b of the base frame; leg B is
  the SPR leg. Their prismatic joints ``leg_a``, ``leg_b``, ``leg_c`` are the actuators.
* the platform pose is parametrised by alpha (rotation of the plane of legs A and C about j_b),
  beta (rotation about the platform axis i) and h (distance of P along the platform normal k).
* the working mode (delta1, delta2) picks one of the four solutions of the closed-form inverse.

Position limits. ``limits.position_lower/upper`` are the joint limits of the mechanism; each
drive also refuses positions outside its count limits ``actuators.count_lower/upper``. The
**effective** position limits, the ones every package checks, are the intersection of the two,
computed once here (:func:`effective_joint_limits`, :attr:`RobotDescription.joint_limits`);
each bound says where it comes from (``joint limit`` or ``drive counts: <qc> qc``) and
:meth:`JointLimit.violation` words a value outside it the same way for every package.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

from .errors import DescriptionError
from .parameters import JOINT_COUNT, PARAMETER_SPECS, SPEC_BY_NAME, ParameterSpec

__all__ = [
    "Geometry",
    "JointLimits",
    "PassiveLimits",
    "Actuator",
    "HomePose",
    "RobotDescription",
    "JOINT_NAMES",
    "JointLimit",
    "JOINT_LIMIT",
    "DRIVE_COUNTS",
    "effective_joint_limits",
    "default_description_path",
    "load_description",
    "read_parameters",
    "description_from_parameters",
    "check_value",
    "flatten_parameters",
]

#: The conventions' joint order, the order of every joint array in the stack. The description
#: must list exactly these names.
JOINT_NAMES: Tuple[str, ...] = (
    "leg_a",
    "leg_b",
    "leg_c",
    "wrist_1",
    "wrist_2",
    "wrist_3",
    "tool_roll",
)

PathLike = Union[str, "os.PathLike[str]"]


@dataclass(frozen=True)
class Geometry:
    """Geometric parameters of the Exechon module and the serial wrist (metres, radians).

    See ``config/robot.yaml`` for the meaning of each symbol; the names are the paper's
    (d^A is ``d_a``, e_x^S is ``e_x_s``, Theta is ``theta_tool``).
    """

    d_a: float
    d_b: float
    d_c: float
    p_a: float
    p_b: float
    p_c: float
    h_a: float
    h_c: float
    l_12: float
    h_x: float
    h_z: float
    e_x_s: float
    e_z_s: float
    e_z_d: float
    theta_tool: float


#: Source of a position bound set by ``limits.position_lower/upper`` (the mechanism).
JOINT_LIMIT = "joint limit"
#: Source of a position bound set by a drive's ``actuators.count_lower/upper``.
DRIVE_COUNTS = "drive counts"


@dataclass(frozen=True)
class JointLimit:
    """The limits of one joint (SI: m, m/s, m/s^2 for a leg; rad, rad/s, rad/s^2 otherwise).

    Attributes:
        name: the joint.
        lower, upper: position range.
        velocity: largest speed magnitude (> 0).
        acceleration: largest acceleration magnitude (> 0).
        unit: ``"m"`` (a leg) or ``"rad"``.
        lower_source, upper_source: where each position bound comes from: ``"joint limit"``
            or ``"drive counts: <count limit> qc"``.
    """

    name: str
    lower: float
    upper: float
    velocity: float
    acceleration: float
    unit: str = "m"
    lower_source: str = JOINT_LIMIT
    upper_source: str = JOINT_LIMIT

    def contains(self, position: float, tolerance: float = 0.0) -> bool:
        """True if ``lower - tolerance <= position <= upper + tolerance``."""
        return self.lower - tolerance <= position <= self.upper + tolerance

    def describe(self, position: float, label: Optional[str] = None) -> str:
        """A position outside the range in words, naming the bound passed and its source.

        ``leg_a = 0.343 m above its upper limit 0.339222 m (drive counts: -350000 qc)``;
        ``label`` replaces the leading ``"leg_a ="`` (e.g. ``"position"``). A position
        inside the range is described against the nearer bound.
        """
        head = f"{self.name} =" if label is None else label
        value = float(position)
        if value > self.upper or (value >= self.lower and self.upper - value < value - self.lower):
            side, bound, source = "above its upper", self.upper, self.upper_source
        else:
            side, bound, source = "below its lower", self.lower, self.lower_source
        return f"{head} {value:.6g} {self.unit} {side} limit {bound:.6g} {self.unit} ({source})"

    def violation(
        self, position: float, tolerance: float = 0.0, label: Optional[str] = None
    ) -> Optional[str]:
        """None if ``position`` is inside the range (within ``tolerance``), else :meth:`describe`.

        NaN is outside.
        """
        if self.contains(position, tolerance):
            return None
        return self.describe(position, label)


@dataclass(frozen=True)
class JointLimits:
    """Position, velocity and acceleration limits of the robot, each a 7-tuple in joint order.

    These are the joint limits of robot.yaml (``limits.*``). ``joint(i)`` gives one joint's
    limits as a :class:`JointLimit`.
    """

    lower: Tuple[float, ...]
    upper: Tuple[float, ...]
    velocity: Tuple[float, ...]
    acceleration: Tuple[float, ...]

    def joint(self, index: int, name: str = "") -> JointLimit:
        """The limits of joint ``index`` (named ``name``, default its conventions' name).

        These are the joint limits alone, both bounds of source ``"joint limit"``; the
        limits every package checks are :attr:`RobotDescription.joint_limits`.
        """
        return JointLimit(
            name or JOINT_NAMES[index],
            self.lower[index],
            self.upper[index],
            self.velocity[index],
            self.acceleration[index],
            "m" if index < 3 else "rad",
        )


@dataclass(frozen=True)
class PassiveLimits:
    """Limits of the passive joints (paper Eq. 22-23), as (min, max) in radians.

    For a leg vector v from the base joint point to the platform joint point, in base_link
    coordinates: gamma_y = atan2(v_y, v_z) and gamma_x = atan2(v_x, v_z).
    """

    leg_ac_gamma_y: Tuple[float, float]
    leg_ac_gamma_x: Tuple[float, float]
    leg_b_gamma_y: Tuple[float, float]
    leg_b_gamma_x: Tuple[float, float]
    platform_min_z: float


@dataclass(frozen=True)
class Actuator:
    """One drive: motor, encoder, transmission and the map from joint value to counts.

    ``counts = direction * (q - zero_position) * counts_per_unit`` where
    ``counts_per_unit`` is qc per metre (prismatic, ``screw_lead > 0``) or qc per radian, and
    ``rpm = direction * v * motor_revs_per_unit * 60`` for a joint velocity v (m/s or rad/s).
    This is the one place of the stack where joint values become motor quantities; the
    driver adds only the drive's integer encoding.
    """

    joint: str
    motor: str
    counts_per_rev: int
    gear_ratio: float
    screw_lead: float
    direction: int
    zero_position: float
    count_lower: int
    count_upper: int
    nominal_speed_rpm: float

    @property
    def is_prismatic(self) -> bool:
        """True for a screw-driven leg, False for a revolute joint."""
        return self.screw_lead > 0.0

    @property
    def joint_unit(self) -> str:
        """``"m"`` for a prismatic joint, ``"rad"`` for a revolute one."""
        return "m" if self.is_prismatic else "rad"

    @property
    def motor_revs_per_unit(self) -> float:
        """Motor revolutions per metre (prismatic) or per radian (revolute), unsigned."""
        travel_per_output_rev = self.screw_lead if self.is_prismatic else 2.0 * math.pi
        return self.gear_ratio / travel_per_output_rev

    @property
    def counts_per_unit(self) -> float:
        """Quadrature counts per metre (prismatic) or per radian (revolute), unsigned."""
        return self.counts_per_rev * self.motor_revs_per_unit

    def to_counts(self, q: float) -> float:
        """Joint value (m or rad) to device counts (not rounded)."""
        return self.direction * (q - self.zero_position) * self.counts_per_unit

    def from_counts(self, counts: float) -> float:
        """Device counts to joint value (m or rad)."""
        return self.zero_position + counts / (self.direction * self.counts_per_unit)

    def to_rpm(self, velocity: float) -> float:
        """Joint velocity (m/s or rad/s) to signed motor speed in rpm (not rounded)."""
        return self.direction * velocity * self.motor_revs_per_unit * 60.0

    def from_rpm(self, rpm: float) -> float:
        """Signed motor speed in rpm to joint velocity (m/s or rad/s)."""
        return rpm / (self.direction * self.motor_revs_per_unit * 60.0)


@dataclass(frozen=True)
class HomePose:
    """The paper's home pose: platform (alpha, beta, h), wrist (theta1..3), tool_roll."""

    platform: Tuple[float, float, float]
    wrist: Tuple[float, float, float]
    tool_roll: float


@dataclass(frozen=True)
class RobotDescription:
    """Everything the kinematics, trajectory and driver packages need to know of the robot."""

    robot_name: str
    joint_names: Tuple[str, ...]
    geometry: Geometry
    working_mode: Tuple[int, int]
    limits: JointLimits
    passive_limits: PassiveLimits
    actuators: Tuple[Actuator, ...]
    home: HomePose
    characteristic_length: float
    source: str = "<parameters>"

    @cached_property
    def joint_limits(self) -> Tuple[JointLimit, ...]:
        """The effective limits of every joint, in joint order (:func:`effective_joint_limits`).

        The position range of each joint is its joint limits cut to what its drive's count
        limits allow; velocity and acceleration are the joint limits'. Every package checks
        these: the inverse kinematics, the planner, the driver.
        """
        return effective_joint_limits(self.joint_names, self.limits, self.actuators)

    @property
    def mechanism_limits(self) -> Tuple[JointLimit, ...]:
        """The joint limits alone (``limits.*``), without the drives' count limits.

        The mechanism of the paper: the workspace's ``strokes`` constraint sets use them.
        """
        return tuple(self.limits.joint(i, name) for i, name in enumerate(self.joint_names))


def effective_joint_limits(
    names: Sequence[str], limits: JointLimits, actuators: Sequence[Actuator]
) -> Tuple[JointLimit, ...]:
    """Joint limits intersected with what the drives' count limits allow, bound by bound.

    A drive's count limits [count_lower, count_upper] are the joint range between
    ``Actuator.from_counts`` of each (in either order: ``direction`` may be -1). Each position
    bound is the tighter of the joint limit and that, with its source: ``"joint limit"`` or
    ``"drive counts: <qc> qc"`` (the count limit that sets it). On a tie the joint limit is
    named. The range may come out empty; :func:`description_from_parameters` refuses that.

    Args:
        names: the joint names, in joint order.
        limits: the joint limits (``limits.*``).
        actuators: the drives, in joint order.
    """
    out = []
    for i, (name, a) in enumerate(zip(names, actuators)):
        base = limits.joint(i, name)
        ends = sorted(
            (
                (a.from_counts(a.count_lower), a.count_lower),
                (a.from_counts(a.count_upper), a.count_upper),
            )
        )
        (low_q, low_qc), (high_q, high_qc) = ends
        lower, lower_source = base.lower, JOINT_LIMIT
        if low_q > base.lower:
            lower, lower_source = low_q, f"{DRIVE_COUNTS}: {low_qc} qc"
        upper, upper_source = base.upper, JOINT_LIMIT
        if high_q < base.upper:
            upper, upper_source = high_q, f"{DRIVE_COUNTS}: {high_qc} qc"
        out.append(
            JointLimit(
                name,
                lower,
                upper,
                base.velocity,
                base.acceleration,
                base.unit,
                lower_source,
                upper_source,
            )
        )
    return tuple(out)


def default_description_path() -> Path:
    """Path of the robot.yaml shipped with hybrid_description.

    Looks in the installed share directory (via ament_index) first, then in the source tree
    next to this package (for use straight from a checkout).

    Raises:
        FileNotFoundError: in neither place.
    """
    candidates: List[Path] = []
    try:
        from ament_index_python.packages import get_package_share_directory

        candidates.append(
            Path(get_package_share_directory("hybrid_description")) / "config" / "robot.yaml"
        )
    except Exception:  # not installed through colcon / ament_index not available
        pass
    candidates.append(Path(__file__).resolve().parent.parent / "config" / "robot.yaml")
    for path in candidates:
        if path.is_file():
            return path
    raise FileNotFoundError(
        "hybrid_description/config/robot.yaml not found; looked in: "
        + ", ".join(str(p) for p in candidates)
    )


def read_parameters(path: PathLike) -> Dict[str, Any]:
    """Read a ROS 2 parameter file and return the flat ``{dotted.key: value}`` mapping.

    The file may hold the parameters under ``/**`` or under a node name (the first node
    entry is used); either way below ``ros__parameters``.

    Raises:
        DescriptionError: the file is empty or has no ``ros__parameters`` mapping.
        OSError: the file cannot be read.
    """
    import yaml

    text = Path(path).read_text(encoding="utf-8")
    data = yaml.safe_load(text)
    if not isinstance(data, Mapping) or not data:
        raise DescriptionError(["the file is empty or not a mapping"], str(path))
    node_key = "/**" if "/**" in data else next(iter(data))
    node = data[node_key]
    if not isinstance(node, Mapping) or "ros__parameters" not in node:
        raise DescriptionError([f"'{node_key}' has no 'ros__parameters' mapping"], str(path))
    return flatten_parameters(node["ros__parameters"])


def flatten_parameters(tree: Mapping[str, Any], prefix: str = "") -> Dict[str, Any]:
    """Flatten nested mappings into dotted keys, as ROS 2 does with parameter files."""
    flat: Dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten_parameters(value, name + "."))
        else:
            flat[name] = value
    return flat


def load_description(path: Optional[PathLike] = None) -> RobotDescription:
    """Load and validate a robot description file (default: the shipped robot.yaml).

    Raises:
        DescriptionError: every missing, out-of-range or inconsistent key, at once.
        FileNotFoundError: no ``path`` given and no shipped robot.yaml found.
    """
    source = Path(path) if path is not None else default_description_path()
    return description_from_parameters(read_parameters(source), str(source))


def _check_value(spec: ParameterSpec, value: Any, problems: List[str]) -> Any:
    """Check one value against its spec; append problems and return the normalised value."""
    kind = spec.element_kind

    def check_scalar(v: Any, where: str) -> Any:
        if kind == "string":
            if not isinstance(v, str) or not v:
                problems.append(f"{where} = {v!r}: expected a non-empty string")
            return v
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            problems.append(f"{where} = {v!r}: expected a number")
            return v
        if kind == "integer" and not float(v).is_integer():
            problems.append(f"{where} = {v!r}: expected an integer")
            return v
        if not math.isfinite(float(v)):
            problems.append(f"{where} = {v!r}: not finite")
            return v
        lo, hi = spec.lower, spec.upper
        if lo is not None and v < lo:
            problems.append(f"{where} = {v!r} is below its minimum {lo!r}")
        if hi is not None and v > hi:
            problems.append(f"{where} = {v!r} is above its maximum {hi!r}")
        return int(v) if kind == "integer" else float(v)

    if spec.is_array:
        if not isinstance(value, (list, tuple)):
            problems.append(f"{spec.name} = {value!r}: expected a list of {spec.length} values")
            return value
        if spec.length is not None and len(value) != spec.length:
            problems.append(f"{spec.name} has {len(value)} values, expected {spec.length}")
            return value
        return tuple(check_scalar(v, f"{spec.name}[{i}]") for i, v in enumerate(value))
    return check_scalar(value, spec.name)


def check_value(spec: ParameterSpec, value: Any) -> List[str]:
    """The problems of one value against its spec (type, length, range); empty if it fits.

    Each line names the key, e.g. ``geometry.d_b = 5.0 is above its maximum 1.0``.
    """
    problems: List[str] = []
    _check_value(spec, value, problems)
    return problems


def description_from_parameters(
    params: Mapping[str, Any], source: str = "<parameters>"
) -> RobotDescription:
    """Build a :class:`RobotDescription` from flat ``{dotted.key: value}`` parameters.

    Raises:
        DescriptionError: listing every missing, unknown-typed, out-of-range or inconsistent key.
    """
    problems: List[str] = []
    values: Dict[str, Any] = {}
    for spec in PARAMETER_SPECS:
        if spec.name not in params:
            problems.append(f"missing key '{spec.name}' ({spec.description})")
            continue
        values[spec.name] = _check_value(spec, params[spec.name], problems)
    unknown = sorted(k for k in params if k not in SPEC_BY_NAME)
    for key in unknown:
        problems.append(f"unknown key '{key}'")
    if problems:
        raise DescriptionError(problems, source)

    names = values["joint_names"]
    if tuple(names) != JOINT_NAMES:
        problems.append(
            f"joint_names = {list(names)}: expected {list(JOINT_NAMES)} (the conventions' order)"
        )
    for key in ("working_mode.delta_1", "working_mode.delta_2"):
        if values[key] not in (-1, 1):
            problems.append(f"{key} = {values[key]}: must be +1 or -1")
    lower, upper = values["limits.position_lower"], values["limits.position_upper"]
    for i, (lo, hi) in enumerate(zip(lower, upper)):
        if lo >= hi:
            problems.append(
                f"limits.position_lower[{i}] = {lo} is not below "
                f"limits.position_upper[{i}] = {hi} ({names[i]})"
            )
    for key in (
        "passive_limits.leg_ac_gamma_y",
        "passive_limits.leg_ac_gamma_x",
        "passive_limits.leg_b_gamma_y",
        "passive_limits.leg_b_gamma_x",
    ):
        lo, hi = values[key]
        if lo >= hi:
            problems.append(f"{key} = [{lo}, {hi}]: min must be below max")
    for i in range(JOINT_COUNT):
        direction = values["actuators.direction"][i]
        if direction not in (-1, 1):
            problems.append(
                f"actuators.direction[{i}] = {direction}: must be +1 or -1 ({names[i]})"
            )
        if values["actuators.count_lower"][i] >= values["actuators.count_upper"][i]:
            problems.append(
                f"actuators.count_lower[{i}] is not below actuators.count_upper[{i}] ({names[i]})"
            )
        screw_lead = values["actuators.screw_lead"][i]
        if (screw_lead > 0.0) != (i < 3):
            kind = "prismatic (screw_lead > 0)" if i < 3 else "revolute (screw_lead = 0)"
            problems.append(f"actuators.screw_lead[{i}] = {screw_lead}: {names[i]} is {kind}")
    if problems:
        raise DescriptionError(problems, source)

    geometry = Geometry(**{f: values[f"geometry.{f}"] for f in Geometry.__dataclass_fields__})
    limits = JointLimits(
        lower=lower,
        upper=upper,
        velocity=values["limits.velocity"],
        acceleration=values["limits.acceleration"],
    )
    passive = PassiveLimits(
        leg_ac_gamma_y=values["passive_limits.leg_ac_gamma_y"],
        leg_ac_gamma_x=values["passive_limits.leg_ac_gamma_x"],
        leg_b_gamma_y=values["passive_limits.leg_b_gamma_y"],
        leg_b_gamma_x=values["passive_limits.leg_b_gamma_x"],
        platform_min_z=values["passive_limits.platform_min_z"],
    )
    actuators = tuple(
        Actuator(
            joint=names[i],
            motor=values["actuators.motor"][i],
            counts_per_rev=values["actuators.counts_per_rev"][i],
            gear_ratio=values["actuators.gear_ratio"][i],
            screw_lead=values["actuators.screw_lead"][i],
            direction=values["actuators.direction"][i],
            zero_position=values["actuators.zero_position"][i],
            count_lower=values["actuators.count_lower"][i],
            count_upper=values["actuators.count_upper"][i],
            nominal_speed_rpm=values["actuators.nominal_speed_rpm"][i],
        )
        for i in range(JOINT_COUNT)
    )
    for lim in effective_joint_limits(names, limits, actuators):
        if lim.lower >= lim.upper:
            i = names.index(lim.name)
            a = actuators[i]
            problems.append(
                f"actuators.count_lower[{i}] = {a.count_lower} and actuators.count_upper[{i}] = "
                f"{a.count_upper} allow {lim.name} only outside its joint limits "
                f"[{limits.lower[i]}, {limits.upper[i]}] {lim.unit}: its effective range "
                f"[{lim.lower:.6g}, {lim.upper:.6g}] is empty"
            )
    if problems:
        raise DescriptionError(problems, source)
    home = HomePose(
        platform=values["home.platform"],
        wrist=values["home.wrist"],
        tool_roll=values["home.tool_roll"],
    )
    return RobotDescription(
        robot_name=values["robot_name"],
        joint_names=tuple(names),
        geometry=geometry,
        working_mode=(values["working_mode.delta_1"], values["working_mode.delta_2"]),
        limits=limits,
        passive_limits=passive,
        actuators=actuators,
        home=home,
        characteristic_length=values["characteristic_length"],
        source=source,
    )

"""The parameter schema of the robot description.

One table, :data:`PARAMETER_SPECS`, lists every key of ``config/robot.yaml`` with its type,
length, allowed range, unit and meaning. The loader validates a YAML file against it, and
the ROS nodes declare their parameters from it (with the same descriptions and ranges), so
the file, the validation and ``ros2 param describe`` can never disagree.

Keys are dotted paths below ``ros__parameters`` (``geometry.d_b``), exactly as ROS 2
flattens nested parameter files.

The nodes' own parameters (the driver's, the trajectory server's) are tables of the same specs
with a default each: :class:`NodeParameter`, made by :func:`node_parameter`, which reads the
kind from the default.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional, Tuple

__all__ = [
    "ParameterSpec",
    "PARAMETER_SPECS",
    "SPEC_BY_NAME",
    "JOINT_COUNT",
    "NodeParameter",
    "node_parameter",
]

#: Number of joints of the robot (three legs, three wrist joints, tool_roll).
JOINT_COUNT = 7

_PI = math.pi


@dataclass(frozen=True)
class ParameterSpec:
    """One key of the robot description.

    Attributes:
        name: dotted key below ``ros__parameters``.
        kind: ``double``, ``integer``, ``string`` or the array forms ``double[]``,
            ``integer[]``, ``string[]`` (and ``bool`` for the nodes' own parameters).
        description: meaning and unit, shown by ``ros2 param describe``.
        lower, upper: inclusive range of every (element) value; None for strings.
        length: required array length; None for scalars.
    """

    name: str
    kind: str
    description: str
    lower: Optional[float] = None
    upper: Optional[float] = None
    length: Optional[int] = None

    @property
    def is_array(self) -> bool:
        """True for the array kinds (``double[]``, ``integer[]``, ``string[]``)."""
        return self.kind.endswith("[]")

    @property
    def element_kind(self) -> str:
        """The kind of one value: ``double``, ``integer`` or ``string``."""
        return self.kind[:-2] if self.is_array else self.kind


#: Python type of a default -> the spec's kind.
_KINDS = {bool: "bool", int: "integer", float: "double", str: "string"}


@dataclass(frozen=True)
class NodeParameter:
    """One parameter of a node that is not part of the robot description.

    Attributes:
        spec: name, kind, description and inclusive range (as the robot description's keys).
        default: the value used when no parameter file or override sets it.
    """

    spec: ParameterSpec
    default: Any

    @property
    def name(self) -> str:
        """The parameter name."""
        return self.spec.name


def node_parameter(
    name: str,
    default: Any,
    description: str,
    lower: Optional[float] = None,
    upper: Optional[float] = None,
) -> NodeParameter:
    """A node parameter whose kind is that of ``default``.

    Args:
        name: the parameter name.
        default: a bool, int, float or str, or a non-empty list of one of them (the array
            kinds, e.g. ``[1, 2]`` is ``integer[]``).
        description: meaning and unit, shown by ``ros2 param describe``.
        lower: inclusive lower bound of every (element) value; None for none.
        upper: inclusive upper bound; None for none.

    Raises:
        KeyError: a default of another type (a table's mistake, found at import).
    """
    first = default[0] if isinstance(default, list) else default
    kind = _KINDS[type(first)]
    if isinstance(default, list):
        kind += "[]"
    return NodeParameter(ParameterSpec(name, kind, description, lower, upper), default)


def _d(name: str, lo: float, hi: float, text: str) -> ParameterSpec:
    return ParameterSpec(name, "double", text, lo, hi)


def _da(name: str, lo: float, hi: float, text: str, n: int = JOINT_COUNT) -> ParameterSpec:
    return ParameterSpec(name, "double[]", text, lo, hi, n)


def _ia(name: str, lo: int, hi: int, text: str, n: int = JOINT_COUNT) -> ParameterSpec:
    return ParameterSpec(name, "integer[]", text, lo, hi, n)


_INT32 = (-(2**31), 2**31 - 1)

PARAMETER_SPECS: Tuple[ParameterSpec, ...] = (
    ParameterSpec("robot_name", "string", "Name of the robot model."),
    ParameterSpec(
        "joint_names",
        "string[]",
        "The seven joint names in the stack's order: "
        "leg_a, leg_b, leg_c, wrist_1, wrist_2, wrist_3, tool_roll.",
        length=JOINT_COUNT,
    ),
    _d("geometry.d_a", -1.0, 1.0, "m. Base joint point of leg A: P1A = d_a j_b."),
    _d("geometry.d_b", 0.001, 1.0, "m. Base joint point of leg B: P1B = d_b i_b."),
    _d("geometry.d_c", -1.0, 1.0, "m. Base joint point of leg C: P1C = d_c j_b."),
    _d("geometry.p_a", -1.0, 1.0, "m. Platform joint point of leg A: P4A = P + p_a j."),
    _d("geometry.p_b", -1.0, 1.0, "m. Platform joint point of leg B: P5B = P + p_b i."),
    _d("geometry.p_c", -1.0, 1.0, "m. Platform joint point of leg C: P4C = P + p_c j."),
    _d("geometry.h_a", 0.0, 0.0, "m. Leg offset of leg A (ideal Exechon; only 0 is supported)."),
    _d("geometry.h_c", 0.0, 0.0, "m. Leg offset of leg C (ideal Exechon; only 0 is supported)."),
    _d(
        "geometry.l_12",
        0.0,
        0.0,
        "m. Offset l_12 of the paper (ideal Exechon; only 0 is supported).",
    ),
    _d("geometry.h_x", -1.0, 1.0, "m. Wrist centre S = P + h_x i + h_z k: component along i."),
    _d("geometry.h_z", -1.0, 1.0, "m. Wrist centre S = P + h_x i + h_z k: component along k."),
    _d("geometry.e_x_s", -2.0, 2.0, "m. Wrist centre S seen from the tool frame E, x component."),
    _d("geometry.e_z_s", -2.0, 2.0, "m. Wrist centre S seen from the tool frame E, z component."),
    _d("geometry.e_z_d", -2.0, 2.0, "m. Joint point P4D = (0, 0, e_z_d) in E (drawing only)."),
    _d(
        "geometry.theta_tool",
        -_PI,
        _PI,
        "rad. Angle Theta of the wrist output in E: rotation Ry(Theta).",
    ),
    ParameterSpec(
        "working_mode.delta_1", "integer", "Sign delta1 of the Exechon inverse (+1 or -1).", -1, 1
    ),
    ParameterSpec(
        "working_mode.delta_2", "integer", "Sign delta2 of the Exechon inverse (+1 or -1).", -1, 1
    ),
    _da(
        "limits.position_lower",
        -2 * _PI,
        2 * _PI,
        "Lower joint limits in joint order (m for legs, rad otherwise).",
    ),
    _da(
        "limits.position_upper",
        -2 * _PI,
        2 * _PI,
        "Upper joint limits in joint order (m for legs, rad otherwise).",
    ),
    _da("limits.velocity", 1e-6, 100.0, "Joint speed limits in joint order (m/s, rad/s)."),
    _da(
        "limits.acceleration",
        1e-6,
        1000.0,
        "Joint acceleration limits in joint order (m/s^2, rad/s^2).",
    ),
    _da(
        "passive_limits.leg_ac_gamma_y",
        -_PI / 2,
        _PI / 2,
        "rad. [min, max] of gamma_y = atan2(v_y, v_z) for legs A and C.",
        2,
    ),
    _da(
        "passive_limits.leg_ac_gamma_x",
        -_PI / 2,
        _PI / 2,
        "rad. [min, max] of gamma_x = atan2(v_x, v_z) for legs A and C.",
        2,
    ),
    _da(
        "passive_limits.leg_b_gamma_y",
        -_PI / 2,
        _PI / 2,
        "rad. [min, max] of gamma_y = atan2(v_y, v_z) for leg B.",
        2,
    ),
    _da(
        "passive_limits.leg_b_gamma_x",
        -_PI / 2,
        _PI / 2,
        "rad. [min, max] of gamma_x = atan2(v_x, v_z) for leg B.",
        2,
    ),
    _d(
        "passive_limits.platform_min_z",
        -1.0,
        1.0,
        "m. The platform origin must stay at OP_z >= this value.",
    ),
    ParameterSpec(
        "actuators.motor",
        "string[]",
        "Motor type of each joint's drive, in joint order.",
        length=JOINT_COUNT,
    ),
    _ia(
        "actuators.counts_per_rev",
        1,
        10_000_000,
        "Quadrature counts per motor revolution (4 x encoder lines), in joint order.",
    ),
    _da(
        "actuators.gear_ratio",
        1e-3,
        1e4,
        "Motor revolutions per screw (prismatic) or output (revolute) revolution.",
    ),
    _da(
        "actuators.screw_lead",
        0.0,
        1.0,
        "m of travel per screw revolution; 0 marks a revolute joint.",
    ),
    _ia(
        "actuators.direction",
        -1,
        1,
        "Sign of the device counts per positive joint motion (+1 or -1).",
    ),
    _da(
        "actuators.zero_position",
        -10.0,
        10.0,
        "Joint value (m or rad) at which the device counts are 0.",
    ),
    _ia(
        "actuators.count_lower",
        *_INT32,
        "Lower software position limit of each drive, qc (cuts the joint's effective limits).",
    ),
    _ia(
        "actuators.count_upper",
        *_INT32,
        "Upper software position limit of each drive, qc (cuts the joint's effective limits).",
    ),
    _da("actuators.nominal_speed_rpm", 1.0, 100_000.0, "Nominal motor speed, rpm."),
    _da(
        "home.platform",
        -2 * _PI,
        2 * _PI,
        "Home platform parameters (alpha rad, beta rad, h m).",
        3,
    ),
    _da("home.wrist", -2 * _PI, 2 * _PI, "Home wrist joints (theta1, theta2, theta3), rad.", 3),
    _d("home.tool_roll", -2 * _PI, 2 * _PI, "Home tool_roll, rad."),
    _d(
        "characteristic_length",
        1e-3,
        10.0,
        "m. Length that scales the Jacobian for the inverse condition number.",
    ),
)

#: The specs by dotted name.
SPEC_BY_NAME = {spec.name: spec for spec in PARAMETER_SPECS}

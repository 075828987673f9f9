"""Robot description of the 3+4 hybrid robot: the one owner of the robot model.

What is here:

* :class:`RobotDescription` and its parts (:class:`Geometry`, :class:`JointLimits` (the
  joint limits of robot.yaml), :class:`PassiveLimits`, :class:`Actuator` with the joint
  value <-> counts and velocity <-> rpm formulas, :class:`HomePose`), and
  :attr:`RobotDescription.joint_limits`, the **effective** limits every package checks: a
  :class:`JointLimit` per joint, the joint limits cut to the drives' count limits, each
  position bound with its source (:data:`JOINT_LIMIT` or :data:`DRIVE_COUNTS`, computed by
  :func:`effective_joint_limits`; :meth:`JointLimit.violation` words a value outside), and
  :data:`JOINT_NAMES` / :data:`JOINT_COUNT`, the joint order of every joint vector;
* loading: :func:`load_description` (a robot.yaml, default :func:`default_description_path`),
  :func:`read_parameters` / :func:`flatten_parameters` (ROS 2 parameter files) and
  :func:`description_from_parameters` (flat parameters, e.g. a node's);
* the schema every key is validated against: :data:`PARAMETER_SPECS` of :class:`ParameterSpec`;
  :class:`NodeParameter` and :func:`node_parameter`, a spec with a default, the entries of the
  nodes' own parameter tables (the driver's, the trajectory server's);
* :class:`DescriptionError`, the one error type of a bad description, a
  :class:`ParameterError` (any node parameter refused at start-up);
* :func:`check_value`, the check of one value against its spec.

Submodules not imported here: :mod:`hybrid_description.hermite` (the cubic Hermite between PVT
knots, vectorised, numpy only: the planner and the driver evaluate the drives' interpolation
with it), :mod:`hybrid_description.ros_parameters` (declares the description as ROS 2
parameters; imports rclpy and rcl_interfaces), :mod:`hybrid_description.command_line` (the
``-p`` assignments of a ROS command line and their types) and :mod:`hybrid_description.urdf`
(the URDF generator, ``generate_urdf``).

>>> from hybrid_description import load_description
>>> desc = load_description()          # the shipped config/robot.yaml
>>> desc.geometry.d_b
0.18
"""

from .description import (
    DRIVE_COUNTS,
    JOINT_LIMIT,
    JOINT_NAMES,
    Actuator,
    Geometry,
    HomePose,
    JointLimit,
    JointLimits,
    PassiveLimits,
    RobotDescription,
    check_value,
    default_description_path,
    description_from_parameters,
    effective_joint_limits,
    flatten_parameters,
    load_description,
    read_parameters,
)
from .errors import DescriptionError, ParameterError
from .parameters import (
    JOINT_COUNT,
    PARAMETER_SPECS,
    NodeParameter,
    ParameterSpec,
    node_parameter,
)

__all__ = [
    "DRIVE_COUNTS",
    "JOINT_COUNT",
    "JOINT_LIMIT",
    "JOINT_NAMES",
    "PARAMETER_SPECS",
    "Actuator",
    "DescriptionError",
    "Geometry",
    "HomePose",
    "JointLimit",
    "JointLimits",
    "NodeParameter",
    "ParameterError",
    "ParameterSpec",
    "PassiveLimits",
    "RobotDescription",
    "check_value",
    "default_description_path",
    "description_from_parameters",
    "effective_joint_limits",
    "flatten_parameters",
    "load_description",
    "node_parameter",
    "read_parameters",
]

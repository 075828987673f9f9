"""The trajectory_server's own parameters: one table of names, types, ranges and defaults.

:data:`SERVER_PARAMETERS` lists every parameter of the ``trajectory_server`` node that is not
part of the robot description (the node declares every robot.yaml key too, read-only, as
``ik_server`` does). Each entry is a :class:`hybrid_description.NodeParameter` (a
:class:`~hybrid_description.ParameterSpec`: type, range, description; with its default). The
node declares its parameters from this table, and ``config/trajectory_server.yaml`` is checked
against it by the tests, so the two cannot disagree. :class:`ServerConfig` holds the values,
with the checks that go beyond one range (a default period of whole milliseconds, default time
laws the planner knows).

No rclpy import: the table, the configuration and its checks are unit-tested directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

from hybrid_description import NodeParameter, ParameterError, node_parameter

__all__ = [
    "ServerParameter",
    "SERVER_PARAMETERS",
    "PARAMETER_DEFAULTS",
    "ServerConfig",
    "whole_milliseconds",
]

#: One parameter of the trajectory_server node: its spec (name, type, description, inclusive
#: range, as the robot description's keys) and its default (the value used when no parameter
#: file or override sets it). The table's entries are made by ``node_parameter``, which
#: reads the kind from the default.
ServerParameter = NodeParameter
_param = node_parameter


#: The server's own parameters (the robot description supplies joints, limits, geometry).
SERVER_PARAMETERS: Tuple[ServerParameter, ...] = (
    _param(
        "default_velocity_scaling",
        1.0,
        "Fraction of every joint's velocity limit for a goal whose velocity_scaling is 0.",
        1e-6,
        1.0,
    ),
    _param(
        "default_acceleration_scaling",
        1.0,
        "Fraction of every joint's acceleration limit for a goal whose acceleration_scaling is 0.",
        1e-6,
        1.0,
    ),
    _param(
        "default_linear_time_law",
        "cubic",
        "Time law of a MoveLinear goal (and plan_linear request) with an empty time_law: "
        "cubic, quintic or toppra.",
    ),
    _param(
        "default_joint_time_law",
        "cubic",
        "Time law of a MoveJoints goal with an empty time_law: cubic, quintic or ruckig.",
    ),
    _param(
        "default_period",
        0.01,
        "s. PVT knot spacing of a goal whose period is 0; a whole number of ms.",
        0.001,
        0.255,
    ),
    _param(
        "min_inverse_condition",
        0.01,
        "Smallest inverse condition number (0 = singular, 1 = isotropic) allowed anywhere on "
        "a planned path.",
        0.0,
        0.99,
    ),
    _param(
        "max_cartesian_speed",
        0.0,
        "m/s. Largest tool0 speed of a MoveLinear motion; 0 = no Cartesian limit.",
        0.0,
        10.0,
    ),
    _param(
        "max_cartesian_acceleration",
        0.0,
        "m/s^2. Largest tool0 acceleration of a MoveLinear motion; 0 = no Cartesian limit.",
        0.0,
        100.0,
    ),
    _param(
        "goal_position_tolerance",
        0.0005,
        "m. Largest distance of the measured tool0 position from the goal at the end.",
        1e-7,
        0.1,
    ),
    _param(
        "goal_orientation_tolerance",
        0.005,
        "rad. Largest angle between the measured tool0 orientation and the goal at the end.",
        1e-7,
        math.pi,
    ),
    _param(
        "goal_joint_tolerance_linear",
        0.0001,
        "m. Largest |measured - goal| of a prismatic joint (the legs) at the end.",
        1e-8,
        0.1,
    ),
    _param(
        "goal_joint_tolerance_angular",
        0.001,
        "rad. Largest |measured - goal| of a revolute joint at the end.",
        1e-8,
        1.0,
    ),
    _param(
        "settle_timeout",
        0.5,
        "s. After the driver's FINISHED, how long the measured joints may take to come "
        "inside the goal tolerances.",
        0.0,
        10.0,
    ),
    _param(
        "start_delay",
        1.0,
        "s. header.stamp of a published trajectory = now + start_delay: the driver counts it "
        "as the start time and needs >= 0.3 s to prepare the drives (more after a long "
        "set-up: see refusal_retries).",
        0.3,
        10.0,
    ),
    _param(
        "refusal_retries",
        2,
        "How often a trajectory the driver refused before sending any of it, for a reason a "
        "later start cures, is published again, each time stamped twice as far ahead (the "
        "driver skips the points due within its set-up allowance, up to 1 s, and refuses the "
        "jump); 0 = never.",
        0,
        5,
    ),
    _param(
        "joint_states_timeout",
        1.0,
        "s. Longest wait for a joint_states message (the start state) after a goal arrives.",
        0.01,
        60.0,
    ),
    _param(
        "driver_timeout",
        3.0,
        "s. Longest wait for the driver: its get_state and halt services, and its first "
        "motion status about a published trajectory.",
        0.1,
        60.0,
    ),
    _param(
        "finish_timeout",
        3.0,
        "s. Longest wait for the driver's end of a motion after its planned end.",
        0.1,
        60.0,
    ),
    _param(
        "feedback_rate",
        10.0,
        "Hz. Rate of the action feedback while a goal runs.",
        0.1,
        100.0,
    ),
    _param(
        "joint_states_topic",
        "joint_states",
        "Topic of the measured joints (sensor_msgs/JointState); relative to the namespace.",
    ),
    _param(
        "trajectory_topic",
        "epos2_driver/joint_trajectory",
        "Topic the driver takes trajectories on (trajectory_msgs/JointTrajectory, reliable); "
        "relative to the namespace.",
    ),
    _param(
        "motion_status_topic",
        "epos2_driver/motion_status",
        "The driver's motion status (hybrid_interfaces/MotionStatus, transient local); "
        "relative to the namespace.",
    ),
    _param(
        "halt_service",
        "epos2_driver/halt",
        "The driver's halt service (std_srvs/Trigger), called when a goal is canceled; "
        "relative to the namespace.",
    ),
    _param(
        "driver_state_service",
        "epos2_driver/get_state",
        "The driver's lifecycle get_state service (lifecycle_msgs/GetState); relative to "
        "the namespace.",
    ),
)

#: Default value of every server parameter, by name.
PARAMETER_DEFAULTS: Dict[str, Any] = {p.name: p.default for p in SERVER_PARAMETERS}

#: Tolerance of the whole-millisecond test, s.
_MS_TOLERANCE = 1e-9


def whole_milliseconds(seconds: float) -> Optional[int]:
    """The number of milliseconds in ``seconds`` if it is a whole number of them, else None."""
    if not math.isfinite(seconds):
        return None
    ms = round(seconds * 1000.0)
    if abs(seconds - ms / 1000.0) > _MS_TOLERANCE:
        return None
    return int(ms)


@dataclass(frozen=True)
class ServerConfig:
    """The server's parameter values (see :data:`SERVER_PARAMETERS` for each meaning and unit).

    Build it with :meth:`from_values`, which checks what one range cannot say.
    """

    default_velocity_scaling: float = PARAMETER_DEFAULTS["default_velocity_scaling"]
    default_acceleration_scaling: float = PARAMETER_DEFAULTS["default_acceleration_scaling"]
    default_linear_time_law: str = PARAMETER_DEFAULTS["default_linear_time_law"]
    default_joint_time_law: str = PARAMETER_DEFAULTS["default_joint_time_law"]
    default_period: float = PARAMETER_DEFAULTS["default_period"]
    min_inverse_condition: float = PARAMETER_DEFAULTS["min_inverse_condition"]
    max_cartesian_speed: float = PARAMETER_DEFAULTS["max_cartesian_speed"]
    max_cartesian_acceleration: float = PARAMETER_DEFAULTS["max_cartesian_acceleration"]
    goal_position_tolerance: float = PARAMETER_DEFAULTS["goal_position_tolerance"]
    goal_orientation_tolerance: float = PARAMETER_DEFAULTS["goal_orientation_tolerance"]
    goal_joint_tolerance_linear: float = PARAMETER_DEFAULTS["goal_joint_tolerance_linear"]
    goal_joint_tolerance_angular: float = PARAMETER_DEFAULTS["goal_joint_tolerance_angular"]
    settle_timeout: float = PARAMETER_DEFAULTS["settle_timeout"]
    start_delay: float = PARAMETER_DEFAULTS["start_delay"]
    refusal_retries: int = PARAMETER_DEFAULTS["refusal_retries"]
    joint_states_timeout: float = PARAMETER_DEFAULTS["joint_states_timeout"]
    driver_timeout: float = PARAMETER_DEFAULTS["driver_timeout"]
    finish_timeout: float = PARAMETER_DEFAULTS["finish_timeout"]
    feedback_rate: float = PARAMETER_DEFAULTS["feedback_rate"]
    joint_states_topic: str = PARAMETER_DEFAULTS["joint_states_topic"]
    trajectory_topic: str = PARAMETER_DEFAULTS["trajectory_topic"]
    motion_status_topic: str = PARAMETER_DEFAULTS["motion_status_topic"]
    halt_service: str = PARAMETER_DEFAULTS["halt_service"]
    driver_state_service: str = PARAMETER_DEFAULTS["driver_state_service"]

    @classmethod
    def from_values(
        cls,
        values: Mapping[str, Any],
        linear_time_laws: Sequence[str],
        joint_time_laws: Sequence[str],
        source: str = "<parameters>",
    ) -> ServerConfig:
        """The configuration from declared values (defaults for the keys not given).

        Args:
            values: ``{name: value}`` of :data:`SERVER_PARAMETERS` (ranges already checked).
            linear_time_laws: the time laws of MoveLinear (the planner's ``LINEAR_TIME_LAWS``).
            joint_time_laws: those of MoveJoints (``JOINT_TIME_LAWS``).
            source: where the values come from, for the error (e.g. ``"of node /x"``).

        Raises:
            ParameterError: an unknown key, ``default_period`` not a whole number of ms, a
                default time law the planner does not know, an empty topic or service name
                (one line per problem, each naming the key).
        """
        problems: List[str] = []
        known = {p.name for p in SERVER_PARAMETERS}
        problems += [
            f"{k}: not a parameter of trajectory_server" for k in values if k not in known
        ]
        merged = {**PARAMETER_DEFAULTS, **{k: v for k, v in values.items() if k in known}}
        if whole_milliseconds(float(merged["default_period"])) is None:
            problems.append(
                f"default_period = {merged['default_period']}: must be a whole number of "
                "milliseconds (EPOS2 PVT steps are 1..255 ms)"
            )
        for key, laws in (
            ("default_linear_time_law", linear_time_laws),
            ("default_joint_time_law", joint_time_laws),
        ):
            if merged[key] not in laws:
                problems.append(f"{key} = {merged[key]!r}: must be one of {', '.join(laws)}")
        for key in (
            "joint_states_topic",
            "trajectory_topic",
            "motion_status_topic",
            "halt_service",
            "driver_state_service",
        ):
            if not str(merged[key]).strip():
                problems.append(f"{key}: must not be empty")
        if problems:
            raise ParameterError(problems, source)
        fields: Dict[str, Any] = {}
        for p in SERVER_PARAMETERS:
            value = merged[p.name]
            fields[p.name] = float(value) if p.spec.kind == "double" else value
        return cls(**fields)

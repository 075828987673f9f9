"""Motion generation of the 3+4 hybrid robot: from "move the tool there" to validated PVT knots.

Public API::

    from hybrid_kinematics import load_robot
    from hybrid_trajectory import plan_linear, plan_joints
    robot = load_robot()
    plan = plan_linear(robot, start_T, goal_T, tool_roll=0.0, velocity_scaling=1.0,
                       acceleration_scaling=1.0, period=0.01, time_law="cubic")
    plan.times, plan.positions, plan.velocities, plan.accelerations, plan.duration
    msg = plan.to_joint_trajectory()        # trajectory_msgs/JointTrajectory, 7 names

What is here (no ROS node import; the node is :mod:`hybrid_trajectory.trajectory_server`):

* :func:`plan_linear` (the paper's straight-line tool motion, Eq. 32 to 35),
  :func:`plan_waypoints` (stop-and-go through several poses) and :func:`plan_joints`
  (joint-space point-to-point, all joints arriving together), each returning a :class:`Plan`;
* the time laws (:mod:`~hybrid_trajectory.time_laws`: the paper's cubic, a quintic, TOPP-RA's
  time-optimal one, Ruckig's jerk-limited one);
* the exceptions (:mod:`~hybrid_trajectory.errors`), all :class:`TrajectoryError`: every
  infeasible plan a :class:`PlanningError`, a :class:`ValueError`.
"""

from .errors import (
    BranchJumpError,
    InvalidRequestError,
    LimitExceededError,
    PlanningError,
    SingularPathError,
    TrajectoryError,
    UnreachablePathError,
)
from .plan import Plan
from .planner import (
    JOINT_TIME_LAWS,
    LINEAR_TIME_LAWS,
    plan_joints,
    plan_linear,
    plan_waypoints,
)

__all__ = [
    "JOINT_TIME_LAWS",
    "LINEAR_TIME_LAWS",
    "BranchJumpError",
    "InvalidRequestError",
    "LimitExceededError",
    "Plan",
    "PlanningError",
    "SingularPathError",
    "TrajectoryError",
    "UnreachablePathError",
    "plan_joints",
    "plan_linear",
    "plan_waypoints",
]

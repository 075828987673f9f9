# Parameters of the trajectory_server node (ROS 2 parameter file). The values are the defaults
# of the table hybrid_trajectory/server_parameters.py (SERVER_PARAMETERS), which also holds the
# ranges; the tests check this file against it. docs/trajectory.md explains every key.
# Use together with the robot description, which supplies joint_names, limits.* and geometry.*
# (the model the server plans with):
#   trajectory_server --ros-args \
#     --params-file <share>/hybrid_description/config/robot.yaml \
#     --params-file <share>/hybrid_trajectory/config/trajectory_server.yaml \
#     -p goal_position_tolerance:=0.001
# The key is /** (as in robot.yaml and epos2_driver.yaml): the file applies whatever the node's
# name and namespace, and a -p given after --params-file wins over it.
/**:
  ros__parameters:
    default_velocity_scaling: 1.0       # (0, 1], for a goal with velocity_scaling 0
    default_acceleration_scaling: 1.0   # (0, 1], for a goal with acceleration_scaling 0
    default_linear_time_law: "cubic"    # MoveLinear / plan_linear with an empty time_law: cubic, quintic, toppra
    default_joint_time_law: "cubic"     # MoveJoints with an empty time_law: cubic, quintic, ruckig
    default_period: 0.01                # s, PVT knot spacing for a goal with period 0 (whole ms, 1..255 ms)
    min_inverse_condition: 0.01         # smallest inverse condition allowed on a path (0 = singular)
    max_cartesian_speed: 0.0            # m/s, tool0 speed limit of MoveLinear; 0 = off
    max_cartesian_acceleration: 0.0     # m/s^2, tool0 acceleration limit of MoveLinear; 0 = off
    goal_position_tolerance: 0.0005     # m, measured tool0 position vs goal at the end
    goal_orientation_tolerance: 0.005   # rad, measured tool0 orientation vs goal at the end
    goal_joint_tolerance_linear: 0.0001 # m, each leg (prismatic joint) vs goal at the end
    goal_joint_tolerance_angular: 0.001 # rad, each revolute joint vs goal at the end
    settle_timeout: 0.5                 # s, after FINISHED: time for the joints to come inside the tolerances
    start_delay: 1.0                    # s, header.stamp = now + start_delay (the driver allows itself 0.3..1 s)
    refusal_retries: 2                  # a trajectory the driver refused for a late start is sent again, stamped 2x, 4x further ahead
    joint_states_timeout: 1.0           # s, longest wait for the start state on joint_states
    driver_timeout: 3.0                 # s, driver services and its first status about a trajectory
    finish_timeout: 3.0                 # s, longest wait for FINISHED after the planned end
    feedback_rate: 10.0                 # Hz, action feedback
    joint_states_topic: "joint_states"  # relative: /joint_states, or /robot1/joint_states under a namespace
    # The driver's names, relative: under -r __ns:=/robot1 the server talks to /robot1/epos2_driver.
    trajectory_topic: "epos2_driver/joint_trajectory"
    motion_status_topic: "epos2_driver/motion_status"
    halt_service: "epos2_driver/halt"
    driver_state_service: "epos2_driver/get_state"

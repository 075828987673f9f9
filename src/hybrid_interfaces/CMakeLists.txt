cmake_minimum_required(VERSION 3.8)
project(hybrid_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(action_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(sensor_msgs REQUIRED)
find_package(std_msgs REQUIRED)
find_package(trajectory_msgs REQUIRED)
find_package(unique_identifier_msgs REQUIRED)

# Actions need action_msgs (GoalInfo, GoalStatus) and unique_identifier_msgs (the goal UUID)
# for the generated SendGoal / GetResult services and the feedback message.
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/MotionStatus.msg"
  "srv/ComputeIK.srv"
  "srv/ComputeFK.srv"
  "srv/PlanLinear.srv"
  "srv/InjectEmcy.srv"
  "srv/InjectStop.srv"
  "action/MoveLinear.action"
  "action/MoveJoints.action"
  DEPENDENCIES
    action_msgs
    builtin_interfaces
    geometry_msgs
    sensor_msgs
    std_msgs
    trajectory_msgs
    unique_identifier_msgs
)

ament_export_dependencies(rosidl_default_runtime)

ament_package()

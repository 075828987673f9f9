<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hybrid_description</name>
  <version>0.1.0</version>
  <description>Robot description (parameters, URDF generator) of the 3+4 hybrid robot.</description>
  <maintainer email="maintainers@exechon-robotics.org">Exechon Robotics Maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- read_parameters (the robot.yaml parser) -->
  <exec_depend>python3-yaml</exec_depend>
  <!-- hermite (the cubic between PVT knots, vectorised) -->
  <exec_depend>python3-numpy</exec_depend>
  <!-- default_description_path (the installed share directory) -->
  <exec_depend>ament_index_python</exec_depend>
  <!-- only for hybrid_description.ros_parameters (nodes that declare the description) -->
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

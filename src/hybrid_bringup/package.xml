<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hybrid_bringup</name>
  <version>0.1.0</version>
  <description>Bring-up of the 3+4 hybrid robot stack from one YAML file, the paper's straight-line experiment end to end through DDS and CAN on simulated drives (demo), and rosbag2 MCAP bag record, info and replay tools.</description>
  <maintainer email="maintainers@exechon-robotics.org">Exechon Robotics Maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- imported (tests/hybrid_bringup/test_bringup_package.py checks these against the imports) -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>hybrid_interfaces</exec_depend>
  <exec_depend>hybrid_kinematics</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-ruamel.yaml</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <!-- the demo's report: plots, the kinematics, the description's scalings, the driver's
       protocol codecs (PVT records, EMCY codes, PDO layout) -->
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>hybrid_description</exec_depend>
  <exec_depend>epos2_driver</exec_depend>

  <!-- started, not imported: bringup and the demo run their executables -->
  <exec_depend>epos2_sim</exec_depend>
  <exec_depend>hybrid_trajectory</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <!-- the bag round-trip test opens the bags with the mcap library's reader too -->
  <test_depend>python3-mcap-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

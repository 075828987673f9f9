<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>epos2_sim</name>
  <version>0.1.0</version>
  <description>
    Simulated Maxon EPOS2 drives (CiA 402, Interpolated Position Mode, PDOs, SDO server, EMCY,
    heartbeat, fault injection) on python-can's virtual bus or SocketCAN, as a separate process
    (epos2_sim) or together with the driver node (epos2_driver_sim). For development and tests;
    not installed on a robot.
  </description>
  <maintainer email="maintainers@exechon-robotics.org">Exechon Robotics Maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- exactly what the modules import (checked by tests/epos2_driver/test_epos2_package_deps.py):
       the protocol, bus and node of the driver; the description (joint scalings); the
       kinematics (the drives start at the home pose); rclpy and hybrid_interfaces
       (epos2_driver_sim, its InjectEmcy service); canopen;
       python-can (sim_bus: the simulated SocketCAN interface is a python-can virtual bus). -->
  <exec_depend>epos2_driver</exec_depend>
  <exec_depend>hybrid_description</exec_depend>
  <exec_depend>hybrid_kinematics</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>hybrid_interfaces</exec_depend>
  <exec_depend>python3-can</exec_depend>
  <!-- canopen (LocalNode, the SDO server of each simulated drive): the rosdep pip key, as in
       epos2_driver; requirements.txt pins 2.4.1. -->
  <exec_depend>canopen-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

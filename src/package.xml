<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tigerbug</name>
  <version>0.1.0</version>
  <description>ROS-free core library of the TigerBug hexapod: robot model, kinematics, gaits, SSC-32 protocol and emulator, simulation; and the `tigerbug` command.</description>
  <maintainer email="tigerbug@example.com">TigerBug developers</maintainer>
  <license>MIT</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-serial</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

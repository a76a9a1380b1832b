<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tigerbug</name>
  <version>0.1.0</version>
  <description>ROS-free core library of the TigerBug hexapod: robot model, kinematics, gaits, SSC-32 protocol and emulator, simulation; and the `tigerbug` command.</description>
  <maintainer email="tigerbug@example.com">TigerBug developers</maintainer>
  <license>MIT</license>

  <!-- tigerbug: the pure core (no ROS) -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-serial</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-mujoco-pip</exec_depend>

  <!-- tigerbug.ros: the rclpy glue of the nodes -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>

  <!-- tigerbug.cli: the `tigerbug` command (up, run, record, report, demo, experiment, tune) -->
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>tigerbug_msgs</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>

  <!-- tigerbug.tune: `tigerbug tune`, gait-parameter optimisation (nevergrad; Dask for clusters).
       nevergrad, dask and distributed have no rosdep key (ros/rosdistro rosdep/python.yaml), and a
       key that does not exist makes `rosdep install` fail for every package of the workspace: they
       are not declared here. Pinned in requirements.txt; README "With a full ROS 2 Jazzy install"
       installs them with pip. -->

  <!-- test support (src/test_support/tigerbug_testing, not installed) and the code checks -->
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-pytest-xdist</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-ruff-pip</test_depend>
  <test_depend>python3-mypy</test_depend>
  <!-- import-linter (the layer contracts) has no rosdep key: pinned in requirements.txt, installed
       with pip as the README says. -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

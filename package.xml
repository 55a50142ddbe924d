<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>roll_predictor</name>
  <version>0.1.0</version>
  <description>
    Real-time rollover prediction for heavy trucks: a 3-DOF yaw-roll vehicle model, a Kalman
    filter on IMU and speed data, horizon prediction of the lateral load transfer ratio and
    time to rollover, and rollover warnings, as a ROS 2 Jazzy node with rosbag replay.
  </description>
  <maintainer email="roll-predictor@example.com">roll_predictor maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- compiled kernels (optional: without it the same arithmetic runs in numpy). -->
  <exec_depend>python3-numba</exec_depend>
  <!-- filterpy has no Debian/Ubuntu package; rosdep's pip-installer key convention. -->
  <exec_depend>python3-filterpy-pip</exec_depend>
  <!-- rosbag2 reading/writing without a ROS install (pure Python). -->
  <exec_depend>python3-rosbags-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

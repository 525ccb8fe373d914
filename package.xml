<?xml version="1.0"?>
<package format="3">
  <name>kiwi_controller</name>
  <version>0.1.0</version>
  <description>
    Kinematic and dynamic limits of a three-omniwheel (kiwi drive) robot, after G. Szayer,
    "Kinematic and Dynamic Limits of Holonomic Mobile Robots" (2017): exact velocity,
    friction, motor-torque and tip-over reserves, a command limiter, and a design tool.
  </description>
  <maintainer email="maintainers@kiwi-controller.dev">kiwi_controller maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>

  <depend>eigen</depend>
  <depend>yaml-cpp</depend>
  <depend>roscpp</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>diagnostic_updater</depend>
  <depend>rosgraph_msgs</depend>
  <depend>tf2</depend>
  <depend>tf2_ros</depend>
  <depend>urdfdom</depend>
  <depend>libmrpt-dev</depend>  <!-- MRPT 2.5 nav (Debian: libmrpt-nav-dev) -->

  <exec_depend>rviz</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>gtest</test_depend>
  <test_depend>xvfb</test_depend>
  <test_depend>imagemagick</test_depend>
  <test_depend>python3-rviz</test_depend>
  <test_depend>python3-pil</test_depend>
  <test_depend>rostest</test_depend>
</package>

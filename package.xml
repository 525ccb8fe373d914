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

  <!-- Dependencies by their rosdep keys (Debian's package in the comment where it differs). -->
  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>

  <depend>eigen</depend>                   <!-- libeigen3-dev -->
  <depend>yaml-cpp</depend>                <!-- libyaml-cpp-dev -->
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
  <depend>actionlib</depend>              <!-- libactionlib-dev; the planners' NavigateTo server -->
  <depend>actionlib_msgs</depend>
  <!-- the node's live friction parameters (cfg/Friction.cfg); Debian:
       libdynamic-reconfigure-config-init-mutex-dev, python3-dynamic-reconfigure -->
  <depend>dynamic_reconfigure</depend>
  <!-- urdfdom: the node parses robot_description. Debian's liburdfdom-dev installs urdfdom's
       package.xml, so rospack and catkin_lint know it by that name (the ROS 1 rosdep key,
       liburdfdom-dev, would leave find_package(urdfdom) without a build_depend). -->
  <depend>urdfdom</depend>
  <depend>libconsole-bridge-dev</depend>   <!-- urdfdom's logger, read by the node -->
  <depend>mrpt</depend>                    <!-- libmrpt-dev; MRPT 2.5 nav (Debian: libmrpt-nav-dev) -->
  <depend>benchmark</depend>               <!-- libbenchmark-dev; kiwi_core_bench -->
  <depend>libpng-dev</depend>              <!-- map_server maps' PNG images (src/world) -->

  <exec_depend>roslaunch</exec_depend>  <!-- launch/ -->
  <exec_depend>rviz</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>  <!-- scripts/kiwi_design_plot.py -->
  <exec_depend>python3-can</exec_depend>  <!-- kiwi_controller.can_udp_bus, the python-can interface -->

  <test_depend>gtest</test_depend>         <!-- libgtest-dev -->
  <test_depend>rostest</test_depend>
  <test_depend>rospy</test_depend>
  <test_depend>rosbag</test_depend>
  <test_depend>rosnode</test_depend>
  <test_depend>rosgraph</test_depend>
  <test_depend>tf2_msgs</test_depend>
  <test_depend>rviz</test_depend>          <!-- rviz.srv (Debian: python3-rviz) -->
  <test_depend>python3-yaml</test_depend>
  <test_depend>python3-pil</test_depend>
  <test_depend>xvfb</test_depend>
  <test_depend>imagemagick</test_depend>
  <test_depend>can-utils</test_depend>     <!-- log2asc reads python-can's logs -->
</package>

cmake_minimum_required(VERSION 3.18)  # cmake_language(DEFER) in src/testing; Debian 12 has 3.25
project(kiwi_controller LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_compile_options(-Wall -Wextra)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
# Installed executables (lib/kiwi_controller/) and libraries (lib/) find the package's
# libraries relative to themselves ($ORIGIN/.. and $ORIGIN), also where install/setup.bash's
# LD_LIBRARY_PATH is not set (a service, a binary with file capabilities).
set(CMAKE_INSTALL_RPATH "$ORIGIN/..;$ORIGIN")

# ROS is used by the folders that hold nodes (node, sim, world, planners, phase_space,
# ros_common); core, estimation, urdf_model, can, master, loop, firmware and the tools below are ROS-free.
set(KIWI_ROS_COMPONENTS roscpp std_msgs geometry_msgs nav_msgs sensor_msgs visualization_msgs
  diagnostic_msgs diagnostic_updater rosgraph_msgs tf2 tf2_ros actionlib actionlib_msgs dynamic_reconfigure)
find_package(catkin REQUIRED COMPONENTS ${KIWI_ROS_COMPONENTS} message_generation)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(Threads REQUIRED)

# The package's own headers, then the external ones as system headers (their warnings are
# not ours). ROS headers are in the path of every folder; the ROS-free folders simply do
# not include them.
include_directories(include firmware/include)
include_directories(SYSTEM ${catkin_INCLUDE_DIRS})

# The package's Python modules (python/kiwi_controller/, setup.py): the python-can interface
# for the userspace bus. Before generate_messages(), which then adds kiwi_controller.msg to it.
catkin_python_setup()

add_message_files(FILES HalfSpace.msg Limits.msg WheelStates.msg WheelSlip.msg TipOver.msg)
add_action_files(FILES NavigateTo.action)
generate_messages(DEPENDENCIES std_msgs geometry_msgs actionlib_msgs)
# The node's live friction parameters: kiwi_controller/FrictionConfig.h and
# kiwi_controller.cfg.FrictionConfig (docs/node.md, Dynamic reconfigure).
generate_dynamic_reconfigure_options(cfg/Friction.cfg)

catkin_package(
  INCLUDE_DIRS include firmware/include
  LIBRARIES kiwi_core kiwi_estimation kiwi_can
  CATKIN_DEPENDS ${KIWI_ROS_COMPONENTS} message_runtime
  DEPENDS EIGEN3
)

# The tools find their data as installed, share/kiwi_controller/ beside lib/kiwi_controller/
# (include/kiwi_controller/common/package_paths.hpp); the devel space gets the same layout
# through a link to the source tree's config/.
set(KIWI_DEVEL_SHARE_DIR ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_SHARE_DESTINATION})
file(MAKE_DIRECTORY ${KIWI_DEVEL_SHARE_DIR})
file(REMOVE ${KIWI_DEVEL_SHARE_DIR}/config)
execute_process(COMMAND ${CMAKE_COMMAND} -E create_symlink ${PROJECT_SOURCE_DIR}/config ${KIWI_DEVEL_SHARE_DIR}/config)

# One folder per concern; each CMakeLists.txt defines exactly that folder's targets.
add_subdirectory(firmware/src)    # servo-amplifier firmware (C99); its host tests: test/firmware
add_subdirectory(python)          # Python modules' devel-space entry points (python-can interface)
add_subdirectory(src/core)        # limits core: model, half-spaces, reserves, limiter (Eigen only)
add_subdirectory(src/estimation)  # IMU slip detector, friction estimate, IMU-aided odometry (Eigen only)
add_subdirectory(src/robot_yaml)  # robot YAML files → the core's flat config (yaml-cpp)
add_subdirectory(src/urdf_model)  # URDF → the core's kinematic tree for mass properties (urdfdom)
add_subdirectory(src/can)         # CAN transports: SocketCAN, userspace UDP bus, in-process bus
add_subdirectory(src/testing)     # test doubles: scripted and fault-injecting transports
add_subdirectory(src/master)      # CANopen master and the drive controller (limiter → wheels)
add_subdirectory(src/loop)        # the real-time control loop: schedule, statistics, timing report
add_subdirectory(src/ros_common)  # rosparam → robot parameters, shared by the nodes
add_subdirectory(src/phase_space) # phase-space markers for rviz, demo publisher
add_subdirectory(src/node)        # kiwi_controller_node
add_subdirectory(src/sim)         # simulator: plant, simulated amplifiers, kiwi_sim node
add_subdirectory(src/world)       # the simulated world (walls, laser), kiwi_world_sim node
add_subdirectory(src/planners)    # DWA and MRPT ND local planners, their nodes and benchmark
add_subdirectory(src/design)      # kiwi_design, the robot-design tool
add_subdirectory(bench)           # Google Benchmark of the core (not part of the test verdict)

install(DIRECTORY include/kiwi_controller/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
# The CAN protocol and amplifier headers that include/kiwi_controller/ includes.
install(DIRECTORY firmware/include/ DESTINATION ${CATKIN_GLOBAL_INCLUDE_DESTINATION})
install(DIRECTORY config launch DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  add_subdirectory(test)
endif()

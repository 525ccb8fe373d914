cmake_minimum_required(VERSION 3.10)
project(kiwi_controller LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_compile_options(-Wall -Wextra)

# ROS pieces live in src/ros/ only; the core, the firmware and the transports are ROS-free.
set(KIWI_ROS_COMPONENTS roscpp std_msgs geometry_msgs nav_msgs sensor_msgs visualization_msgs
  diagnostic_msgs diagnostic_updater rosgraph_msgs tf2 tf2_ros)
find_package(catkin REQUIRED COMPONENTS ${KIWI_ROS_COMPONENTS} message_generation)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)

add_message_files(FILES HalfSpace.msg Limits.msg WheelStates.msg WheelSlip.msg TipOver.msg)
generate_messages(DEPENDENCIES std_msgs geometry_msgs)

catkin_package(
  INCLUDE_DIRS include firmware/include
  LIBRARIES kiwi_core kiwi_can
  CATKIN_DEPENDS ${KIWI_ROS_COMPONENTS} message_runtime
)

# ---- ROS-free core: Eigen only ---------------------------------------------------------
add_library(kiwi_core
  src/core/robot_params.cpp
  src/core/robot_config.cpp
  src/core/robot_model.cpp
  src/core/halfspaces.cpp
  src/core/limits.cpp
  src/core/limiter.cpp
  src/core/polytope.cpp
  src/core/design_metrics.cpp
)
target_include_directories(kiwi_core PUBLIC include)
target_link_libraries(kiwi_core PUBLIC Eigen3::Eigen)
set_target_properties(kiwi_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

# ---- CAN transports (SocketCAN, userspace UDP bus, in-process test buses) -----------------
include(${PROJECT_SOURCE_DIR}/src/can/can.cmake)

# ---- Amplifier firmware (portable C99; host build and tests here, ARM in firmware/build_arm.sh)
add_subdirectory(firmware)

# ---- Simulator and controller node (their own fragments) ----------------------------------
# Each can be left out of a build (-DKIWI_WITH_SIM=OFF …) while it is being worked on.
option(KIWI_WITH_SIM "build the simulator" ON)
option(KIWI_WITH_NODE "build the controller node" ON)
option(KIWI_WITH_PLANNERS "build the planners" ON)
option(KIWI_WITH_TOOLS_EXTRA "build the design tool's plots and the phase-space display" ON)
if(KIWI_WITH_SIM)
  include(${PROJECT_SOURCE_DIR}/src/sim/sim.cmake OPTIONAL)
endif()
if(KIWI_WITH_NODE)
  include(${PROJECT_SOURCE_DIR}/src/master/master.cmake OPTIONAL)
endif()
if(KIWI_WITH_PLANNERS)
  include(${PROJECT_SOURCE_DIR}/src/planners/planners.cmake OPTIONAL)
endif()
# Whole-stack rostests (node + simulator) and the fault / recorded-bag tests.
if(KIWI_WITH_SIM AND KIWI_WITH_NODE)
  include(${PROJECT_SOURCE_DIR}/test/node/fullstack.cmake OPTIONAL)
  include(${PROJECT_SOURCE_DIR}/test/faults/faults.cmake OPTIONAL)
endif()

# ---- Command-line design tool ------------------------------------------------------------
add_library(kiwi_tools_yaml src/tools/yaml_config.cpp)
target_include_directories(kiwi_tools_yaml PUBLIC include)
target_link_libraries(kiwi_tools_yaml PUBLIC kiwi_core ${YAML_CPP_LIBRARIES})

add_executable(kiwi_design src/tools/kiwi_design.cpp)
target_link_libraries(kiwi_design kiwi_tools_yaml kiwi_core)

# ---- ROS glue shared by the nodes ---------------------------------------------------------
add_library(kiwi_ros_common src/ros/rosparam_config.cpp)
target_include_directories(kiwi_ros_common PUBLIC include ${catkin_INCLUDE_DIRS})
target_link_libraries(kiwi_ros_common PUBLIC kiwi_core ${catkin_LIBRARIES})
add_dependencies(kiwi_ros_common ${PROJECT_NAME}_generate_messages_cpp)

# ---- Benchmarks (not part of the test verdict; see README "Benchmarks") -----------------
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(kiwi_core_bench bench/core_bench.cpp)
  target_link_libraries(kiwi_core_bench kiwi_core kiwi_tools_yaml benchmark::benchmark)
  target_compile_definitions(kiwi_core_bench PRIVATE KIWI_ETHON_YAML="${PROJECT_SOURCE_DIR}/config/ethon.yaml")
endif()

# ---- Design tool extensions and phase-space display (their own fragment) ---------------
if(KIWI_WITH_TOOLS_EXTRA)
  include(${PROJECT_SOURCE_DIR}/src/tools/tools.cmake OPTIONAL)
endif()
# The node's phase-space display (kiwi_controller/phase_space) uses the marker builder of the
# tools fragment; without it the node warns at start-up that phase_space_rate has no effect.
if(TARGET kiwi_controller_node AND TARGET kiwi_phase_space_markers)
  target_link_libraries(kiwi_controller_node kiwi_phase_space_markers)
  target_compile_definitions(kiwi_controller_node PRIVATE KIWI_NODE_PHASE_SPACE=1)
endif()

install(TARGETS kiwi_core kiwi_design
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/kiwi_controller/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(DIRECTORY config DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

# ---- Tests -------------------------------------------------------------------------------
if(CATKIN_ENABLE_TESTING)
  catkin_add_gtest(core_test
    test/core/test_kinematics.cpp
    test/core/test_dynamics.cpp
    test/core/test_reserves.cpp
    test/core/test_limiter.cpp
    test/core/test_design_metrics.cpp
    test/core/test_robot_config.cpp
    test/core/test_properties.cpp
  )
  target_include_directories(core_test PRIVATE test)
  target_link_libraries(core_test kiwi_core kiwi_tools_yaml GTest::gtest_main)

  # The malloc hook replaces malloc in its own process only.
  catkin_add_gtest(core_no_alloc_test test/core/test_no_allocation.cpp)
  target_include_directories(core_no_alloc_test PRIVATE test/core)
  target_link_libraries(core_no_alloc_test kiwi_core GTest::gtest_main)

  catkin_add_gtest(kiwi_design_cli_test test/tools/test_kiwi_design_cli.cpp)
  target_compile_definitions(kiwi_design_cli_test PRIVATE
    KIWI_DESIGN_BIN="$<TARGET_FILE:kiwi_design>"
    KIWI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(kiwi_design_cli_test GTest::gtest_main)
  add_dependencies(kiwi_design_cli_test kiwi_design)

  # Every executable of the default build answers --help / -h (test executables are
  # EXCLUDE_FROM_ALL and left out), each kiwi_design subcommand and each script too.
  get_property(_kiwi_targets DIRECTORY PROPERTY BUILDSYSTEM_TARGETS)
  set(_kiwi_help_targets "")
  foreach(_t ${_kiwi_targets})
    get_target_property(_type ${_t} TYPE)
    get_target_property(_excluded ${_t} EXCLUDE_FROM_ALL)
    if(_type STREQUAL "EXECUTABLE" AND NOT _excluded)
      list(APPEND _kiwi_help_targets ${_t})
    endif()
  endforeach()
  set(_kiwi_help_files "")
  foreach(_t ${_kiwi_help_targets})
    list(APPEND _kiwi_help_files "$<TARGET_FILE:${_t}>")
  endforeach()
  list(JOIN _kiwi_help_files "|" _kiwi_help_files)
  catkin_add_gtest(kiwi_help_test test/tools/test_help.cpp)
  target_compile_definitions(kiwi_help_test PRIVATE
    KIWI_HELP_EXECUTABLES="${_kiwi_help_files}"
    KIWI_DESIGN_BIN="$<TARGET_FILE:kiwi_design>"
    KIWI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(kiwi_help_test GTest::gtest_main)
  add_dependencies(kiwi_help_test ${_kiwi_help_targets})
endif()

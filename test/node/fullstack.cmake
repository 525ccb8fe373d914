# Whole-stack pieces: the controller node with the simulator (kiwi_sim) on a userspace CAN bus.
# Included by the top-level CMakeLists.txt when both the simulator and the node are built:
#   include(${PROJECT_SOURCE_DIR}/test/node/fullstack.cmake OPTIONAL)
#
# The node's phase-space display (kiwi_controller/phase_space) needs kiwi_phase_space_markers
# (src/tools/tools.cmake, KIWI_WITH_TOOLS_EXTRA). src/master/master.cmake does not link it
# yet, so it is linked here; the node compiles the display only with KIWI_NODE_PHASE_SPACE
# (without it, it warns at start-up that phase_space_rate has no effect).
# The library's target is defined later (tools.cmake); CMake resolves the name at generate time.
if(TARGET kiwi_controller_node AND KIWI_WITH_TOOLS_EXTRA)
  target_link_libraries(kiwi_controller_node kiwi_phase_space_markers)
  target_compile_definitions(kiwi_controller_node PRIVATE KIWI_NODE_PHASE_SPACE=1)
endif()

# Tests: kiwi_fullstack_test (rostest test/node/fullstack.test: roscore, sim.launch = kiwi_sim +
# kiwi_controller_node + robot_state_publisher on udp://239.255.0.1:31417; the test reads
# the RPDO1 frames on its own bus endpoint).
if(CATKIN_ENABLE_TESTING AND TARGET kiwi_controller_node AND TARGET kiwi_sim)
  find_package(rostest QUIET)
  if(rostest_FOUND)
    add_rostest_gtest(kiwi_fullstack_test ${PROJECT_SOURCE_DIR}/test/node/fullstack.test
      ${PROJECT_SOURCE_DIR}/test/node/test_fullstack.cpp)
    if(TARGET kiwi_fullstack_test)
      target_link_libraries(kiwi_fullstack_test kiwi_node_params kiwi_master kiwi_can)
      add_dependencies(kiwi_fullstack_test kiwi_controller_node kiwi_sim)
    endif()
  endif()
endif()

# rviz on the live stack (test/rviz/sim_rviz_test.py): sim.launch rviz:=true under its own
# Xvfb and ROS master; JUnit XML like the phase-space rviz test in src/tools/tools.cmake.
if(CATKIN_ENABLE_TESTING AND TARGET kiwi_controller_node AND TARGET kiwi_sim AND COMMAND catkin_run_tests_target)
  set(KIWI_SIM_RVIZ_TEST_XML ${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/rviz-sim_launch.xml)
  catkin_run_tests_target(rviz sim_launch rviz-sim_launch.xml
    COMMAND "${CATKIN_ENV} /usr/bin/python3 ${PROJECT_SOURCE_DIR}/test/rviz/sim_rviz_test.py --junit ${KIWI_SIM_RVIZ_TEST_XML}"
    DEPENDENCIES kiwi_controller_node kiwi_sim)
endif()

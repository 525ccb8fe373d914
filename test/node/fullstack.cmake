# Whole-stack pieces: the controller node with the simulator (kiwi_sim) on a userspace CAN bus.
# Included by the top-level CMakeLists.txt when both the simulator and the node are built:
#   include(${PROJECT_SOURCE_DIR}/test/node/fullstack.cmake OPTIONAL)
#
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

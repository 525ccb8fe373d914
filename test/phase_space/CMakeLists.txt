catkin_add_gtest(phase_space_markers_test test_phase_space_markers.cpp)
target_link_libraries(phase_space_markers_test kiwi_phase_space_markers kiwi_robot_yaml GTest::gtest_main)
catkin_add_gtest(pose_trail_test test_pose_trail.cpp)
target_link_libraries(pose_trail_test GTest::gtest_main)
catkin_add_gtest(friction_markers_test test_friction_markers.cpp)
target_link_libraries(friction_markers_test kiwi_phase_space_markers GTest::gtest_main)

# rviz under Xvfb shows the markers: of the demo publisher with config/kiwi.rviz, and of the
# live stack (simulated_robot.launch rviz:=true). Scripts that write JUnit XML; missing Xvfb/rviz fail them.
set(KIWI_RVIZ_TEST_XML ${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/rviz-phase_space_markers.xml)
catkin_run_tests_target(rviz phase_space_markers rviz-phase_space_markers.xml
  COMMAND "${CATKIN_ENV} /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/rviz_markers_test.py --junit ${KIWI_RVIZ_TEST_XML} --demo ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION}/kiwi_phase_space_demo --source-dir ${PROJECT_SOURCE_DIR}"
  DEPENDENCIES kiwi_phase_space_demo)
set(KIWI_SIM_RVIZ_TEST_XML ${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/rviz-simulated_robot_launch.xml)
catkin_run_tests_target(rviz simulated_robot_launch rviz-simulated_robot_launch.xml
  COMMAND "${CATKIN_ENV} /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/sim_rviz_test.py --junit ${KIWI_SIM_RVIZ_TEST_XML}"
  DEPENDENCIES kiwi_controller_node kiwi_sim)

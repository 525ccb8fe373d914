catkin_add_gtest(kiwi_master_test test_can_master.cpp test_drive_controller.cpp test_bus_load.cpp test_sdo_client.cpp
  test_cia402_profile.cpp)
target_link_libraries(kiwi_master_test kiwi_master kiwi_sim_bank GTest::gtest_main)

# The master over SocketCAN to firmware amplifiers (host vcan0, else inside the VM).
catkin_add_executable_with_gtest(kiwi_master_socketcan_test test_master_socketcan.cpp EXCLUDE_FROM_ALL)
target_link_libraries(kiwi_master_socketcan_test kiwi_master kiwi_sim_bank GTest::gtest_main)
add_dependencies(tests kiwi_master_socketcan_test)
catkin_run_tests_target("gtest" "master_socketcan_vcan" "gtest-master_socketcan_vcan.xml"
  COMMAND "${PROJECT_SOURCE_DIR}/test/can/run_socketcan_test.sh $<TARGET_FILE:kiwi_master_socketcan_test> --gtest_output=xml:${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/gtest-master_socketcan_vcan.xml"
  DEPENDENCIES kiwi_master_socketcan_test)
target_compile_definitions(kiwi_master_test PRIVATE KIWI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

catkin_add_gtest(kiwi_master_test test_can_master.cpp test_drive_controller.cpp test_bus_load.cpp test_sdo_client.cpp
  test_cia402_profile.cpp test_recommissioning.cpp)
target_link_libraries(kiwi_master_test kiwi_master kiwi_sim_bank GTest::gtest_main)

# The master over SocketCAN to firmware amplifiers (host vcan0, else inside the VM).
catkin_add_executable_with_gtest(kiwi_master_socketcan_test test_master_socketcan.cpp EXCLUDE_FROM_ALL)
target_link_libraries(kiwi_master_socketcan_test kiwi_master kiwi_sim_bank GTest::gtest_main)
add_dependencies(tests kiwi_master_socketcan_test)
catkin_run_tests_target("gtest" "master_socketcan_vcan" "gtest-master_socketcan_vcan.xml"
  COMMAND "${PROJECT_SOURCE_DIR}/test/can/run_socketcan_test.sh $<TARGET_FILE:kiwi_master_socketcan_test> --gtest_output=xml:${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/gtest-master_socketcan_vcan.xml"
  DEPENDENCIES kiwi_master_socketcan_test)
target_compile_definitions(kiwi_master_test PRIVATE KIWI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The master's start-up and driving on a kernel CAN bus, recorded by candump and decoded by
# test/can/canopen_trace_check.py, independently of the package's codec (host vcan0, else the VM).
add_executable(kiwi_test_master_bus_run EXCLUDE_FROM_ALL master_bus_run.cpp)
target_link_libraries(kiwi_test_master_bus_run kiwi_master)
add_dependencies(tests kiwi_test_master_bus_run kiwi_amplifier_stack)
# Runs where vcan0 is, like the SocketCAN tests: host vcan0 with the nominal-rate checks, else
# the qemu VM (tools/vcan_vm/) with the checks that hold under emulation (--emulated).
set(KIWI_BUS_TRACE_XML ${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/canopen-bus_trace_vcan.xml)
catkin_run_tests_target("canopen" "bus_trace_vcan" "canopen-bus_trace_vcan.xml"
  COMMAND "${PROJECT_SOURCE_DIR}/test/can/bus_trace_test.sh --junit ${KIWI_BUS_TRACE_XML} $<TARGET_FILE:kiwi_test_master_bus_run> $<TARGET_FILE:kiwi_amplifier_stack>"
  DEPENDENCIES kiwi_test_master_bus_run kiwi_amplifier_stack)

catkin_add_gtest(kiwi_can_udp_bus_test udp_bus_test.cpp test_main.cpp)
catkin_add_gtest(kiwi_can_test_transports_test test_transports_test.cpp test_main.cpp)
catkin_add_gtest(kiwi_can_factory_test factory_test.cpp test_main.cpp)
target_link_libraries(kiwi_can_udp_bus_test kiwi_can)
target_link_libraries(kiwi_can_test_transports_test kiwi_can kiwi_testing)
target_link_libraries(kiwi_can_factory_test kiwi_can)
# The bus's own physics: the wire model by hand, and the UDP bus with ?bitrate=.
catkin_add_gtest(kiwi_can_wire_model_test wire_model_test.cpp test_main.cpp)
target_link_libraries(kiwi_can_wire_model_test kiwi_can)
catkin_add_gtest(kiwi_can_udp_bus_bitrate_test udp_bus_bitrate_test.cpp test_main.cpp)
target_link_libraries(kiwi_can_udp_bus_bitrate_test kiwi_can)
# CAN FD: frame type, FD frame times, the UDP bus's FD datagram and dbitrate, the in-process
# bus's FD frames and its wire model on simulated time.
catkin_add_gtest(kiwi_can_fd_test can_fd_test.cpp test_main.cpp)
target_link_libraries(kiwi_can_fd_test kiwi_can)
# Classical frames carried as CAN FD frames with BRS (FdFramingTransport), on both buses.
catkin_add_gtest(kiwi_can_fd_framing_test fd_framing_test.cpp test_main.cpp)
target_link_libraries(kiwi_can_fd_framing_test kiwi_can)

# The SocketCAN test needs a real vcan0, so it is not a plain catkin_add_gtest: the runner
# decides between host and VM (tools/vcan_vm/), and the XML goes to the usual place.
catkin_add_executable_with_gtest(kiwi_can_socketcan_test socketcan_test.cpp test_main.cpp EXCLUDE_FROM_ALL)
target_link_libraries(kiwi_can_socketcan_test kiwi_can)
add_dependencies(tests kiwi_can_socketcan_test)
catkin_run_tests_target("gtest" "socketcan_vcan" "gtest-socketcan_vcan.xml"
  COMMAND "${CMAKE_CURRENT_SOURCE_DIR}/run_socketcan_test.sh $<TARGET_FILE:kiwi_can_socketcan_test> --gtest_output=xml:${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/gtest-socketcan_vcan.xml"
  DEPENDENCIES kiwi_can_socketcan_test)

# The python-can interface kiwi_udp (python/kiwi_controller/can_udp_bus.py) against the C++
# UdpBusTransport (the echo endpoint), and python-can's logger and viewer on the bus. Not
# installed: "test" in the echo's name is how catkin_lint tells a test-only program.
add_executable(kiwi_test_udp_bus_echo EXCLUDE_FROM_ALL udp_bus_echo.cpp)
target_link_libraries(kiwi_test_udp_bus_echo kiwi_can)
add_dependencies(tests kiwi_test_udp_bus_echo)
add_rostest(kiwi_udp_bus.test DEPENDENCIES kiwi_test_udp_bus_echo)

# The bus-trace decoder (canopen_trace_check.py, used by bus_trace_vcan in test/master/) on a
# recorded trace and on ten broken copies of it: each break fails exactly its check. No bus.
set(KIWI_TRACE_CHECK_XML ${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/canopen-trace_check_mutations.xml)
catkin_run_tests_target("canopen" "trace_check_mutations" "canopen-trace_check_mutations.xml"
  COMMAND "/usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/canopen_trace_check_test.py --junit ${KIWI_TRACE_CHECK_XML}")

# No two rostests share a fixed udp:// bus port (they run side by side under run_tests -jN).
catkin_add_gtest(kiwi_can_rostest_buses_test rostest_buses_test.cpp test_main.cpp)

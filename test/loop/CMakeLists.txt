# The loop on a fake clock (statistics, stalls, busy-wait, no allocation), the snapshot
# hand-off, the timing report and TimedTransport.
catkin_add_gtest(kiwi_loop_test test_control_loop.cpp test_snapshot_exchange.cpp test_timing_report.cpp)
target_link_libraries(kiwi_loop_test kiwi_loop GTest::gtest_main)

# kiwi_loop_floor as a user runs it.
catkin_add_gtest(kiwi_loop_floor_test test_loop_floor.cpp)
target_link_libraries(kiwi_loop_floor_test GTest::gtest_main)
target_compile_definitions(kiwi_loop_floor_test PRIVATE KIWI_LOOP_FLOOR_BIN="$<TARGET_FILE:kiwi_loop_floor>")
add_dependencies(kiwi_loop_floor_test kiwi_loop_floor)

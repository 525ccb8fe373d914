# The real-time control loop (ROS-free) and kiwi_loop_floor, the tool that measures the
# platform's floor for the loop's start jitter with the same schedule (docs/node.md).
add_executable(kiwi_loop_floor kiwi_loop_floor.cpp)
target_link_libraries(kiwi_loop_floor kiwi_master)

install(TARGETS kiwi_loop_floor RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

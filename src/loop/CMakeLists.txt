# The real-time control loop (ROS-free): real-time set-up, the absolute-deadline schedule,
# statistics, the snapshot hand-off and the timing report; and kiwi_loop_floor, the tool that
# runs the same loop with a fixed work to measure the platform's floor (docs/node.md).
add_library(kiwi_loop
  control_loop.cpp
  realtime.cpp
  timing_report.cpp
)
target_link_libraries(kiwi_loop PUBLIC kiwi_can Threads::Threads)

add_executable(kiwi_loop_floor kiwi_loop_floor.cpp)
target_link_libraries(kiwi_loop_floor kiwi_loop)

install(TARGETS kiwi_loop kiwi_loop_floor
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

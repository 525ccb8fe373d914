# CAN transports behind one interface (ROS-free): SocketCAN, the userspace UDP-multicast
# bus for kernels without CAN, and the in-process bus for one-process simulations.
include(${CMAKE_CURRENT_SOURCE_DIR}/sources.cmake)
add_library(kiwi_can ${KIWI_CAN_SOURCES})
target_link_libraries(kiwi_can PUBLIC Threads::Threads)

install(TARGETS kiwi_can
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})

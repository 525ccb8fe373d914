# CAN transports behind one interface (ROS-free): SocketCAN, the userspace UDP-multicast
# bus for kernels without CAN, and the in-process bus for one-process simulations.
add_library(kiwi_can
  transport.cpp
  udp_bus_transport.cpp
  socketcan_transport.cpp
  in_process_bus.cpp
)
target_link_libraries(kiwi_can PUBLIC Threads::Threads)

install(TARGETS kiwi_can
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})

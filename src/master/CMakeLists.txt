# The CANopen master (NMT, CiA 402 enable sequence, SYNC, RPDO/TPDO, heartbeat, EMCY) and
# the drive controller (cmd_vel → limiter → wheel references). ROS-free.
add_library(kiwi_master
  bus_load.cpp
  sdo_client.cpp
  drive_commissioning.cpp
  can_master.cpp
  drive_controller.cpp
)
target_link_libraries(kiwi_master PUBLIC kiwi_core kiwi_estimation kiwi_can Threads::Threads)

install(TARGETS kiwi_master
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})

add_executable(kiwi_bus_load kiwi_bus_load.cpp)
target_link_libraries(kiwi_bus_load kiwi_master)
install(TARGETS kiwi_bus_load RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

# The CANopen master (NMT, CiA 402 enable sequence, SYNC, RPDO/TPDO, heartbeat, EMCY) and
# the drive controller (cmd_vel → limiter → wheel references). ROS-free.
add_library(kiwi_master
  can_master.cpp
  drive_controller.cpp
)
target_link_libraries(kiwi_master PUBLIC kiwi_core kiwi_can Threads::Threads)

install(TARGETS kiwi_master
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})

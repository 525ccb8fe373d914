# ROS glue shared by the nodes: the robot YAML tree read through rosparam; refusing
# parameters set under a name they no longer have.
add_library(kiwi_ros_common rosparam_config.cpp renamed_params.cpp)
target_link_libraries(kiwi_ros_common PUBLIC kiwi_core ${catkin_LIBRARIES})
add_dependencies(kiwi_ros_common ${PROJECT_NAME}_generate_messages_cpp)

install(TARGETS kiwi_ros_common
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})

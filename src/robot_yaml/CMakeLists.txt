# Robot YAML files (config/*.yaml) → the core's FlatConfig, for the tools and tests that
# read files (the nodes read the same tree through rosparam: src/ros_common).
add_library(kiwi_robot_yaml yaml_config.cpp)
target_link_libraries(kiwi_robot_yaml PUBLIC kiwi_core ${YAML_CPP_LIBRARIES})

install(TARGETS kiwi_robot_yaml
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})

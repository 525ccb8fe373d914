# The simulated world (walls, obstacles, a laser, collision checks; ROS-free) and its node
# kiwi_world_sim (scan, collisions, static map → odom).
add_library(kiwi_world world.cpp world_yaml.cpp)
target_link_libraries(kiwi_world PUBLIC Eigen3::Eigen ${YAML_CPP_LIBRARIES})

add_executable(kiwi_world_sim kiwi_world_sim_node.cpp)
target_link_libraries(kiwi_world_sim kiwi_world kiwi_ros_common ${catkin_LIBRARIES})
add_dependencies(kiwi_world_sim ${PROJECT_NAME}_generate_messages_cpp)

install(TARGETS kiwi_world kiwi_world_sim
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

# The simulated world (walls, obstacles, occupancy-grid maps, a laser, collision checks;
# ROS-free), map_server maps (PGM/PNG via libpng) and the node kiwi_world_sim (scan,
# collisions, the map, static map → odom).
find_package(PNG REQUIRED)

add_library(kiwi_world world.cpp world_yaml.cpp map_server_yaml.cpp world_source.cpp)
target_link_libraries(kiwi_world PUBLIC Eigen3::Eigen ${YAML_CPP_LIBRARIES} PRIVATE PNG::PNG)

add_executable(kiwi_world_sim kiwi_world_sim_node.cpp)
target_link_libraries(kiwi_world_sim kiwi_world kiwi_ros_common ${catkin_LIBRARIES})
add_dependencies(kiwi_world_sim ${PROJECT_NAME}_generate_messages_cpp)

install(TARGETS kiwi_world kiwi_world_sim
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
# The benchmark's and the demo's worlds (world YAMLs and map_server maps).
install(DIRECTORY ${PROJECT_SOURCE_DIR}/worlds/ DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/worlds
  PATTERN "*.py" EXCLUDE)
# The devel space finds them where the install space has them, as config/ (top level).
file(REMOVE ${KIWI_DEVEL_SHARE_DIR}/worlds)
execute_process(COMMAND ${CMAKE_COMMAND} -E create_symlink ${PROJECT_SOURCE_DIR}/worlds ${KIWI_DEVEL_SHARE_DIR}/worlds)

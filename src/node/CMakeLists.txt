# kiwi_controller_node: ROS wiring over the master, the drive controller and the loop.

# Parameters: the node's own, and the robot's from the URDF and the robot YAML.
add_library(kiwi_node_params controller_params.cpp controller_urdf.cpp)
target_link_libraries(kiwi_node_params PUBLIC kiwi_ros_common kiwi_master kiwi_phase_space_markers kiwi_urdf_model
  ${catkin_LIBRARIES})
add_dependencies(kiwi_node_params ${PROJECT_NAME}_generate_messages_cpp)

# The cycle the loop runs (ROS-free): command → DriveController → snapshot.
add_library(kiwi_node_cycle drive_cycle.cpp live_model.cpp)
target_link_libraries(kiwi_node_cycle PUBLIC kiwi_master kiwi_loop)

# The IMU input's checks and its rotation into base_link (ROS-free, Eigen only).
add_library(kiwi_node_imu imu_input.cpp)
target_link_libraries(kiwi_node_imu PUBLIC Eigen3::Eigen)

# Snapshot → messages and diagnostic statuses, as functions (no ROS master needed).
add_library(kiwi_node_messages messages.cpp diagnostics.cpp)
target_link_libraries(kiwi_node_messages PUBLIC kiwi_node_cycle kiwi_node_imu ${catkin_LIBRARIES})
add_dependencies(kiwi_node_messages ${PROJECT_NAME}_generate_messages_cpp)

# The node: ROS wiring of the pieces above.
add_executable(kiwi_controller_node kiwi_controller_node.cpp)
target_link_libraries(kiwi_controller_node kiwi_node_params kiwi_node_messages kiwi_node_imu kiwi_phase_space_markers kiwi_urdf_model
  ${catkin_LIBRARIES})
add_dependencies(kiwi_controller_node ${PROJECT_NAME}_generate_messages_cpp ${PROJECT_NAME}_gencfg)
# The generated FrictionConfig.h logs with __FILE__: its devel-space path would be compiled into
# the installed binary (the install space must not point into the build trees).
target_compile_options(kiwi_controller_node PRIVATE "-fmacro-prefix-map=${CATKIN_DEVEL_PREFIX}/=")

install(TARGETS kiwi_node_params kiwi_node_cycle kiwi_node_imu kiwi_node_messages kiwi_controller_node
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

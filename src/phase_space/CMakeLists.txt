# The phase spaces and the friction estimate (friction in use, slip events) as rviz markers
# (used by kiwi_controller_node) and
# kiwi_phase_space_demo, a publisher of them for a robot YAML without the stack.
add_library(kiwi_phase_space_markers phase_space_markers.cpp friction_markers.cpp)
target_link_libraries(kiwi_phase_space_markers PUBLIC kiwi_core ${catkin_LIBRARIES})

add_executable(kiwi_phase_space_demo phase_space_demo_node.cpp)
target_link_libraries(kiwi_phase_space_demo kiwi_phase_space_markers kiwi_ros_common)

install(TARGETS kiwi_phase_space_markers kiwi_phase_space_demo
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

# kiwi_design, the robot-design tool (reserves, report, plot, mesh, sweep); its plots are
# drawn by scripts/kiwi_design_plot.py.
if(NOT PYTHON_EXECUTABLE)
  set(PYTHON_EXECUTABLE /usr/bin/python3)
endif()
add_executable(kiwi_design kiwi_design.cpp design_commands.cpp joint_configurations.cpp)
target_link_libraries(kiwi_design kiwi_robot_yaml kiwi_urdf_model kiwi_core)
target_compile_definitions(kiwi_design PRIVATE KIWI_PYTHON_EXECUTABLE="${PYTHON_EXECUTABLE}")

install(TARGETS kiwi_design RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
# kiwi_design runs the plot script found next to itself: installed there, and in the devel
# space catkin puts a relay to the source file there.
catkin_install_python(PROGRAMS ${PROJECT_SOURCE_DIR}/scripts/kiwi_design_plot.py
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

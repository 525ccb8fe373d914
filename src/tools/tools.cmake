# Design-tool extensions (plot, mesh, sweep), the phase-space mesh builder, the rviz
# markers, the demo publisher and their tests. Included from the top-level CMakeLists.txt
# after kiwi_core, kiwi_tools_yaml, kiwi_design and kiwi_ros_common are defined.

# ---- ROS-free triangle meshes of the phase-space polytopes --------------------------------
add_library(kiwi_phase_space_mesh src/core/phase_space_mesh.cpp)
target_include_directories(kiwi_phase_space_mesh PUBLIC include)
target_link_libraries(kiwi_phase_space_mesh PUBLIC kiwi_core)
set_target_properties(kiwi_phase_space_mesh PROPERTIES POSITION_INDEPENDENT_CODE ON)

# ---- kiwi_design plot / mesh / sweep ------------------------------------------------------
target_sources(kiwi_design PRIVATE ${PROJECT_SOURCE_DIR}/src/tools/design_commands.cpp)
target_link_libraries(kiwi_design kiwi_phase_space_mesh)
if(NOT PYTHON_EXECUTABLE)
  set(PYTHON_EXECUTABLE /usr/bin/python3)
endif()
# The plot script is looked up at run time: --script, $KIWI_DESIGN_PLOT_SCRIPT, then this
# path in the source tree (the install below also copies it next to the binary).
target_compile_definitions(kiwi_design PRIVATE
  KIWI_DESIGN_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/scripts/kiwi_design_plot.py"
  KIWI_PYTHON_EXECUTABLE="${PYTHON_EXECUTABLE}")

# ---- Phase-space markers for rviz and the demo publisher ---------------------------------
add_library(kiwi_phase_space_markers src/ros/phase_space_markers.cpp)
target_include_directories(kiwi_phase_space_markers PUBLIC include ${catkin_INCLUDE_DIRS})
target_link_libraries(kiwi_phase_space_markers PUBLIC kiwi_phase_space_mesh kiwi_core ${catkin_LIBRARIES})

add_executable(kiwi_phase_space_demo src/tools/phase_space_demo_node.cpp)
target_link_libraries(kiwi_phase_space_demo kiwi_phase_space_markers kiwi_ros_common kiwi_core ${catkin_LIBRARIES})

install(TARGETS kiwi_phase_space_mesh kiwi_phase_space_markers kiwi_phase_space_demo
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(PROGRAMS scripts/kiwi_design_plot.py DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(FILES launch/view.launch DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/launch)

# ---- Tests --------------------------------------------------------------------------------
if(CATKIN_ENABLE_TESTING)
  catkin_add_gtest(kiwi_design_outputs_test test/tools/test_kiwi_design_outputs.cpp)
  target_compile_definitions(kiwi_design_outputs_test PRIVATE
    KIWI_DESIGN_BIN="$<TARGET_FILE:kiwi_design>"
    KIWI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(kiwi_design_outputs_test Eigen3::Eigen GTest::gtest_main)
  add_dependencies(kiwi_design_outputs_test kiwi_design)

  catkin_add_gtest(phase_space_mesh_test test/tools/test_phase_space_mesh.cpp)
  target_link_libraries(phase_space_mesh_test kiwi_phase_space_mesh GTest::gtest_main)

  catkin_add_gtest(phase_space_markers_test test/tools/test_phase_space_markers.cpp)
  target_link_libraries(phase_space_markers_test kiwi_phase_space_markers GTest::gtest_main)

  # rviz under Xvfb with config/kiwi.rviz shows the demo's markers (subscriber, received
  # namespaces, screenshot). A script that writes JUnit XML; missing Xvfb/rviz fail it.
  set(KIWI_RVIZ_TEST_XML ${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/rviz-phase_space_markers.xml)
  catkin_run_tests_target(rviz phase_space_markers rviz-phase_space_markers.xml
    COMMAND "${CATKIN_ENV} /usr/bin/python3 ${PROJECT_SOURCE_DIR}/test/rviz/rviz_markers_test.py --junit ${KIWI_RVIZ_TEST_XML} --demo ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION}/kiwi_phase_space_demo --source-dir ${PROJECT_SOURCE_DIR}"
    DEPENDENCIES kiwi_phase_space_demo)
endif()

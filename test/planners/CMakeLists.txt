catkin_add_gtest(dwa_test test_dwa.cpp)
target_link_libraries(dwa_test kiwi_planners kiwi_robot_yaml GTest::gtest_main)

# The time-optimal traversal of a path (the benchmark's yardstick) against closed forms.
catkin_add_gtest(time_optimal_path_test test_time_optimal_path.cpp)
target_link_libraries(time_optimal_path_test kiwi_planners kiwi_robot_yaml GTest::gtest_main)

catkin_add_gtest(nd_test test_nd.cpp)
target_link_libraries(nd_test kiwi_nd_core kiwi_robot_yaml GTest::gtest_main)
target_compile_definitions(nd_test PRIVATE KIWI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

catkin_add_gtest(global_planner_test test_global_planner.cpp)
target_link_libraries(global_planner_test kiwi_planners GTest::gtest_main)

catkin_add_gtest(obstacle_memory_test test_obstacle_memory.cpp)
target_link_libraries(obstacle_memory_test kiwi_planners GTest::gtest_main)

catkin_add_gtest(pose_history_test test_pose_history.cpp)
target_link_libraries(pose_history_test kiwi_planners GTest::gtest_main)

catkin_add_gtest(contact_guard_test test_contact_guard.cpp)
target_link_libraries(contact_guard_test kiwi_planners GTest::gtest_main)

# Each planner on the real stack (simulator + controller node).
add_executable(kiwi_planner_stack_test EXCLUDE_FROM_ALL test_planner_stack.cpp)
target_include_directories(kiwi_planner_stack_test PRIVATE ${catkin_INCLUDE_DIRS} ${GTEST_INCLUDE_DIRS})
target_link_libraries(kiwi_planner_stack_test ${catkin_LIBRARIES} GTest::gtest)
add_dependencies(kiwi_planner_stack_test ${PROJECT_NAME}_generate_messages_cpp)
add_dependencies(tests kiwi_planner_stack_test)
add_rostest(planner_dwa_stack.test DEPENDENCIES kiwi_planner_stack_test kiwi_dwa_planner
  kiwi_world_sim kiwi_sim kiwi_controller_node)
add_rostest(planner_nd_stack.test DEPENDENCIES kiwi_planner_stack_test kiwi_nd_navigator
  kiwi_world_sim kiwi_sim kiwi_controller_node)

# Parameters renamed with their unit: refused by name in every node of the navigation demo.
add_rostest_gtest(kiwi_renamed_params_test renamed_params.test test_renamed_params.cpp)
target_link_libraries(kiwi_renamed_params_test kiwi_ros_common)
target_compile_definitions(kiwi_renamed_params_test PRIVATE KIWI_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  KIWI_WORLD_SIM_BIN="$<TARGET_FILE:kiwi_world_sim>" KIWI_DWA_PLANNER_BIN="$<TARGET_FILE:kiwi_dwa_planner>"
  KIWI_ND_NAVIGATOR_BIN="$<TARGET_FILE:kiwi_nd_navigator>" KIWI_DEMO_SUMMARY_BIN="$<TARGET_FILE:kiwi_demo_summary>")
add_dependencies(kiwi_renamed_params_test kiwi_world_sim kiwi_dwa_planner kiwi_nd_navigator kiwi_demo_summary)

# The NavigateTo action (goal, feedback, result, refusals, cancel → stop) on the whole stack.
add_rostest(navigate_to_action.test ARGS planner:=dwa port:=32111 DEPENDENCIES kiwi_dwa_planner kiwi_world_sim
  kiwi_sim kiwi_controller_node)
add_rostest(navigate_to_action.test ARGS planner:=nd port:=32112 DEPENDENCIES kiwi_nd_navigator kiwi_world_sim
  kiwi_sim kiwi_controller_node)

# Each planner through a doorway (global path) and to a goal behind a 270° laser's blind sector
# (global path + obstacle memory), on the real stack.
foreach(_scenario doorway blind_sector)
  add_rostest(planner_dwa_${_scenario}.test DEPENDENCIES kiwi_planner_stack_test kiwi_dwa_planner
    kiwi_world_sim kiwi_sim kiwi_controller_node)
  add_rostest(planner_nd_${_scenario}.test DEPENDENCIES kiwi_planner_stack_test kiwi_nd_navigator
    kiwi_world_sim kiwi_sim kiwi_controller_node)
endforeach()

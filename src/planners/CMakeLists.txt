# Local planners fed by the live limits: a DWA (ROS-free core) and MRPT 2.5's
# Nearness-Diagram navigator; the global planner (A* on a map) and the obstacle memory;
# their nodes, the demo's summary node and kiwi_planner_bench.
find_package(mrpt-nav REQUIRED)

add_library(kiwi_planners
  planner_limits.cpp
  dwa_planner.cpp
  kinematic_robot.cpp
  global_planner.cpp
  obstacle_memory.cpp
  route.cpp
  navigation_session.cpp
  pose_history.cpp
  contact_guard.cpp
  time_optimal_path.cpp
)
target_link_libraries(kiwi_planners PUBLIC kiwi_core kiwi_world)

add_library(kiwi_nd_core nd_navigator.cpp)
target_link_libraries(kiwi_nd_core PUBLIC kiwi_planners mrpt::nav)

# The benchmark's robot on the simulator's physics (the lockstep stack of src/sim).
add_library(kiwi_planner_physics physics_episode_robot.cpp)
target_link_libraries(kiwi_planner_physics PUBLIC kiwi_planners kiwi_sim_core)

# ROS-free benchmark: planners × limit modes over fixed goal sequences in a world.
add_executable(kiwi_planner_bench planner_bench.cpp)
target_link_libraries(kiwi_planner_bench kiwi_planners kiwi_planner_physics kiwi_nd_core kiwi_robot_yaml)

add_library(kiwi_planner_ros planner_ros_common.cpp)
target_link_libraries(kiwi_planner_ros PUBLIC kiwi_planners kiwi_world kiwi_ros_common ${catkin_LIBRARIES})
add_dependencies(kiwi_planner_ros ${PROJECT_NAME}_generate_messages_cpp)

add_executable(kiwi_dwa_planner kiwi_dwa_planner_node.cpp)
target_link_libraries(kiwi_dwa_planner kiwi_planner_ros)

add_executable(kiwi_nd_navigator kiwi_nd_navigator_node.cpp)
target_link_libraries(kiwi_nd_navigator kiwi_planner_ros kiwi_nd_core)

add_executable(kiwi_demo_summary planner_demo_summary_node.cpp)
target_link_libraries(kiwi_demo_summary kiwi_planner_ros)

install(TARGETS kiwi_planners kiwi_planner_physics kiwi_nd_core kiwi_planner_ros kiwi_planner_bench kiwi_dwa_planner
    kiwi_nd_navigator kiwi_demo_summary
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

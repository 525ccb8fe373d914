# Local planners and the simulated world (issue 6). Included from the top level after
# catkin_package(). ROS-free cores: kiwi_world (Eigen + yaml-cpp), kiwi_planners (core),
# kiwi_nd_core (MRPT 2.5 mrpt-nav); ROS nodes in src/ros/.

add_library(kiwi_world src/world/world.cpp src/world/world_yaml.cpp)
target_include_directories(kiwi_world PUBLIC include)
target_link_libraries(kiwi_world PUBLIC Eigen3::Eigen ${YAML_CPP_LIBRARIES})

add_library(kiwi_planners
  src/planners/planner_limits.cpp
  src/planners/dwa_planner.cpp
  src/planners/kinematic_robot.cpp)
target_include_directories(kiwi_planners PUBLIC include)
target_link_libraries(kiwi_planners PUBLIC kiwi_core kiwi_world)

find_package(mrpt-nav QUIET)
if(mrpt-nav_FOUND)
  add_library(kiwi_nd_core src/planners/nd_navigator.cpp)
  target_include_directories(kiwi_nd_core PUBLIC include)
  target_link_libraries(kiwi_nd_core PUBLIC kiwi_planners mrpt::nav)
else()
  message(WARNING "mrpt-nav (libmrpt-nav-dev) not found: kiwi_nd_core and kiwi_nd_navigator are not built")
endif()

# ROS-free benchmark: planners × limit modes over fixed goal sequences in the demo world.
add_executable(kiwi_planner_bench src/planners/planner_bench.cpp)
target_link_libraries(kiwi_planner_bench kiwi_planners kiwi_tools_yaml)
if(TARGET kiwi_nd_core)
  target_link_libraries(kiwi_planner_bench kiwi_nd_core)
  target_compile_definitions(kiwi_planner_bench PRIVATE KIWI_HAVE_ND=1)
endif()

# ---- ROS nodes -----------------------------------------------------------------------
add_executable(kiwi_world_sim src/ros/kiwi_world_sim_node.cpp)
target_link_libraries(kiwi_world_sim kiwi_world ${catkin_LIBRARIES})
target_include_directories(kiwi_world_sim PRIVATE ${catkin_INCLUDE_DIRS})
add_dependencies(kiwi_world_sim ${PROJECT_NAME}_generate_messages_cpp)

add_library(kiwi_planner_ros src/ros/planner_ros_common.cpp)
target_include_directories(kiwi_planner_ros PUBLIC include ${catkin_INCLUDE_DIRS})
target_link_libraries(kiwi_planner_ros PUBLIC kiwi_planners kiwi_world kiwi_ros_common ${catkin_LIBRARIES})
add_dependencies(kiwi_planner_ros ${PROJECT_NAME}_generate_messages_cpp)

add_executable(kiwi_dwa_planner src/ros/kiwi_dwa_planner_node.cpp)
target_link_libraries(kiwi_dwa_planner kiwi_planner_ros)

if(TARGET kiwi_nd_core)
  add_executable(kiwi_nd_navigator src/ros/kiwi_nd_navigator_node.cpp)
  target_link_libraries(kiwi_nd_navigator kiwi_planner_ros kiwi_nd_core)
endif()

add_executable(kiwi_demo_summary src/ros/planner_demo_summary_node.cpp)
target_link_libraries(kiwi_demo_summary kiwi_planner_ros)

install(TARGETS kiwi_world_sim kiwi_dwa_planner kiwi_demo_summary kiwi_planner_bench
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

# ---- Tests ---------------------------------------------------------------------------
if(CATKIN_ENABLE_TESTING)
  catkin_add_gtest(world_test test/world/test_world.cpp)
  target_link_libraries(world_test kiwi_world GTest::gtest_main)

  catkin_add_gtest(dwa_test test/planners/test_dwa.cpp)
  target_include_directories(dwa_test PRIVATE test)
  target_link_libraries(dwa_test kiwi_planners GTest::gtest_main)

  if(TARGET kiwi_nd_core)
    catkin_add_gtest(nd_test test/planners/test_nd.cpp)
    target_include_directories(nd_test PRIVATE test)
    target_link_libraries(nd_test kiwi_nd_core GTest::gtest_main)
  endif()
endif()

# ---- rostests: each planner on the real stack (simulator + controller node) -----------
if(CATKIN_ENABLE_TESTING AND KIWI_WITH_SIM AND KIWI_WITH_NODE)
  find_package(rostest REQUIRED)
  add_executable(kiwi_planner_stack_test EXCLUDE_FROM_ALL test/planners/test_planner_stack.cpp)
  target_include_directories(kiwi_planner_stack_test PRIVATE ${catkin_INCLUDE_DIRS} ${GTEST_INCLUDE_DIRS})
  target_link_libraries(kiwi_planner_stack_test ${catkin_LIBRARIES} GTest::gtest)
  add_dependencies(kiwi_planner_stack_test ${PROJECT_NAME}_generate_messages_cpp)
  add_dependencies(tests kiwi_planner_stack_test)
  add_rostest(test/planners/planner_dwa_stack.test DEPENDENCIES kiwi_planner_stack_test kiwi_dwa_planner
    kiwi_world_sim kiwi_sim kiwi_controller_node)
  if(TARGET kiwi_nd_navigator)
    add_rostest(test/planners/planner_nd_stack.test DEPENDENCIES kiwi_planner_stack_test kiwi_nd_navigator
      kiwi_world_sim kiwi_sim kiwi_controller_node)
  endif()
endif()

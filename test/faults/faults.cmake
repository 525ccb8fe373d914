# Issue 7: fault injection, recorded-bag rostests, bad input (docs/faults.md). Included by
# the top-level CMakeLists.txt when the simulator and the node are built:
#   include(${PROJECT_SOURCE_DIR}/test/faults/faults.cmake OPTIONAL)
# Tests:
#   kiwi_fault_reactions_test  gtest: master + DriveController against the simulated robot
#                              (lockstep, simulated time), every fault's detection, stop, recovery
#   (rostests, when rostest is found) see below.
if(NOT CATKIN_ENABLE_TESTING OR NOT COMMAND catkin_add_gtest)
  return()
endif()
set(_kiwi_faults_dir ${PROJECT_SOURCE_DIR}/test/faults)

catkin_add_gtest(kiwi_fault_reactions_test ${_kiwi_faults_dir}/test_fault_reactions.cpp TIMEOUT 120)
if(TARGET kiwi_fault_reactions_test)
  target_link_libraries(kiwi_fault_reactions_test kiwi_master kiwi_sim_core kiwi_tools_yaml GTest::gtest_main)
  target_compile_definitions(kiwi_fault_reactions_test PRIVATE KIWI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

find_package(rostest QUIET)
if(rostest_FOUND)
  # Recorded bags (test/bags/, scripts/record_bags.sh) replayed into the node + simulator.
  foreach(_bag drive bad_input servo_fault)
    add_rostest(${_kiwi_faults_dir}/bag_${_bag}.test DEPENDENCIES kiwi_controller_node kiwi_sim kiwi_design)
  endforeach()
endif()

# The node restarting while the simulator runs; a 10 kHz cmd_vel flood.
add_executable(kiwi_cmd_vel_flood EXCLUDE_FROM_ALL ${_kiwi_faults_dir}/cmd_vel_flood.cpp)
target_include_directories(kiwi_cmd_vel_flood PRIVATE ${catkin_INCLUDE_DIRS})
target_link_libraries(kiwi_cmd_vel_flood ${catkin_LIBRARIES})
if(TARGET tests)
  add_dependencies(tests kiwi_cmd_vel_flood)
endif()
if(rostest_FOUND)
  add_rostest(${_kiwi_faults_dir}/node_restart.test DEPENDENCIES kiwi_controller_node kiwi_sim kiwi_cmd_vel_flood)
endif()

# Bad parameters: every robot YAML / URDF field × {negative, zero, NaN, wrong type, missing}.
if(rostest_FOUND AND TARGET kiwi_node_params)
  add_rostest_gtest(kiwi_bad_params_test ${_kiwi_faults_dir}/bad_params.test ${_kiwi_faults_dir}/test_bad_params.cpp)
  if(TARGET kiwi_bad_params_test)
    target_link_libraries(kiwi_bad_params_test kiwi_node_params kiwi_tools_yaml)
    target_compile_definitions(kiwi_bad_params_test PRIVATE
      KIWI_SOURCE_DIR="${PROJECT_SOURCE_DIR}" KIWI_NODE_BIN="$<TARGET_FILE:kiwi_controller_node>")
    add_dependencies(kiwi_bad_params_test kiwi_controller_node)
  endif()
endif()

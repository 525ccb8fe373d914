# Fault injection, recorded-bag rostests, bad input (docs/faults.md).
# Master + DriveController against the simulated robot (lockstep, simulated time): every
# fault's detection, stop and recovery.
catkin_add_gtest(kiwi_fault_reactions_test test_fault_reactions.cpp TIMEOUT 120)
target_link_libraries(kiwi_fault_reactions_test kiwi_master kiwi_sim_core kiwi_testing kiwi_robot_yaml GTest::gtest_main)

# Random teleop soak, lockstep on simulated time: 0 slip with the force budget, the old
# behaviour's count beside it.
catkin_add_gtest(kiwi_soak_test test_soak.cpp TIMEOUT 900)
target_link_libraries(kiwi_soak_test kiwi_master kiwi_sim_core kiwi_testing kiwi_robot_yaml GTest::gtest_main)

# Each per-wheel fault on each wheel while turning fast: no healthy wheel slips, the stop
# stays within the braking distance + 3 cm.
catkin_add_gtest(kiwi_fault_stops_turning_test test_fault_stops_turning.cpp TIMEOUT 600)
target_link_libraries(kiwi_fault_stops_turning_test kiwi_master kiwi_sim_core kiwi_testing kiwi_robot_yaml GTest::gtest_main)

# Recorded bags (test/bags/, scripts/record_bags.sh) replayed into the node + simulator.
foreach(_bag drive bad_input servo_fault)
  add_rostest(bag_${_bag}.test DEPENDENCIES kiwi_controller_node kiwi_sim kiwi_design)
endforeach()

# The node restarting while the simulator runs; a 10 kHz cmd_vel flood. The flooder is not
# installed: "test" in its name is how catkin_lint tells a test-only program.
add_executable(kiwi_test_cmd_vel_flood EXCLUDE_FROM_ALL cmd_vel_flood.cpp)
target_include_directories(kiwi_test_cmd_vel_flood PRIVATE ${catkin_INCLUDE_DIRS})
target_link_libraries(kiwi_test_cmd_vel_flood ${catkin_LIBRARIES})
add_dependencies(tests kiwi_test_cmd_vel_flood)
add_rostest(node_restart.test DEPENDENCIES kiwi_controller_node kiwi_sim kiwi_test_cmd_vel_flood kiwi_loop_floor)

# The whole stack under ~300 s of random teleop: 0 slip, the node alive, RSS growth < 1 MB.
add_rostest(soak.test DEPENDENCIES kiwi_controller_node kiwi_sim)
# An amplifier power-cycles while driving in the cia402 profile: the node commissions it again
# (amplifier_restart_cia402_test.py).
add_rostest(amplifier_restart_cia402.test DEPENDENCIES kiwi_controller_node kiwi_sim)

# Bad parameters: every robot YAML / URDF field × {negative, zero, NaN, wrong type, missing}.
add_rostest_gtest(kiwi_bad_params_test bad_params.test test_bad_params.cpp)
target_link_libraries(kiwi_bad_params_test kiwi_node_params kiwi_robot_yaml)
target_compile_definitions(kiwi_bad_params_test PRIVATE
  KIWI_NODE_BIN="$<TARGET_FILE:kiwi_controller_node>")
add_dependencies(kiwi_bad_params_test kiwi_controller_node)

# The servo-fault bag's scenario in lockstep with fault_aware_braking (docs/faults.md).
catkin_add_gtest(kiwi_fault_aware_braking_test test_fault_aware_braking.cpp TIMEOUT 600)
target_link_libraries(kiwi_fault_aware_braking_test kiwi_master kiwi_sim_core kiwi_testing kiwi_robot_yaml GTest::gtest_main)

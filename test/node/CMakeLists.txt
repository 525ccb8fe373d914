# Without a roscore: the node's range checks, its messages and its diagnostics as functions.
catkin_add_gtest(kiwi_node_validate_test test_validate.cpp)
target_link_libraries(kiwi_node_validate_test kiwi_node_params kiwi_robot_yaml GTest::gtest_main)
target_compile_definitions(kiwi_node_validate_test PRIVATE KIWI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

catkin_add_gtest(kiwi_node_messages_test test_messages.cpp)
target_link_libraries(kiwi_node_messages_test kiwi_node_messages kiwi_node_params kiwi_robot_yaml GTest::gtest_main)
target_compile_definitions(kiwi_node_messages_test PRIVATE KIWI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

catkin_add_gtest(kiwi_node_diagnostics_test test_diagnostics.cpp)
target_link_libraries(kiwi_node_diagnostics_test kiwi_node_messages GTest::gtest_main)

# The IMU input without a roscore: each bad sample refused with its reason, the mount's rotation.
catkin_add_gtest(kiwi_node_imu_test test_imu_input.cpp)
target_link_libraries(kiwi_node_imu_test kiwi_node_imu GTest::gtest_main)

# Parameter loading (URDF + YAML precedence, one-line errors) against a roscore.
add_rostest_gtest(kiwi_node_params_test params.test test_params.cpp)
target_link_libraries(kiwi_node_params_test kiwi_node_params kiwi_robot_yaml)
target_compile_definitions(kiwi_node_params_test PRIVATE
  KIWI_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  KIWI_NODE_BIN="$<TARGET_FILE:kiwi_controller_node>")
add_dependencies(kiwi_node_params_test kiwi_controller_node)

# The node on a UDP bus with firmware amplifiers hosted by the test.
add_rostest_gtest(kiwi_node_bus_test node_bus.test test_node_bus.cpp)
target_link_libraries(kiwi_node_bus_test kiwi_node_params kiwi_master kiwi_sim_bank)
add_dependencies(kiwi_node_bus_test kiwi_controller_node kiwi_amplifier_stack)

# The whole stack: simulated_robot.launch (kiwi_sim + kiwi_controller_node + robot_state_publisher) on
# a userspace CAN bus; the test reads the RPDO1 frames on its own endpoint.
add_rostest_gtest(kiwi_fullstack_test fullstack.test test_fullstack.cpp)
target_link_libraries(kiwi_fullstack_test kiwi_node_params kiwi_master kiwi_can)
add_dependencies(kiwi_fullstack_test kiwi_controller_node kiwi_sim)
# The same on a 1 Mbit/s bus (can_interface ...?bitrate=1000000): frames take their wire time.
add_rostest(fullstack_bitrate.test DEPENDENCIES kiwi_fullstack_test)
# The whole stack on a 1 Mbit/s bus at 600 Hz, which fits with TPDO2 on every 10th SYNC (the
# default): every SYNC answered by three TPDO1 within a period, seen by the test's own endpoint.
add_rostest_gtest(kiwi_bus_cycle_test tpdo_divider_bitrate.test test_bus_cycle.cpp)
target_link_libraries(kiwi_bus_cycle_test kiwi_can ${catkin_LIBRARIES})
add_dependencies(kiwi_bus_cycle_test kiwi_controller_node kiwi_sim)
# The same on a 1 Mbit/s bus with a 4 Mbit/s CAN FD data phase (can_fd: every frame FD with
# BRS) at 1 kHz, a rate classical CAN cannot carry at 1 Mbit/s: every SYNC answered, only FD heard.
add_rostest(tpdo_fd_bitrate.test DEPENDENCIES kiwi_bus_cycle_test)
add_rostest(tpdo_fd_cia402_bitrate.test DEPENDENCIES kiwi_bus_cycle_test)

# The simulated robot in the cia402 drive profile: commissioning maps the standard objects by SDO,
# the odometry follows a twist (cia402_profile_test.py).
add_rostest(cia402_profile.test DEPENDENCIES kiwi_controller_node kiwi_sim)

# A drive that is not ours: CiA 402 drives emulated with the PyPI canopen package
# (KIWI_PYDEPS_DIR, test/sim/CMakeLists.txt) and an EDS of their own, the node in the cia402 profile.
get_filename_component(_kiwi_pydeps_default "${CMAKE_BINARY_DIR}/../pydeps" ABSOLUTE)
set(KIWI_PYDEPS_DIR "${_kiwi_pydeps_default}" CACHE PATH "pip --target folder with the tests' PyPI packages")
configure_file(foreign_drive.test.in ${CMAKE_CURRENT_BINARY_DIR}/foreign_drive.test @ONLY)
add_rostest(${CMAKE_CURRENT_BINARY_DIR}/foreign_drive.test DEPENDENCIES kiwi_controller_node)

# Live mass properties without a roscore: the support margin, the payload fields, payloads by
# frame, joint_states, the hand-off and the loop's model switch.
# The cycle's estimator side: IMU samples and friction settings from other threads.
catkin_add_gtest(kiwi_node_drive_cycle_estimation_test test_drive_cycle_estimation.cpp)
target_link_libraries(kiwi_node_drive_cycle_estimation_test kiwi_node_cycle kiwi_sim_bank GTest::gtest_main)

catkin_add_gtest(kiwi_node_live_model_test test_live_model.cpp)
target_link_libraries(kiwi_node_live_model_test kiwi_node_cycle kiwi_urdf_model kiwi_robot_yaml GTest::gtest_main)
target_compile_definitions(kiwi_node_live_model_test PRIVATE KIWI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Live mass properties on the simulated robot: payloads → Limits (mass, CoG, I_z, reserves),
# bad payloads refused, a CoG outside the support polygon stops the robot (live_mass_test.py).
add_rostest(live_mass.test DEPENDENCIES kiwi_controller_node kiwi_sim)
# The same with live_mass_properties false: the stale start-up model drives on.
add_rostest(live_mass_off.test DEPENDENCIES kiwi_controller_node kiwi_sim)
# The arm's joint_states move the CoG (config/ethon_arm.urdf).
add_rostest(live_mass_arm.test DEPENDENCIES kiwi_controller_node kiwi_sim)
# The mobile manipulator driven hard, the arm swinging out, 20 kg appearing high mid-run
# (mobile_manipulator_scenario_test.py): live mass properties 0 slip, the stale model slips.
add_rostest(mobile_manipulator_live.test DEPENDENCIES kiwi_controller_node kiwi_sim)
add_rostest(mobile_manipulator_stale.test DEPENDENCIES kiwi_controller_node kiwi_sim)

# The friction changed while the node runs (dynamic_reconfigure): values in use, a valid set
# in Limits, invalid ones refused with one line (friction_reconfigure_test.py).
add_rostest(friction_reconfigure.test DEPENDENCIES kiwi_controller_node kiwi_sim)
# Bad imu/data end to end: NaN, frozen stamps, a saturated axis, then none → one-line
# throttled warnings, "friction" WARN encoder-only, no slip, the node drives on (imu_bad_input_test.py).
add_rostest(imu_bad_input.test DEPENDENCIES kiwi_controller_node kiwi_sim)
# The simulator's IMU end to end: samples used, "friction" OK, no slip on a dry floor; its
# imu_nan / imu_silence faults → WARN encoder-only and back (friction_sim_imu_test.py).
add_rostest(friction_sim_imu.test DEPENDENCIES kiwi_controller_node kiwi_sim)
# The full stack across a mu 0.12 patch (slip_patch_test.py): with the friction estimate the slip
# time stays within its bound and the limits recover on the dry floor; without it the route
# slips longer (docs/estimation.md, *Measured*).
add_rostest(slip_patch.test DEPENDENCIES kiwi_controller_node kiwi_sim)
add_rostest(slip_patch_off.test DEPENDENCIES kiwi_controller_node kiwi_sim)
add_rostest(slip_patch_tall.test DEPENDENCIES kiwi_controller_node kiwi_sim)

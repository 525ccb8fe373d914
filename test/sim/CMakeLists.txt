catkin_add_gtest(kiwi_sim_plant_test test_plant.cpp)
catkin_add_gtest(kiwi_sim_firmware_test test_firmware_in_loop.cpp)
catkin_add_gtest(kiwi_sim_slip_test test_slip_protocol.cpp TIMEOUT 300)
# The floor's friction by region and the simulated IMU (model, params, faults).
catkin_add_gtest(kiwi_sim_floor_imu_test test_floor_imu.cpp)
foreach(_t kiwi_sim_plant_test kiwi_sim_firmware_test kiwi_sim_slip_test kiwi_sim_floor_imu_test)
  target_link_libraries(${_t} kiwi_sim_core kiwi_robot_yaml GTest::gtest_main)
  target_compile_definitions(${_t} PRIVATE KIWI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
# The true mass distribution (arm trajectory, payloads) and the plant's changing mass properties.
catkin_add_gtest(kiwi_sim_mass_truth_test test_mass_truth.cpp)
target_link_libraries(kiwi_sim_mass_truth_test kiwi_sim_core kiwi_urdf_model kiwi_robot_yaml GTest::gtest_main)
target_compile_definitions(kiwi_sim_mass_truth_test PRIVATE KIWI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(kiwi_sim_rostest_master EXCLUDE_FROM_ALL kiwi_sim_rostest.cpp)
target_include_directories(kiwi_sim_rostest_master PRIVATE ${catkin_INCLUDE_DIRS})
target_link_libraries(kiwi_sim_rostest_master kiwi_sim_core kiwi_ros_common ${catkin_LIBRARIES} GTest::gtest)
add_dependencies(kiwi_sim_rostest_master ${PROJECT_NAME}_generate_messages_cpp)
add_dependencies(tests kiwi_sim_rostest_master kiwi_sim)
add_rostest(kiwi_sim.test DEPENDENCIES kiwi_sim_rostest_master kiwi_sim)
# The simulated arm (joint_states along ~arm_trajectory) and sim/payload (wheel loads).
add_rostest(kiwi_sim_arm.test DEPENDENCIES kiwi_sim)
add_rostest(kiwi_sim_bad_params.test DEPENDENCIES kiwi_sim)
# The simulated IMU on imu/data (rate, frame, covariances, static tf, imu_* faults) with friction regions.
add_rostest(kiwi_sim_imu.test DEPENDENCIES kiwi_sim)

# The amplifier bank alone (ROS- and Eigen-free): its lock-step and real-time drivers.
catkin_add_gtest(kiwi_sim_bank_test test_amplifier_bank.cpp)
target_link_libraries(kiwi_sim_bank_test kiwi_sim_bank GTest::gtest_main)

# CANopen conformance with the PyPI canopen package (scripts/pydeps.txt, installed by
# scripts/setup.sh with pip --target into KIWI_PYDEPS_DIR, default <workspace>/pydeps) as the
# master, through the python-can interface kiwi_udp, against kiwi_sim's amplifiers.
get_filename_component(_kiwi_pydeps_default "${CMAKE_BINARY_DIR}/../pydeps" ABSOLUTE)
set(KIWI_PYDEPS_DIR "${_kiwi_pydeps_default}" CACHE PATH "pip --target folder with the tests' PyPI packages")
set(KIWI_SERVO_EDS "${PROJECT_SOURCE_DIR}/firmware/kiwi_servo.eds")
configure_file(canopen_conformance.test.in ${CMAKE_CURRENT_BINARY_DIR}/canopen_conformance.test @ONLY)
add_rostest(${CMAKE_CURRENT_BINARY_DIR}/canopen_conformance.test DEPENDENCIES kiwi_sim)

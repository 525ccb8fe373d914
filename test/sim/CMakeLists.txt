catkin_add_gtest(kiwi_sim_plant_test test_plant.cpp)
catkin_add_gtest(kiwi_sim_firmware_test test_firmware_in_loop.cpp)
catkin_add_gtest(kiwi_sim_slip_test test_slip_protocol.cpp TIMEOUT 300)
foreach(_t kiwi_sim_plant_test kiwi_sim_firmware_test kiwi_sim_slip_test)
  target_link_libraries(${_t} kiwi_sim_core kiwi_robot_yaml GTest::gtest_main)
  target_compile_definitions(${_t} PRIVATE KIWI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()

add_executable(kiwi_sim_rostest_master EXCLUDE_FROM_ALL kiwi_sim_rostest.cpp)
target_include_directories(kiwi_sim_rostest_master PRIVATE ${catkin_INCLUDE_DIRS})
target_link_libraries(kiwi_sim_rostest_master kiwi_sim_core kiwi_ros_common ${catkin_LIBRARIES} GTest::gtest)
add_dependencies(kiwi_sim_rostest_master ${PROJECT_NAME}_generate_messages_cpp)
add_dependencies(tests kiwi_sim_rostest_master kiwi_sim)
add_rostest(kiwi_sim.test DEPENDENCIES kiwi_sim_rostest_master kiwi_sim)

# The amplifier bank alone (ROS- and Eigen-free): its lock-step and real-time drivers.
catkin_add_gtest(kiwi_sim_bank_test test_amplifier_bank.cpp)
target_link_libraries(kiwi_sim_bank_test kiwi_sim_bank GTest::gtest_main)

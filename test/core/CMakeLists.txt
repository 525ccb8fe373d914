catkin_add_gtest(core_test
  test_kinematics.cpp
  test_dynamics.cpp
  test_reserves.cpp
  test_limiter.cpp
  test_force_budget.cpp
  test_design_metrics.cpp
  test_robot_config.cpp
  test_properties.cpp
  test_mass_properties.cpp
)
target_link_libraries(core_test kiwi_core kiwi_robot_yaml GTest::gtest_main)

# The malloc hook replaces malloc in its own process only.
catkin_add_gtest(core_no_alloc_test test_no_allocation.cpp)
target_link_libraries(core_no_alloc_test kiwi_core kiwi_robot_yaml GTest::gtest_main)

catkin_add_gtest(phase_space_mesh_test test_phase_space_mesh.cpp)
target_link_libraries(phase_space_mesh_test kiwi_core kiwi_robot_yaml GTest::gtest_main)

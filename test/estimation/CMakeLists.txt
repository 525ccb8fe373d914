# The slip detector and friction estimate: synthetic motion with MEMS noise, and the
# simulator's plant with a floor worse than the configured μ.
catkin_add_gtest(kiwi_estimation_test test_slip_estimator.cpp test_estimation_plant.cpp TIMEOUT 300)
target_link_libraries(kiwi_estimation_test kiwi_estimation kiwi_sim_core kiwi_robot_yaml Threads::Threads GTest::gtest_main)

# The malloc hook replaces malloc in its own process only.
catkin_add_gtest(kiwi_estimation_no_alloc_test test_estimation_no_allocation.cpp)
target_link_libraries(kiwi_estimation_no_alloc_test kiwi_estimation kiwi_node_cycle kiwi_sim_bank kiwi_robot_yaml
  GTest::gtest_main)

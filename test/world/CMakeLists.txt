catkin_add_gtest(world_test test_world.cpp)
target_link_libraries(world_test kiwi_world GTest::gtest_main)

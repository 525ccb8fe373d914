catkin_add_gtest(world_test test_world.cpp)
target_link_libraries(world_test kiwi_world GTest::gtest_main)

# map_server maps (PGM/PNG written by the test; the warehouse against MRPT's reader) and the
# world loader that takes either kind of file.
find_package(PNG REQUIRED)
find_package(mrpt-maps REQUIRED)
catkin_add_gtest(map_server_test test_map_server.cpp)
target_link_libraries(map_server_test kiwi_world PNG::PNG mrpt::maps GTest::gtest_main)

# The occupancy-grid layer (ray casting, clearance) and rasterize against brute force.
catkin_add_gtest(grid_world_test test_grid_world.cpp)
target_link_libraries(grid_world_test kiwi_world GTest::gtest_main)

# kiwi_world_sim on the warehouse map: the latched map, the map laser, a bad map refused.
add_rostest(world_sim_map.test DEPENDENCIES kiwi_world_sim)

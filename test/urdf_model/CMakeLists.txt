# URDF → kinematic tree → mass properties (src/urdf_model), against hand-computed values and
# config/ethon.yaml. ROS-free: no roscore.
catkin_add_gtest(urdf_mass_properties_test test_urdf_tree.cpp)
target_link_libraries(urdf_mass_properties_test kiwi_urdf_model kiwi_robot_yaml GTest::gtest_main)

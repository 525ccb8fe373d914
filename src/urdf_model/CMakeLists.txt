# URDF → the core's kinematic tree (mass properties of the moving robot). ROS-free: urdfdom only.
find_package(urdfdom REQUIRED)
find_package(console_bridge REQUIRED)  # urdfdom's logger: its reasons go into our line

add_library(kiwi_urdf_model urdf_tree.cpp)
target_link_libraries(kiwi_urdf_model PUBLIC kiwi_core urdfdom::urdfdom_model console_bridge::console_bridge)

install(TARGETS kiwi_urdf_model
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})

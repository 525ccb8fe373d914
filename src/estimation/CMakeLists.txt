# The slip detector, friction estimator and IMU-aided odometry (docs/estimation.md).
# Eigen and the limits core only: no ROS, no I/O.
add_library(kiwi_estimation
  slip_estimator.cpp
)
target_link_libraries(kiwi_estimation PUBLIC kiwi_core)

install(TARGETS kiwi_estimation
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})

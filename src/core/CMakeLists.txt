# The limits core: robot model, kinematics, dynamics, half-spaces, reserves, the limiter,
# polytopes, phase-space meshes, design metrics and mass properties. Eigen only: no ROS, no I/O.
add_library(kiwi_core
  robot_params.cpp
  robot_config.cpp
  robot_model.cpp
  halfspaces.cpp
  limits.cpp
  limiter.cpp
  force_budget.cpp
  polytope.cpp
  design_metrics.cpp
  phase_space_mesh.cpp
  mass_properties.cpp
)
target_link_libraries(kiwi_core PUBLIC Eigen3::Eigen)

install(TARGETS kiwi_core
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})

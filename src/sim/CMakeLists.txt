# The simulator: rigid body with slip and load transfer, DC motors, battery, three
# instances of the amplifier firmware over a simulated HAL; the kiwi_sim node, the
# thesis's slip test (kiwi_slip_test) and kiwi_amplifier_stack (the firmware amplifiers
# alone on a bus, in real time).

# The amplifier bank: firmware amplifiers + the DC motor model on a CAN transport, stepped
# in lock-step or in real time. ROS-free and Eigen-free (kiwi_amplifier_stack links only this).
add_library(kiwi_sim_bank amplifier_bank.cpp)
target_link_libraries(kiwi_sim_bank PUBLIC kiwi_can kiwi_firmware Threads::Threads)

add_library(kiwi_sim_core
  plant.cpp
  friction_map.cpp
  imu_model.cpp
  mass_truth.cpp
  sim_params.cpp
  simulated_robot.cpp
  lockstep_stack.cpp
  slip_test.cpp
  fault_injection.cpp
)
target_link_libraries(kiwi_sim_core PUBLIC kiwi_core kiwi_sim_bank kiwi_master)

add_executable(kiwi_slip_test kiwi_slip_test.cpp)
target_link_libraries(kiwi_slip_test kiwi_sim_core kiwi_robot_yaml)

add_executable(kiwi_sim kiwi_sim_node.cpp)
target_link_libraries(kiwi_sim kiwi_sim_core kiwi_urdf_model kiwi_ros_common ${catkin_LIBRARIES})
add_dependencies(kiwi_sim ${PROJECT_NAME}_generate_messages_cpp)

add_executable(kiwi_amplifier_stack kiwi_amplifier_stack.cpp)
target_link_libraries(kiwi_amplifier_stack kiwi_sim_bank)

install(TARGETS kiwi_sim_bank kiwi_sim_core kiwi_slip_test kiwi_sim kiwi_amplifier_stack
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

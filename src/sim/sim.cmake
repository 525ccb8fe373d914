# Simulator (issue 3). Included by the top-level CMakeLists.txt after catkin_package()
# and add_subdirectory(firmware):
#   include(${PROJECT_SOURCE_DIR}/src/sim/sim.cmake OPTIONAL)
# Targets:
#   kiwi_sim_core   ROS-free library: plant, sim parameters, simulated robot (3 × firmware),
#                   bus master, slip-test protocol
#   kiwi_slip_test  tool: the thesis §5.5.1 slip test in the simulator (table + CSV)
#   kiwi_sim        ROS node (src/ros/kiwi_sim_node.cpp)
# Tests: kiwi_sim_plant_test, kiwi_sim_firmware_test, kiwi_sim_slip_test (gtests),
#        test/sim/kiwi_sim.test (rostest, when rostest is found).

add_library(kiwi_sim_core
  ${PROJECT_SOURCE_DIR}/src/sim/plant.cpp
  ${PROJECT_SOURCE_DIR}/src/sim/sim_params.cpp
  ${PROJECT_SOURCE_DIR}/src/sim/simulated_robot.cpp
  ${PROJECT_SOURCE_DIR}/src/sim/bus_master.cpp
  ${PROJECT_SOURCE_DIR}/src/sim/slip_test.cpp
  ${PROJECT_SOURCE_DIR}/src/sim/fault_injection.cpp
)
target_include_directories(kiwi_sim_core PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(kiwi_sim_core PUBLIC kiwi_core kiwi_can kiwi_firmware)
set_target_properties(kiwi_sim_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(kiwi_sim_core PRIVATE -Wall -Wextra)

add_executable(kiwi_slip_test ${PROJECT_SOURCE_DIR}/src/sim/kiwi_slip_test.cpp)
target_link_libraries(kiwi_slip_test kiwi_sim_core kiwi_tools_yaml)

add_executable(kiwi_sim ${PROJECT_SOURCE_DIR}/src/ros/kiwi_sim_node.cpp)
target_include_directories(kiwi_sim PRIVATE ${catkin_INCLUDE_DIRS})
target_link_libraries(kiwi_sim kiwi_sim_core kiwi_ros_common ${catkin_LIBRARIES})
add_dependencies(kiwi_sim ${PROJECT_NAME}_generate_messages_cpp)

install(TARGETS kiwi_sim kiwi_slip_test kiwi_sim_core
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/launch DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  set(_kiwi_sim_test_dir ${PROJECT_SOURCE_DIR}/test/sim)
  catkin_add_gtest(kiwi_sim_plant_test ${_kiwi_sim_test_dir}/test_plant.cpp)
  catkin_add_gtest(kiwi_sim_firmware_test ${_kiwi_sim_test_dir}/test_firmware_in_loop.cpp)
  catkin_add_gtest(kiwi_sim_slip_test ${_kiwi_sim_test_dir}/test_slip_protocol.cpp TIMEOUT 300)
  foreach(_t kiwi_sim_plant_test kiwi_sim_firmware_test kiwi_sim_slip_test)
    if(TARGET ${_t})
      target_link_libraries(${_t} kiwi_sim_core kiwi_tools_yaml GTest::gtest_main)
      target_compile_definitions(${_t} PRIVATE KIWI_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    endif()
  endforeach()

  find_package(rostest QUIET)
  if(rostest_FOUND)
    add_executable(kiwi_sim_rostest_master EXCLUDE_FROM_ALL ${_kiwi_sim_test_dir}/kiwi_sim_rostest.cpp)
    target_include_directories(kiwi_sim_rostest_master PRIVATE ${catkin_INCLUDE_DIRS})
    target_link_libraries(kiwi_sim_rostest_master kiwi_sim_core kiwi_ros_common ${catkin_LIBRARIES}
      GTest::gtest)
    add_dependencies(kiwi_sim_rostest_master ${PROJECT_NAME}_generate_messages_cpp)
    add_dependencies(tests kiwi_sim_rostest_master kiwi_sim)
    add_rostest(${_kiwi_sim_test_dir}/kiwi_sim.test DEPENDENCIES kiwi_sim_rostest_master kiwi_sim)
  endif()
endif()

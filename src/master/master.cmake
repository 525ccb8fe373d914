# CAN master (ROS-free) and the kiwi_controller_node. Included by the top-level
# CMakeLists.txt after catkin_package():
#   include(${PROJECT_SOURCE_DIR}/src/master/master.cmake OPTIONAL)
# Targets:
#   kiwi_master              ROS-free library: CanMaster, DriveController, loop timing
#   kiwi_node_params         ROS side: node parameters, URDF + YAML robot parameters
#   kiwi_controller_node     the node (rosrun kiwi_controller kiwi_controller_node)
#   kiwi_amplifier_stack     test/bench peer: three firmware amplifiers with motor models
#                            on a transport, in real time (test/node/amplifier_stack.cpp)
# Tests: kiwi_master_test, kiwi_master_socketcan (host vcan0 or the qemu VM),
#   kiwi_node_params_test (rostest), kiwi_node_startup_test (node binary, bad params),
#   kiwi_node_bus_test (rostest: node + amplifier stack on a UDP bus).

find_package(Threads REQUIRED)
find_package(urdfdom QUIET)
find_path(KIWI_URDF_PARSER_INCLUDE_DIR urdf_parser/urdf_parser.h PATHS /usr/include)
find_library(KIWI_URDFDOM_MODEL_LIBRARY NAMES urdfdom_model)
find_library(KIWI_CONSOLE_BRIDGE_LIBRARY NAMES console_bridge)  # urdfdom's logger: its reasons go into our line

add_library(kiwi_master
  ${PROJECT_SOURCE_DIR}/src/master/can_master.cpp
  ${PROJECT_SOURCE_DIR}/src/master/drive_controller.cpp
)
target_include_directories(kiwi_master PUBLIC ${PROJECT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/firmware/include)
target_link_libraries(kiwi_master PUBLIC kiwi_core kiwi_can Threads::Threads)
set_target_properties(kiwi_master PROPERTIES POSITION_INDEPENDENT_CODE ON)

# ---- ROS side -------------------------------------------------------------------------
add_library(kiwi_node_params
  ${PROJECT_SOURCE_DIR}/src/ros/controller_params.cpp
  ${PROJECT_SOURCE_DIR}/src/ros/controller_urdf.cpp
)
target_include_directories(kiwi_node_params PUBLIC ${PROJECT_SOURCE_DIR}/include ${catkin_INCLUDE_DIRS}
  ${KIWI_URDF_PARSER_INCLUDE_DIR})
target_link_libraries(kiwi_node_params PUBLIC kiwi_ros_common kiwi_master ${KIWI_URDFDOM_MODEL_LIBRARY}
  ${KIWI_CONSOLE_BRIDGE_LIBRARY} ${catkin_LIBRARIES})
add_dependencies(kiwi_node_params ${PROJECT_NAME}_generate_messages_cpp)

add_executable(kiwi_controller_node ${PROJECT_SOURCE_DIR}/src/ros/kiwi_controller_node.cpp)
target_link_libraries(kiwi_controller_node kiwi_node_params kiwi_master ${catkin_LIBRARIES})
add_dependencies(kiwi_controller_node ${PROJECT_NAME}_generate_messages_cpp)

# Three firmware amplifiers with DC motor models on a transport, in real time: the
# bus peer of the node tests and of the latency benchmark (before/without the simulator).
add_executable(kiwi_amplifier_stack ${PROJECT_SOURCE_DIR}/test/node/amplifier_stack.cpp)
target_include_directories(kiwi_amplifier_stack PRIVATE ${PROJECT_SOURCE_DIR}/firmware/test)
target_link_libraries(kiwi_amplifier_stack kiwi_firmware kiwi_can Threads::Threads)

# The platform's floor for the loop's start jitter: the node's schedule with a fixed piece of
# arithmetic as the work (test/node/loop_floor.cpp; `FLOOR=1 test/node/benchmark.sh` runs it
# beside the same bus traffic).
add_executable(kiwi_loop_floor ${PROJECT_SOURCE_DIR}/test/node/loop_floor.cpp)
target_link_libraries(kiwi_loop_floor kiwi_master)
if(CATKIN_ENABLE_TESTING AND COMMAND catkin_add_gtest)
  catkin_add_gtest(kiwi_loop_floor_test ${PROJECT_SOURCE_DIR}/test/node/test_loop_floor.cpp)
  if(TARGET kiwi_loop_floor_test)
    target_link_libraries(kiwi_loop_floor_test GTest::gtest_main)
    target_compile_definitions(kiwi_loop_floor_test PRIVATE KIWI_LOOP_FLOOR_BIN="$<TARGET_FILE:kiwi_loop_floor>")
    add_dependencies(kiwi_loop_floor_test kiwi_loop_floor)
  endif()
endif()

install(TARGETS kiwi_controller_node kiwi_master kiwi_node_params
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/launch DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING AND COMMAND catkin_add_gtest)
  catkin_add_gtest(kiwi_master_test
    ${PROJECT_SOURCE_DIR}/test/master/test_can_master.cpp
    ${PROJECT_SOURCE_DIR}/test/master/test_drive_controller.cpp)
  if(TARGET kiwi_master_test)
    target_include_directories(kiwi_master_test PRIVATE ${PROJECT_SOURCE_DIR}/firmware/test ${PROJECT_SOURCE_DIR}/test)
    target_link_libraries(kiwi_master_test kiwi_master kiwi_firmware GTest::gtest_main)
  endif()

  # The master over SocketCAN to firmware amplifiers (host vcan0, else inside the VM).
  if(COMMAND catkin_add_executable_with_gtest AND COMMAND catkin_run_tests_target)
    catkin_add_executable_with_gtest(kiwi_master_socketcan_test
      ${PROJECT_SOURCE_DIR}/test/master/test_master_socketcan.cpp EXCLUDE_FROM_ALL)
    if(TARGET kiwi_master_socketcan_test)
      target_include_directories(kiwi_master_socketcan_test PRIVATE ${PROJECT_SOURCE_DIR}/firmware/test ${PROJECT_SOURCE_DIR}/test)
      target_link_libraries(kiwi_master_socketcan_test kiwi_master kiwi_firmware GTest::gtest_main)
      # Statically linked pieces keep the VM run self-contained; libstdc++ is the host's.
      if(TARGET tests)
        add_dependencies(tests kiwi_master_socketcan_test)
      endif()
      file(MAKE_DIRECTORY ${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME})
      catkin_run_tests_target("gtest" "master_socketcan_vcan" "gtest-master_socketcan_vcan.xml"
        COMMAND "${PROJECT_SOURCE_DIR}/test/can/run_socketcan_test.sh $<TARGET_FILE:kiwi_master_socketcan_test> --gtest_output=xml:${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/gtest-master_socketcan_vcan.xml"
        DEPENDENCIES kiwi_master_socketcan_test)
    endif()
  endif()

  # Parameter loading (URDF + YAML precedence, one-line errors) against a roscore.
  find_package(rostest QUIET)
  if(rostest_FOUND)
    add_rostest_gtest(kiwi_node_params_test ${PROJECT_SOURCE_DIR}/test/node/params.test
      ${PROJECT_SOURCE_DIR}/test/node/test_params.cpp)
    if(TARGET kiwi_node_params_test)
      target_link_libraries(kiwi_node_params_test kiwi_node_params kiwi_tools_yaml)
      target_compile_definitions(kiwi_node_params_test PRIVATE
        KIWI_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
        KIWI_NODE_BIN="$<TARGET_FILE:kiwi_controller_node>")
      add_dependencies(kiwi_node_params_test kiwi_controller_node)
    endif()
    add_rostest_gtest(kiwi_node_bus_test ${PROJECT_SOURCE_DIR}/test/node/node_bus.test
      ${PROJECT_SOURCE_DIR}/test/node/test_node_bus.cpp)
    if(TARGET kiwi_node_bus_test)
      target_include_directories(kiwi_node_bus_test PRIVATE ${PROJECT_SOURCE_DIR}/firmware/test)
      target_link_libraries(kiwi_node_bus_test kiwi_node_params kiwi_master kiwi_firmware)
      add_dependencies(kiwi_node_bus_test kiwi_controller_node kiwi_amplifier_stack)
    endif()
  endif()
endif()

# CAN transport layer (ROS-free C++17). Included by the package's top-level
# CMakeLists.txt after catkin_package():
#   include(${PROJECT_SOURCE_DIR}/src/can/can.cmake)
# Defines the library target kiwi_can and, with testing enabled, the gtests
# kiwi_can_udp_bus_test, kiwi_can_test_transports_test, kiwi_can_factory_test and
# the SocketCAN test run_tests_${PROJECT_NAME}_gtest_socketcan_vcan (on host vcan0
# when the kernel has it, otherwise inside a qemu VM: tools/vcan_vm/).

find_package(Threads REQUIRED)

add_library(kiwi_can
  ${PROJECT_SOURCE_DIR}/src/can/transport.cpp
  ${PROJECT_SOURCE_DIR}/src/can/udp_bus_transport.cpp
  ${PROJECT_SOURCE_DIR}/src/can/socketcan_transport.cpp
  ${PROJECT_SOURCE_DIR}/src/can/test_transports.cpp
  ${PROJECT_SOURCE_DIR}/src/can/fault_injecting_transport.cpp
)
target_include_directories(kiwi_can PUBLIC
  ${PROJECT_SOURCE_DIR}/include
  ${PROJECT_SOURCE_DIR}/firmware/include
)
target_compile_features(kiwi_can PUBLIC cxx_std_17)
set_target_properties(kiwi_can PROPERTIES CXX_EXTENSIONS OFF POSITION_INDEPENDENT_CODE ON)
target_compile_options(kiwi_can PRIVATE -Wall -Wextra)
target_link_libraries(kiwi_can PUBLIC Threads::Threads)

if(CATKIN_ENABLE_TESTING AND COMMAND catkin_add_gtest)
  set(_kiwi_can_test_dir ${PROJECT_SOURCE_DIR}/test/can)

  catkin_add_gtest(kiwi_can_udp_bus_test
    ${_kiwi_can_test_dir}/udp_bus_test.cpp ${_kiwi_can_test_dir}/test_main.cpp)
  catkin_add_gtest(kiwi_can_test_transports_test
    ${_kiwi_can_test_dir}/test_transports_test.cpp ${_kiwi_can_test_dir}/test_main.cpp)
  catkin_add_gtest(kiwi_can_factory_test
    ${_kiwi_can_test_dir}/factory_test.cpp ${_kiwi_can_test_dir}/test_main.cpp)
  foreach(_kiwi_can_test kiwi_can_udp_bus_test kiwi_can_test_transports_test kiwi_can_factory_test)
    if(TARGET ${_kiwi_can_test})
      target_link_libraries(${_kiwi_can_test} kiwi_can)
    endif()
  endforeach()

  # The SocketCAN test needs a real vcan0, so it is not a plain catkin_add_gtest:
  # the runner decides between host and VM, and the XML goes to the usual place.
  if(COMMAND catkin_add_executable_with_gtest AND COMMAND catkin_run_tests_target)
    catkin_add_executable_with_gtest(kiwi_can_socketcan_test
      ${_kiwi_can_test_dir}/socketcan_test.cpp ${_kiwi_can_test_dir}/test_main.cpp EXCLUDE_FROM_ALL)
    if(TARGET kiwi_can_socketcan_test)
      target_link_libraries(kiwi_can_socketcan_test kiwi_can)
      if(TARGET tests)
        add_dependencies(tests kiwi_can_socketcan_test)
      endif()
      file(MAKE_DIRECTORY ${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME})
      catkin_run_tests_target("gtest" "socketcan_vcan" "gtest-socketcan_vcan.xml"
        COMMAND "${_kiwi_can_test_dir}/run_socketcan_test.sh $<TARGET_FILE:kiwi_can_socketcan_test> --gtest_output=xml:${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/gtest-socketcan_vcan.xml"
        DEPENDENCIES kiwi_can_socketcan_test)
    endif()
  endif()
endif()

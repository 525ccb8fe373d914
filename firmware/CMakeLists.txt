# kiwi servo-amplifier firmware, standalone: the portable C99 library (src/) and its host
# GoogleTest suite (test/), without ROS or catkin:
#   cmake -S firmware -B /tmp/fw-build && cmake --build /tmp/fw-build && (cd /tmp/fw-build && ctest)
# The catkin package builds the same library with add_subdirectory(firmware/src) and the same
# tests in test/firmware/.
cmake_minimum_required(VERSION 3.10)
project(kiwi_firmware C CXX)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

add_subdirectory(src)

find_package(GTest)
if(NOT GTest_FOUND AND EXISTS /usr/src/googletest/CMakeLists.txt)
  # Debian ships the GoogleTest sources only in some setups
  add_subdirectory(/usr/src/googletest ${CMAKE_CURRENT_BINARY_DIR}/googletest EXCLUDE_FROM_ALL)
  add_library(GTest::GTest ALIAS gtest)
  add_library(GTest::Main ALIAS gtest_main)
  set(GTest_FOUND TRUE)
endif()
if(NOT GTest_FOUND)
  message(FATAL_ERROR "firmware: GoogleTest not found (Debian: libgtest-dev); the standalone build is the library and its tests")
endif()

# The EDS generator: firmware/kiwi_servo.eds and the dictionary table of docs/can_protocol.md
# (firmware/README.md, "Object dictionary").
add_executable(kiwi_servo_eds tools/kiwi_servo_eds.cpp tools/eds_writer.cpp)
target_link_libraries(kiwi_servo_eds kiwi_firmware)
target_compile_options(kiwi_servo_eds PRIVATE -Wall -Wextra -Werror)
set_target_properties(kiwi_servo_eds PROPERTIES CXX_STANDARD 14 CXX_STANDARD_REQUIRED ON)

include(test/sources.cmake)
set(test_sources)
foreach(source ${KIWI_FIRMWARE_TEST_SOURCES})
  list(APPEND test_sources test/${source})
endforeach()
enable_testing()
add_executable(firmware_test ${test_sources})
target_link_libraries(firmware_test kiwi_firmware GTest::GTest GTest::Main)
target_compile_options(firmware_test PRIVATE -Wall -Wextra -Werror)
# the EdsFile tests compare firmware/kiwi_servo.eds and docs/can_protocol.md with the table
target_compile_definitions(firmware_test PRIVATE KIWI_FIRMWARE_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
set_target_properties(firmware_test PROPERTIES CXX_STANDARD 14 CXX_STANDARD_REQUIRED ON)
add_test(NAME firmware_test COMMAND firmware_test)

# kiwi servo-amplifier firmware: portable C99 library + host GoogleTest suite.
# Usable both as add_subdirectory(firmware) from the catkin package and as a
# standalone project: cmake -S firmware -B /tmp/fw-build
cmake_minimum_required(VERSION 3.10)

if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  project(kiwi_firmware C CXX)
  if(NOT CMAKE_BUILD_TYPE)
    set(CMAKE_BUILD_TYPE RelWithDebInfo)
  endif()
endif()

add_library(kiwi_firmware STATIC src/kiwi_servo.c)
target_include_directories(kiwi_firmware PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
set_target_properties(kiwi_firmware PROPERTIES
  C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF
  POSITION_INDEPENDENT_CODE ON)
target_compile_options(kiwi_firmware PRIVATE -Wall -Wextra -Werror)

set(KIWI_FIRMWARE_TEST_SOURCES
  test/test_protocol.cpp
  test/test_servo_states.cpp
  test/test_servo_faults.cpp
  test/test_servo_control.cpp)

if(COMMAND catkin_add_gtest)
  catkin_add_gtest(firmware_test ${KIWI_FIRMWARE_TEST_SOURCES})
  if(TARGET firmware_test)
    # catkin links GTest::gtest only; the tests use GoogleTest's main()
    # (plain target_link_libraries signature, as catkin uses on this target)
    if(TARGET GTest::gtest_main)
      target_link_libraries(firmware_test kiwi_firmware GTest::gtest_main)
    else()
      target_link_libraries(firmware_test kiwi_firmware gtest_main)
    endif()
    target_compile_options(firmware_test PRIVATE -Wall -Wextra -Werror)
  endif()
else()
  find_package(GTest)
  if(NOT GTest_FOUND AND EXISTS /usr/src/googletest/CMakeLists.txt)
    # Debian ships the GoogleTest sources only in some setups
    add_subdirectory(/usr/src/googletest ${CMAKE_CURRENT_BINARY_DIR}/googletest EXCLUDE_FROM_ALL)
    add_library(GTest::GTest ALIAS gtest)
    add_library(GTest::Main ALIAS gtest_main)
    set(GTest_FOUND TRUE)
  endif()
  if(GTest_FOUND)
    enable_testing()
    add_executable(firmware_test ${KIWI_FIRMWARE_TEST_SOURCES})
    target_link_libraries(firmware_test kiwi_firmware GTest::GTest GTest::Main)
    target_compile_options(firmware_test PRIVATE -Wall -Wextra -Werror)
    set_target_properties(firmware_test PROPERTIES CXX_STANDARD 14 CXX_STANDARD_REQUIRED ON)
    add_test(NAME firmware_test COMMAND firmware_test)
  endif()
endif()

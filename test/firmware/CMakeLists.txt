# The amplifier firmware's host tests (firmware/test/; the standalone firmware build runs the
# same list).
include(${PROJECT_SOURCE_DIR}/firmware/test/sources.cmake)
set(KIWI_FIRMWARE_TEST_PATHS)
foreach(source ${KIWI_FIRMWARE_TEST_SOURCES})
  list(APPEND KIWI_FIRMWARE_TEST_PATHS ${PROJECT_SOURCE_DIR}/firmware/test/${source})
endforeach()
catkin_add_gtest(firmware_test ${KIWI_FIRMWARE_TEST_PATHS})
# catkin links GTest::gtest only; the tests use GoogleTest's main()
target_link_libraries(firmware_test kiwi_firmware GTest::gtest_main)
target_compile_options(firmware_test PRIVATE -Wall -Wextra -Werror)
# the EdsFile tests compare firmware/kiwi_servo.eds and docs/can_protocol.md with the table
target_compile_definitions(firmware_test PRIVATE KIWI_FIRMWARE_SOURCE_DIR="${PROJECT_SOURCE_DIR}/firmware")

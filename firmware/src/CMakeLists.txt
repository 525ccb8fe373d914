# The firmware library (C99), for each build that uses it: the catkin package
# (add_subdirectory(firmware/src)), the standalone firmware build (firmware/CMakeLists.txt)
# and the fuzzers (test/fuzz/CMakeLists.txt).
add_library(kiwi_firmware STATIC kiwi_servo.c kiwi_od.c)
target_include_directories(kiwi_firmware PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/../include)
set_target_properties(kiwi_firmware PROPERTIES
  C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF
  POSITION_INDEPENDENT_CODE ON)
target_compile_options(kiwi_firmware PRIVATE -Wall -Wextra -Werror)

# The libFuzzer targets, a standalone project (not part of the catkin package: it needs
# clang and sanitizers throughout). scripts/fuzz.sh configures and runs it:
#   cmake -S test/fuzz -B BUILD -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++
# The code under test is compiled from the package's own source lists (src/can/sources.cmake,
# firmware/src/), instrumented like the targets.
cmake_minimum_required(VERSION 3.13)  # add_link_options
project(kiwi_fuzz C CXX)
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "test/fuzz: libFuzzer needs clang (-DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++), not ${CMAKE_CXX_COMPILER_ID}")
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
get_filename_component(KIWI_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

# Everything with coverage feedback, AddressSanitizer and UBSan (fatal); only the targets link
# libFuzzer's main().
add_compile_options(-g -O1 -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined)
add_link_options(-fsanitize=address,undefined)
include_directories(${KIWI_SOURCE_DIR}/include ${KIWI_SOURCE_DIR}/firmware/include)

add_subdirectory(${KIWI_SOURCE_DIR}/firmware/src firmware)

include(${KIWI_SOURCE_DIR}/src/can/sources.cmake)
set(KIWI_CAN_PATHS)
foreach(source ${KIWI_CAN_SOURCES})
  list(APPEND KIWI_CAN_PATHS ${KIWI_SOURCE_DIR}/src/can/${source})
endforeach()
find_package(Threads REQUIRED)
add_library(kiwi_can STATIC ${KIWI_CAN_PATHS})
target_link_libraries(kiwi_can PUBLIC Threads::Threads)

set(KIWI_FUZZ_TARGETS fuzz_canopen_decode fuzz_udp_datagram fuzz_servo_frames fuzz_sdo_server fuzz_sdo_client)
foreach(target ${KIWI_FUZZ_TARGETS})
  add_executable(${target} ${target}.cpp)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
# scripts/fuzz.sh runs the targets of this list.
string(REPLACE ";" "\n" KIWI_FUZZ_TARGET_LINES "${KIWI_FUZZ_TARGETS}")
file(WRITE ${CMAKE_BINARY_DIR}/fuzz_targets.txt "${KIWI_FUZZ_TARGET_LINES}\n")
target_link_libraries(fuzz_udp_datagram kiwi_can)
target_link_libraries(fuzz_servo_frames kiwi_firmware)
target_link_libraries(fuzz_sdo_server kiwi_firmware)
# The master's SDO client and commissioning, compiled from src/master like the code above.
target_sources(fuzz_sdo_client PRIVATE ${KIWI_SOURCE_DIR}/src/master/sdo_client.cpp
  ${KIWI_SOURCE_DIR}/src/master/drive_commissioning.cpp)
target_link_libraries(fuzz_sdo_client kiwi_can)

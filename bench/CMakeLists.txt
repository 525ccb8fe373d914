# Google Benchmark of the limiter and its parts (scripts/bench.sh writes docs/benchmarks.md).
# Installed, to measure on the robot's own CPU; it reads the installed config/ethon.yaml.
find_package(benchmark REQUIRED)
add_executable(kiwi_core_bench core_bench.cpp)
target_link_libraries(kiwi_core_bench kiwi_core kiwi_robot_yaml benchmark::benchmark)
# test/support/serial_arm.hpp: the same 10-link arm the mass-properties tests use (header only).
target_include_directories(kiwi_core_bench PRIVATE ${PROJECT_SOURCE_DIR}/test)

install(TARGETS kiwi_core_bench RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

# Google Benchmark of the limiter and its parts (scripts/bench.sh writes docs/benchmarks.md).
# Installed, to measure on the robot's own CPU; it reads the installed config/ethon.yaml.
find_package(benchmark REQUIRED)
add_executable(kiwi_core_bench core_bench.cpp)
target_link_libraries(kiwi_core_bench kiwi_core kiwi_robot_yaml benchmark::benchmark)

install(TARGETS kiwi_core_bench RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
